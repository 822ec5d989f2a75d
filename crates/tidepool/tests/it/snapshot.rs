//! Seeded end-to-end run against a committed snapshot of the project's own earlier output
//! (not an independent reference: the independent ones are the scikit-learn and Octave
//! goldens in tidepool-core): `reproduce --seed 1` with the planners whose paths do not
//! depend on floating-point detail (random, lawnmower), so the per-field scores must
//! match: V4 (a direct solve) to 1e-9 relative, the GP (an optimiser that stops at a
//! gradient tolerance, so the last digits move with the CPU's rounding and with the
//! optimiser) to 1e-5. Regenerate with `TIDEPOOL_BLESS=1 cargo test --release --test it
//! snapshot` and say why in the commit message.

use std::fs;
use std::path::PathBuf;
use std::process::Command;

/// Runs `reproduce --seed 1` for `planners` (numbers only) into a fresh temp folder.
fn reproduce_seed1(tag: &str, planners: &str) -> PathBuf {
    reproduce_seed1_with(tag, planners, &[])
}

/// As [`reproduce_seed1`], with `extra` arguments.
fn reproduce_seed1_with(tag: &str, planners: &str, extra: &[&str]) -> PathBuf {
    let out = std::env::temp_dir().join(format!("tidepool-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_tidepool"))
        .args([
            "reproduce",
            "--seed",
            "1",
            "--planners",
            planners,
            "--no-figures",
        ])
        .args(extra)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("tidepool runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    out
}

const SNAPSHOT: &str = "tests/data/reproduce_seed1_random_lawnmower_runs.snapshot.csv";

#[test]
fn reproduce_seed1_run_scores_equal_the_committed_snapshot() {
    let out = reproduce_seed1("snapshot", "random,lawnmower");
    let got = fs::read_to_string(out.join("results/runs.csv")).unwrap();
    let snapshot_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(SNAPSHOT);
    if std::env::var_os("TIDEPOOL_BLESS").is_some() {
        fs::write(&snapshot_path, &got).unwrap();
    }
    let want = fs::read_to_string(&snapshot_path).expect("snapshot file exists");
    let (g, w): (Vec<&str>, Vec<&str>) = (got.lines().collect(), want.lines().collect());
    assert_eq!(g.len(), w.len(), "row count");
    assert_eq!(g[0], w[0], "header");
    let header: Vec<&str> = w[0].split(',').collect();
    for (gl, wl) in g.iter().zip(&w).skip(1) {
        let rel = if wl.contains(",gp,") { 1e-5 } else { 1e-9 };
        for ((gv, wv), name) in gl.split(',').zip(wl.split(',')).zip(&header) {
            match (gv.parse::<f64>(), wv.parse::<f64>()) {
                (Ok(a), Ok(b)) => {
                    let tol = rel * b.abs().max(1e-12);
                    assert!(
                        (a - b).abs() <= tol,
                        "{name}: got {a}, snapshot {b}\n got: {gl}\nwant: {wl}"
                    );
                }
                _ => assert_eq!(gv, wv, "{name}"),
            }
        }
    }
}

/// The paper's first finding on seed 1: on GP fields the entropy planner's GP-model RMSE
/// is well below random sampling's (about 0.4x here; the paper's Table 1: 0.029 vs 0.056
/// over all fields). A ranking, not digits, so it holds wherever paths differ in detail.
#[test]
fn entropy_beats_random_on_gp_fields_seed1() {
    let out = reproduce_seed1("rank", "entropy,random");
    let rows: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("results/table1.json")).unwrap())
            .unwrap();
    let get = |m: &str| {
        rows.as_array()
            .unwrap()
            .iter()
            .find(|r| r["reconstruction"] == "gp" && r["method"] == m && r["family"] == "GP")
            .map(|r| r["rmse"].as_f64().unwrap())
            .unwrap()
    };
    let (e, r) = (get("entropy"), get("random"));
    assert!(e < 0.6 * r, "entropy {e} vs random {r}");
}

/// The lattice reference of issue 10 (19 x 10 cells, no path) on seed 1's fields, scored by
/// the evaluation GP with 5 restarts, equals what scikit-learn gave for the same fields and
/// cells (the independent computation): mean GP-model RMSE 0.387 on the GP fields and
/// 1.087 on the mixtures.
#[test]
fn lattice_floor_on_seed1_equals_scikit_learns_0_387_and_1_087() {
    let out = reproduce_seed1_with(
        "lattice",
        "lattice",
        &[
            "--coords",
            "deg",
            "--eval-restarts",
            "5",
            "--no-over-time",
            "--resamples",
            "0",
        ],
    );
    let rows: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("results/table1.json")).unwrap())
            .unwrap();
    let get = |fam: &str| {
        rows.as_array()
            .unwrap()
            .iter()
            .find(|r| r["reconstruction"] == "gp" && r["method"] == "lattice" && r["family"] == fam)
            .map(|r| r["rmse"].as_f64().unwrap())
            .unwrap()
    };
    assert!((get("GP") - 0.387).abs() < 5e-4, "{}", get("GP"));
    assert!((get("GMM") - 1.087).abs() < 5e-4, "{}", get("GMM"));
    fs::remove_dir_all(&out).unwrap();
}
