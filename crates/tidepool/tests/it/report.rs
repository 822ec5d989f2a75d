//! End-to-end tests of `tidepool report`: a small study (people recorded through the real
//! server, scripted agents, robots) whose tables are checked against numbers computed here
//! independently from the report's own per-run scores.

use crate::common::*;

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

/// Three participants play all 12 fields through the real server (the load generator's
/// random clicks), which is then stopped.
fn record_people(db: &Path, scenarios: &Path) {
    let (mut child, addr) = serve(db, scenarios);
    let out = tidepool(&[
        "loadtest",
        "--addr",
        &addr,
        "--db",
        s(db),
        "--participants",
        "3",
        "--scenarios",
        "12",
    ]);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

type Rows = Vec<BTreeMap<String, String>>;

fn csv_rows(path: &Path) -> Rows {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let headers = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            headers
                .iter()
                .zip(rec.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn f(row: &BTreeMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?} is not a number", row[key]))
}

/// numpy's linear quantile, written again here.
fn quantile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let h = (v.len() - 1) as f64 * p;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Average ranks of |d|, by sorting (ties share the mean of their positions).
fn abs_ranks(d: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..d.len()).collect();
    idx.sort_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()));
    let mut r = vec![0.0; d.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && d[idx[j + 1]].abs() == d[idx[i]].abs() {
            j += 1;
        }
        for k in i..=j {
            r[idx[k]] = (i + j) as f64 / 2.0 + 1.0;
        }
        i = j + 1;
    }
    r
}

/// The exact two-sided p of W+ by enumerating every sign pattern (n up to ~20).
fn exact_p(ranks: &[f64], w_plus: f64) -> f64 {
    let n = ranks.len();
    let total = 1u64 << n;
    let (mut le, mut ge) = (0u64, 0u64);
    for mask in 0..total {
        let w: f64 = (0..n)
            .filter(|i| mask >> i & 1 == 1)
            .map(|i| ranks[i])
            .sum();
        if w <= w_plus + 1e-9 {
            le += 1;
        }
        if w >= w_plus - 1e-9 {
            ge += 1;
        }
    }
    (2.0 * le.min(ge) as f64 / total as f64).min(1.0)
}

#[test]
fn a_small_study_report_matches_numbers_computed_independently() {
    let d = tmp("study");
    let (db, sc) = (d.join("study.sqlite"), d.join("scenarios"));
    ok(&["scenarios", "--out", s(&sc)]);
    record_people(&db, &sc);
    let (ag, rep, out) = (d.join("agents"), d.join("robots"), d.join("report"));
    ok(&[
        "agents",
        "--participants",
        "4",
        "--order",
        "counterbalanced",
        "--scenarios",
        s(&sc),
        "--out",
        s(&ag),
    ]);
    ok(&[
        "reproduce",
        "--planners",
        "random,lawnmower",
        "--no-figures",
        "--out",
        s(&rep),
    ]);
    let runs_dir = rep.join("runs");
    ok(&[
        "report",
        "--db",
        s(&db),
        "--scenarios",
        s(&sc),
        "--runs",
        s(&ag),
        s(&runs_dir),
        "--resamples",
        "300",
        "--out",
        s(&out),
    ]);
    // One row per run and reconstruction.
    let runs = csv_rows(&out.join("tables/runs.csv"));
    let count = |k: &str| {
        runs.iter()
            .filter(|r| r["kind"] == k && r["reconstruction"] == "gp")
            .count()
    };
    assert_eq!(
        (count("human"), count("agent"), count("robot")),
        (36, 48, 24)
    );

    // Table 1: every mean is the mean of the per-run scores it names, and states its n.
    let t1 = csv_rows(&out.join("tables/table1.csv"));
    assert!(t1.iter().any(|r| r["method"] == "human"));
    for row in &t1 {
        let v: Vec<f64> = runs
            .iter()
            .filter(|r| r["group"] == row["method"] && r["reconstruction"] == row["reconstruction"])
            .filter(|r| row["family"] == "all" || r["family"] == row["family"])
            .map(|r| f(r, "rmse"))
            .collect();
        assert_eq!(v.len(), f(row, "n") as usize, "{row:?}");
        assert!((mean(&v) - f(row, "rmse")).abs() < 1e-12, "{row:?}");
        assert!(f(row, "ci_lo") <= f(row, "rmse") && f(row, "rmse") <= f(row, "ci_hi"));
    }

    // Per field: the humans' quartiles and the robots' percentiles among them.
    let pf = csv_rows(&out.join("tables/per_field.csv"));
    assert_eq!(
        pf.iter().filter(|r| r["reconstruction"] == "gp").count(),
        24
    );
    for row in pf.iter().filter(|r| r["reconstruction"] == "gp") {
        let people: Vec<f64> = runs
            .iter()
            .filter(|r| r["kind"] == "human" && r["scenario"] == row["field"])
            .filter(|r| r["reconstruction"] == "gp")
            .map(|r| f(r, "rmse"))
            .collect();
        assert_eq!(people.len(), 3);
        assert_eq!(row["population"], "humans");
        assert!((mean(&people) - f(row, "mean")).abs() < 1e-12, "{row:?}");
        assert!(f(row, "mean_ci_lo") <= f(row, "mean") && f(row, "mean") <= f(row, "mean_ci_hi"));
        for (q, p) in [("q1", 0.25), ("median", 0.5), ("q3", 0.75)] {
            assert!(
                (quantile(&people, p) - f(row, q)).abs() < 1e-12,
                "{q} {row:?}"
            );
        }
        let robot = f(row, "robot_rmse");
        let beaten: f64 = people
            .iter()
            .map(|&p| {
                if p > robot {
                    1.0
                } else if p == robot {
                    0.5
                } else {
                    0.0
                }
            })
            .sum();
        assert!((100.0 * beaten / 3.0 - f(row, "robot_percentile")).abs() < 1e-9);
    }

    // Wilcoxon: humans' per-field mean against random over the 12 fields, by enumeration.
    let pt = csv_rows(&out.join("tables/paired_tests.csv"));
    for robot in ["random", "lawnmower"] {
        let row = pt
            .iter()
            .find(|r| r["reconstruction"] == "gp" && r["robot"] == robot && r["family"] == "all")
            .unwrap();
        let diffs: Vec<f64> = (1..=12)
            .map(|field| {
                let on = |r: &&BTreeMap<String, String>| {
                    r["scenario"] == field.to_string() && r["reconstruction"] == "gp"
                };
                let h: Vec<f64> = runs
                    .iter()
                    .filter(|r| r["kind"] == "human")
                    .filter(on)
                    .map(|r| f(r, "rmse"))
                    .collect();
                let b: Vec<f64> = runs
                    .iter()
                    .filter(|r| r["group"] == robot)
                    .filter(on)
                    .map(|r| f(r, "rmse"))
                    .collect();
                mean(&h) - mean(&b)
            })
            .collect();
        let ranks = abs_ranks(&diffs);
        let w_plus: f64 = (0..12).filter(|&i| diffs[i] > 0.0).map(|i| ranks[i]).sum();
        assert!((w_plus - f(row, "w_plus")).abs() < 1e-9, "{row:?}");
        assert!((78.0 - w_plus - f(row, "w_minus")).abs() < 1e-9);
        assert_eq!(row["method"], "exact");
        assert!(
            (exact_p(&ranks, w_plus) - f(row, "p_value")).abs() < 1e-12,
            "{row:?}"
        );
        assert!((mean(&diffs) - f(row, "mean_difference")).abs() < 1e-12);
    }

    // Table 2: the agents' survey boxes, counted apart from the (silent) people.
    let t2 = csv_rows(&out.join("tables/table2_strategies.csv"));
    let roster: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(ag.join("participants.json")).unwrap()).unwrap();
    for row in &t2 {
        assert_eq!(row["kind"], "agent", "only agents answered: {row:?}");
        let n = roster
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| {
                p["survey"]["strategies"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|s| s == row["strategy"].as_str())
            })
            .count();
        assert_eq!(f(row, "count") as usize, n, "{row:?}");
        assert_eq!(row["respondents"], "4");
    }

    // The page stands alone and labels agents as agents.
    let html = fs::read_to_string(out.join("index.html")).unwrap();
    for bad in ["<script", "<link", "src=\"http", "href=\"http"] {
        assert!(!html.contains(bad), "index.html contains {bad}");
    }
    assert!(html.contains("<svg") && html.contains("Table 1") && html.contains("(scripted)"));
    // The commands behind the runs, from the folders' manifests.
    assert!(html.contains("made by") && html.contains(" agents --participants 4"));
    assert!(html.contains(" reproduce --planners random,lawnmower"));
    for stem in [
        "fig3_per_field_v4",
        "fig4_per_field_gp",
        "fig5_over_time_gp_fields",
        "fig6_over_time_gmm_fields",
        "best_paths",
        "paths_field_01",
        "paths_field_12",
    ] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("figures/{stem}.{ext}"));
            assert!(p.exists(), "{} missing", p.display());
        }
    }

    // The people all met the fields in the paper's fixed order: no learning estimate.
    let learning = csv_rows(&out.join("tables/learning.csv"));
    assert!(
        learning.iter().all(|r| r["note"].contains("confounded")),
        "{learning:?}"
    );

    // A rehearsal: agents (counterbalanced orders) and robots, no people.
    let rehearsal = d.join("rehearsal");
    ok(&[
        "report",
        "--scenarios",
        s(&sc),
        "--runs",
        s(&ag),
        s(&runs_dir),
        "--resamples",
        "100",
        "--out",
        s(&rehearsal),
    ]);
    let learning = csv_rows(&rehearsal.join("tables/learning.csv"));
    let gp = learning
        .iter()
        .find(|r| r["reconstruction"] == "gp")
        .unwrap();
    assert_eq!(
        (gp["n"].as_str(), gp["population"].as_str()),
        ("48", "agents (scripted)")
    );
    assert!(f(gp, "rho").abs() <= 1.0 && (0.0..=1.0).contains(&f(gp, "p_value")));
    assert!(rehearsal.join("figures/learning_gp.svg").exists());
    let html = fs::read_to_string(rehearsal.join("index.html")).unwrap();
    assert!(html.contains("no human participants yet"));
    assert!(!html.contains(">humans<"), "agents shown as humans");

    // Robots only: the same runs with no participants still make a report, saying so.
    let alone = d.join("robots-only");
    ok(&[
        "report",
        "--scenarios",
        s(&sc),
        "--runs",
        s(&runs_dir),
        "--resamples",
        "100",
        "--out",
        s(&alone),
    ]);
    let html = fs::read_to_string(alone.join("index.html")).unwrap();
    assert!(html.contains("robots only"), "no robots-only note");

    // The same database given twice (itself and its export) is refused, not double-counted.
    let export = d.join("export");
    ok(&[
        "export",
        "--db",
        s(&db),
        "--scenarios",
        s(&sc),
        "--out",
        s(&export),
    ]);
    let twice = tidepool(&[
        "report",
        "--db",
        s(&db),
        "--scenarios",
        s(&sc),
        "--runs",
        s(&export),
        "--out",
        s(&d.join("twice")),
    ]);
    let err = String::from_utf8_lossy(&twice.stderr);
    assert!(
        !twice.status.success() && err.contains("given twice"),
        "{err}"
    );
}

#[test]
fn bad_report_inputs_are_clear_errors() {
    let d = tmp("bad");
    let sc = d.join("scenarios");
    ok(&["scenarios", "--out", s(&sc)]);
    let cases: [(Vec<String>, &str); 3] = [
        (vec!["report".into()], "nothing to report"),
        (
            vec![
                "report".into(),
                "--db".into(),
                s(&d.join("none.sqlite")).into(),
            ],
            "no such study database",
        ),
        (
            vec![
                "report".into(),
                "--scenarios".into(),
                s(&sc).into(),
                "--runs".into(),
                s(&d.join("nowhere")).into(),
            ],
            "no such file or folder",
        ),
    ];
    for (args, says) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = tidepool(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            err.contains(says) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    // A malformed participants.json is named.
    let runs = d.join("runs");
    fs::create_dir_all(&runs).unwrap();
    fs::write(runs.join("participants.json"), "[{\"code\": 1}]").unwrap();
    let out = tidepool(&["report", "--scenarios", s(&sc), "--runs", s(&runs)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("participants.json"),
        "{err}"
    );
}

/// `report --runs <reproduce>/runs` scores on that folder's own `scenarios/` (here seed 5,
/// not the study's seed-1 set), and refuses run folders of two different scenario sets
/// unless told which.
#[test]
fn a_reproduce_folder_is_reported_on_its_own_scenarios() {
    let d = tmp("own-scenarios");
    for seed in ["5", "6"] {
        let out = d.join(format!("r{seed}"));
        ok(&[
            "reproduce",
            "--seed",
            seed,
            "--planners",
            "random,lawnmower",
            "--no-figures",
            "--out",
            s(&out),
        ]);
    }
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_tidepool"))
            .args(args)
            .current_dir(&d) // no study-scenarios/ here: it must not be needed
            .output()
            .unwrap()
    };
    let out = run(&[
        "report",
        "--runs",
        "r5/runs",
        "--resamples",
        "200",
        "--out",
        "rep",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let prov = std::fs::read_to_string(d.join("rep/provenance.json")).unwrap();
    assert!(prov.contains("r5/scenarios"), "{prov}");
    assert!(!d.join("study-scenarios").exists());
    let out = run(&["report", "--runs", "r5/runs", "r6/runs", "--out", "rep2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("different scenario sets") && err.contains("--scenarios"),
        "{err}"
    );
}
