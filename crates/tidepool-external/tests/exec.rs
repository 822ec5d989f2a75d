//! The exec protocol end to end: planners in Python and in POSIX sh/awk drive real missions,
//! and planners that crash, hang, answer garbage or choose cells they cannot go to fail
//! their run with a message naming them.

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use tidepool_core::path::{Mission, MissionConfig};
use tidepool_core::planner::Planner;
use tidepool_core::rng::stream;
use tidepool_core::{Cell, Error, Field, Grid};
use tidepool_external::ExecPlanner;

fn planners() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/planners")
}

/// The Python the test command set up, or the system's.
fn python() -> String {
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "no Python at {py:?}: ./scripts/test installs it (or set TIDEPOOL_TEST_PYTHON)"
    );
    py
}

fn field(land: bool) -> Field {
    let grid = Grid::paper();
    let values: Vec<f64> = (0..grid.len())
        .map(|i| ((i % 41) as f64 / 7.0).sin() + (i / 41) as f64 / 21.0)
        .collect();
    if !land {
        return Field::new(grid, values).unwrap();
    }
    // A square of land in the south-west, off the start (the north-west corner).
    let mask = (0..grid.len()).map(|i| i % 41 < 5 && i / 41 < 4).collect();
    Field::with_land(grid, values, mask).unwrap()
}

/// The waypoints `planner` sets over a mission of `config` on `truth`, or its error.
fn waypoints(
    planner: &mut dyn Planner,
    truth: &Field,
    config: MissionConfig,
) -> Result<Vec<Cell>, Error> {
    let mut mission = Mission::new(truth.clone(), config)?;
    let mut rng = stream(1, "exec", 0);
    let mut out = Vec::new();
    while !mission.is_done() {
        let d = planner.next_waypoint(&mission.view(), &mut rng)?;
        mission.tell(d.waypoint)?;
        out.push(d.waypoint);
    }
    Ok(out)
}

/// first_unsampled.py's rule in Rust: the first cell in row-major order that is neither
/// sampled, nor land, nor the position.
fn first_unsampled(truth: &Field, config: MissionConfig) -> Vec<Cell> {
    let mut mission = Mission::new(truth.clone(), config).unwrap();
    let grid = *truth.grid();
    let mut out = Vec::new();
    while !mission.is_done() {
        let view = mission.view();
        let next = (0..grid.len())
            .map(|i| grid.cell(i))
            .find(|&c| {
                c != view.position && !truth.is_land(c) && !view.samples.iter().any(|s| s.cell == c)
            })
            .unwrap();
        mission.tell(next).unwrap();
        out.push(next);
    }
    out
}

#[test]
fn a_python_planner_over_the_pipe_sets_the_waypoints_of_its_rule() {
    let script = planners().join("first_unsampled.py");
    let cmd = format!("{} {}", python(), script.display());
    for land in [false, true] {
        let truth = field(land);
        let config = MissionConfig {
            budget: 60,
            max_waypoints: 25,
            ..MissionConfig::default()
        };
        let mut p = ExecPlanner::new(&cmd, Duration::from_secs(20));
        let got = waypoints(&mut p, &truth, config).unwrap();
        assert_eq!(got, first_unsampled(&truth, config), "land {land}");
        let said = p.external().expect("an exec planner says what it is");
        assert_eq!(said.command, cmd);
        assert_eq!(
            (said.name.as_deref(), said.version.as_deref()),
            (Some("first_unsampled"), Some("1.0"))
        );
        assert_eq!(
            said.options,
            Some(serde_json::json!({"order": "row-major"}))
        );
        assert_eq!(p.name(), format!("exec:{cmd}"));
    }
}

#[test]
fn a_planner_in_sh_and_awk_passes_the_protocol() {
    let truth = field(false);
    let config = MissionConfig {
        budget: 190,
        max_waypoints: 4,
        ..MissionConfig::default()
    };
    let cmd = planners().join("corners.sh").display().to_string();
    let mut p = ExecPlanner::new(&cmd, Duration::from_secs(20));
    let got = waypoints(&mut p, &truth, config).unwrap();
    // From the north-west start (0, 20): the opposite corners in turn.
    let expect = [
        Cell::new(40, 0),
        Cell::new(0, 20),
        Cell::new(40, 0),
        Cell::new(0, 20),
    ];
    assert_eq!(got, expect);
    let said = p.external().expect("an exec planner says what it is");
    assert_eq!(
        (said.name.as_deref(), said.version.as_deref(), said.options),
        (Some("corners"), Some("1"), None)
    );
}

/// The error a planner given by the shell command `script` ends its run with.
fn failure(script: &str, timeout: Duration, land: bool) -> String {
    let cmd = format!("sh -c '{script}'");
    let mut p = ExecPlanner::new(&cmd, timeout);
    let e = waypoints(&mut p, &field(land), MissionConfig::default()).unwrap_err();
    let text = e.to_string();
    assert!(text.starts_with(&format!("planner exec:{cmd}: ")), "{text}");
    text
}

const HELLO: &str = r#"read l; echo "{\"type\":\"hello\"}"; read l;"#;

#[test]
fn a_planner_that_crashes_hangs_or_answers_garbage_fails_its_run_saying_how() {
    let t = Duration::from_secs(10);
    let cases = [
        (
            "read l; exit 3",
            "ended without answering the hello (exit status: 3)",
        ),
        (
            "read l; echo boom >&2; exit 1",
            "its standard error ended: boom",
        ),
        (
            "read l; echo hello",
            "answered the hello with \"hello\", not a protocol message",
        ),
        ("exit 0", "ended"),
    ];
    for (script, says) in cases {
        let text = failure(script, t, false);
        assert!(text.contains(says), "{script}: {text}");
    }
    let hung = failure("sleep 30", Duration::from_millis(300), false);
    assert!(
        hung.contains("no answer to the hello within 0.3 s (stopped)"),
        "{hung}"
    );
    let missing = failure("exec no-such-planner-here", t, false);
    assert!(
        missing.contains("exit status: 127") && missing.contains("not found"),
        "{missing}"
    );
}

#[test]
fn a_planner_that_chooses_a_cell_it_cannot_go_to_or_gives_up_fails_its_run() {
    let t = Duration::from_secs(10);
    let answer = |json: &str| format!("{HELLO} echo \"{json}\"");
    let cases = [
        (
            answer(r#"{\"type\":\"waypoint\",\"col\":41,\"row\":0}"#),
            false,
            "chose (col 41, row 0), off the 41 x 21 grid",
        ),
        (
            answer(r#"{\"type\":\"waypoint\",\"col\":1,\"row\":1}"#),
            true,
            "chose (col 1, row 1), land or water not reachable",
        ),
        (
            answer(r#"{\"type\":\"error\",\"message\":\"no idea\"}"#),
            false,
            "gave up: no idea",
        ),
        (
            answer(r#"{\"type\":\"waypoint\",\"col\":-1,\"row\":0}"#),
            false,
            "not a protocol message",
        ),
        (
            answer(r#"{\"type\":\"waypoint\",\"col\":1}"#),
            false,
            "not a protocol message",
        ),
        (
            answer(r#"{\"type\":\"hello\"}"#),
            false,
            "answered a view with Hello",
        ),
    ];
    for (script, land, says) in cases {
        let text = failure(&script, t, land);
        assert!(text.contains(says), "{script}: {text}");
    }
}
