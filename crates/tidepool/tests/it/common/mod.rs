//! Helpers shared by the end-to-end tests of the `tidepool` binary.

pub mod slurm;

use std::fs;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

/// The paper's grid with `values(col)` and a wall of land at column 20 from the south edge
/// to row 18 (open at the top), as the one scenario of a folder `dir`: a way across the
/// grid must go round the wall.
pub fn walled_scenario(dir: &Path, values: impl Fn(usize, usize) -> f64) -> tidepool_core::Field {
    let g = tidepool_core::Grid::paper();
    let v = g.cells().map(|c| values(c.col, c.row)).collect();
    let land = g.cells().map(|c| c.col == 20 && c.row <= 18).collect();
    let field = tidepool_core::Field::with_land(g, v, land).unwrap();
    let scenario = tidepool_core::io::LoadedScenario {
        id: 1,
        family: tidepool_core::scenario::Family::Field,
        file: "scenario_01.csv".into(),
        seed: None,
        spec: None,
        field: field.clone(),
    };
    tidepool_core::io::write_scenario_set(dir, &[scenario], None).unwrap();
    field
}

/// Runs the binary with `args`.
pub fn tidepool(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tidepool"))
        .args(args)
        .output()
        .expect("the tidepool binary runs")
}

/// Runs the binary and fails the test, with its stderr, unless it succeeded.
pub fn ok(args: &[&str]) -> Output {
    let out = tidepool(args);
    assert!(
        out.status.success(),
        "tidepool {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A fresh, empty folder for this process, the calling test file (all files run in one
/// harness, so two files may use the same `name`) and `name`.
#[track_caller]
pub fn tmp(name: &str) -> PathBuf {
    let suite = Path::new(std::panic::Location::caller().file())
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("test")
        .to_string();
    let d = std::env::temp_dir().join(format!("tidepool-{suite}-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Starts `tidepool serve` on a free loopback port; returns the child and `host:port`.
pub fn serve(db: &Path, scenarios: &Path) -> (Child, String) {
    serve_with(db, scenarios, &[], "http")
}

/// [`serve`] with `extra` arguments, for a server that prints `listening on <scheme>://`.
pub fn serve_with(db: &Path, scenarios: &Path, extra: &[&Path], scheme: &str) -> (Child, String) {
    let mut args: Vec<&std::ffi::OsStr> = vec![db.as_os_str(), "--scenarios".as_ref()];
    args.push(scenarios.as_os_str());
    args.extend(extra.iter().map(|p| p.as_os_str()));
    spawn_serve(&args, scheme)
}

/// `tidepool serve --study <study>` on a free loopback port, database `db`.
pub fn serve_study(db: &Path, study: &Path) -> (Child, String) {
    spawn_serve(
        &[db.as_os_str(), "--study".as_ref(), study.as_os_str()],
        "http",
    )
}

/// Starts `tidepool serve --bind 127.0.0.1:0 --admin-token .. --db <args>`; the child and
/// the `host:port` of its first line, `listening on <scheme>://host:port/`.
fn spawn_serve(args: &[&std::ffi::OsStr], scheme: &str) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tidepool"))
        .args([
            "serve",
            "--bind",
            "127.0.0.1:0",
            "--admin-token",
            "test-token-123456",
            "--db",
        ])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("tidepool serve starts");
    let addr = listening_addr(&mut child, scheme);
    (child, addr)
}

/// The `host:port` of a server's first line on stdout, `listening on <scheme>://host:port/`
/// (`serve`, `pilot --listen`).
pub fn listening_addr(child: &mut Child, scheme: &str) -> String {
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    line.trim()
        .strip_prefix(&format!("listening on {scheme}://"))
        .and_then(|s| s.strip_suffix('/'))
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string()
}

/// The template study (`study init`) on the fields `fields` (e.g. `[1, 2]`) with the
/// conditions `(name, assisting planner)` appended.
pub fn template_study(fields: &str, conditions: &[(&str, Option<&str>)]) -> String {
    let all = "fields = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]";
    let template = tidepool_study::study_file::STUDY_TEMPLATE;
    assert!(
        template.contains(all),
        "the template lists its fields as {all:?}"
    );
    let mut text = template.replace(all, &format!("fields = {fields}"));
    for (name, assist) in conditions {
        text += &format!("\n[[condition]]\nname = \"{name}\"\n");
        if let Some(p) = assist {
            text += &format!("assist = \"{p}\"\n");
        }
    }
    text
}
