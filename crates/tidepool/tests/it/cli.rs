//! End-to-end tests of the `tidepool` binary: files in, files out, errors on bad input.

use crate::common::*;

use std::fs;
use std::path::{Path, PathBuf};

#[test]
fn scenarios_writes_twelve_fields_manifest_and_pictures() {
    let d = tmp("scen");
    ok(&["scenarios", "--seed", "3", "--out", s(&d)]);
    for i in 1..=12 {
        for ext in ["csv", "svg", "png"] {
            let f = d.join(format!("scenario_{i:02}.{ext}"));
            assert!(
                fs::metadata(&f).map(|m| m.len() > 0).unwrap_or(false),
                "{f:?}"
            );
        }
    }
    let m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["master_seed"], 3);
    assert_eq!(m["scenarios"].as_array().unwrap().len(), 12);
    // Same seed, same bytes.
    let d2 = tmp("scen2");
    ok(&["scenarios", "--seed", "3", "--out", s(&d2)]);
    assert_eq!(
        fs::read(d.join("scenario_07.csv")).unwrap(),
        fs::read(d2.join("scenario_07.csv")).unwrap()
    );
}

/// `--cols`/`--rows` generate the scenarios on that many of the paper's 10 m cells from its
/// south-west corner; a size out of range names the option, and a folder of scenarios
/// keeps its own grid.
#[test]
fn scenarios_on_a_grid_of_any_size_keep_the_papers_cells() {
    let d = tmp("grid");
    ok(&["scenarios", "--cols", "13", "--rows", "7", "--out", s(&d)]);
    let paper = tidepool_core::Grid::paper();
    for i in [1, 7] {
        let f = tidepool_core::io::read_field_csv(&d.join(format!("scenario_{i:02}.csv"))).unwrap();
        let g = f.grid();
        assert_eq!((g.cols(), g.rows()), (13, 7));
        assert_eq!((g.dx_m(), g.dy_m()), (paper.dx_m(), paper.dy_m()));
        assert!((g.lon0() - paper.lon0()).abs() < 1e-9 && (g.lat0() - paper.lat0()).abs() < 1e-9);
    }
    let out = tidepool(&["scenarios", "--cols", "1", "--out", s(&d)]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--cols 1"));
    let out = tidepool(&[
        "simulate",
        "--scenarios",
        s(&d),
        "--rows",
        "9",
        "--out",
        s(&d),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--scenarios folder"));
}

/// `bench missions` runs each planner on each scenario in its own process and writes one
/// row per mission: the mission's rules kept, a time and a peak memory.
#[test]
fn bench_missions_writes_a_row_per_planner_and_scenario() {
    let d = tmp("bench");
    let csv = d.join("bench.csv");
    #[rustfmt::skip]
    let out = ok(&[
        "bench", "missions", "--planners", "mi,entropy", "--scenarios", "1,7", "--cols", "15",
        "--rows", "9", "--budget", "24", "--max-waypoints", "6", "--out", s(&csv),
    ]);
    let text = fs::read_to_string(&csv).unwrap();
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 4, "{text}");
    let h = r.headers().unwrap().clone();
    let col = |row: &csv::StringRecord, name: &str| {
        row[h.iter().position(|x| x == name).unwrap()].to_string()
    };
    for row in &rows {
        assert_eq!(
            (col(row, "cols"), col(row, "rows")),
            ("15".into(), "9".into())
        );
        assert_eq!(col(row, "samples"), "24");
        assert!(col(row, "waypoints").parse::<usize>().unwrap() <= 6);
        assert!(col(row, "seconds").parse::<f64>().unwrap() > 0.0);
        assert!(col(row, "peak_mb").parse::<f64>().unwrap() > 1.0);
    }
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(csv.with_extension("json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 4);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("mi,2,") && stdout.contains("entropy,2,"),
        "{stdout}"
    );
}

#[test]
fn reconstruct_bad_input_names_file_and_line() {
    let d = tmp("bad");
    ok(&["scenarios", "--seed", "1", "--out", s(&d)]);
    let bad = d.join("bad_samples.csv");
    fs::write(
        &bad,
        "Longitude,Latitude,Total Water Column (m)\n-118.5,34.086,1.0\n-118.5,34.086,abc\n",
    )
    .unwrap();
    let out_csv = d.join("est.csv");
    let grid = d.join("scenario_01.csv");
    let args = [
        "reconstruct",
        "--method",
        "v4",
        "--samples",
        s(&bad),
        "--grid",
        s(&grid),
        "--out",
        s(&out_csv),
    ];
    let out = tidepool(&args);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad_samples.csv:3"), "{err}");
    let out = tidepool(&[
        "reconstruct",
        "--method",
        "nope",
        "--samples",
        s(&bad),
        "--grid",
        s(&d.join("scenario_01.csv")),
        "--out",
        s(&out_csv),
    ]);
    assert!(!out.status.success());
}

/// Seed 1's scenarios in `d/scenarios` and the random planner's run on `scenario` (with
/// `extra` simulate options) in `d/runs`.
fn random_run(d: &Path, scenario: &str, extra: &[&str]) -> (PathBuf, PathBuf) {
    let (scen, runs) = (d.join("scenarios"), d.join("runs"));
    ok(&["scenarios", "--seed", "1", "--out", s(&scen)]);
    let mut args = vec!["simulate", "--planner", "random", "--scenarios", s(&scen)];
    args.extend(["--scenario", scenario, "--out", s(&runs)]);
    args.extend(extra);
    ok(&args);
    (scen, runs)
}

#[test]
fn simulate_then_reconstruct_and_evaluate() {
    let d = tmp("sim");
    let (scen, runs) = random_run(&d, "2", &[]);
    let samples = runs.join("random/scenario_02_samples.csv");
    let text = fs::read_to_string(&samples).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "Longitude,Latitude,Total Water Column (m)"
    );
    assert_eq!(text.lines().count(), 191);
    let est = d.join("est.csv");
    ok(&[
        "reconstruct",
        "--method",
        "gp",
        "--samples",
        s(&samples),
        "--grid",
        s(&scen.join("scenario_02.csv")),
        "--hyper",
        "ell=50,sf2=20,sn2=0.01",
        "--out",
        s(&est),
    ]);
    let j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("est.csv.json")).unwrap()).unwrap();
    assert_eq!(j["ell"], 50.0);
    assert!(j["lml"].as_f64().unwrap().is_finite());
    let est_text = fs::read_to_string(&est).unwrap();
    assert_eq!(est_text.lines().count(), 3 + 861);
    assert_eq!(est_text.lines().nth(3).unwrap().split(',').count(), 4);
    // The sample file and the run record give the same scores.
    let out = ok(&[
        "evaluate",
        "--scenarios",
        s(&scen),
        "--runs",
        s(&samples),
        "--out",
        s(&d.join("e1")),
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("Table 1"));
    ok(&[
        "evaluate",
        "--scenarios",
        s(&scen),
        "--runs",
        s(&runs.join("random/scenario_02_run.json")),
        "--out",
        s(&d.join("e2")),
    ]);
    let scores = |p: &str| -> serde_json::Value {
        serde_json::from_str(&fs::read_to_string(d.join(p).join("scores.json")).unwrap()).unwrap()
    };
    // Same run, same scores, same who and kind (the sample file is read via its record).
    assert_eq!(scores("e1"), scores("e2"));
    assert_eq!(scores("e1")[0]["kind"], "robot");
    assert_eq!(scores("e1")[0]["who"], "random");
    // Naming the same run twice counts it once.
    ok(&[
        "evaluate",
        "--scenarios",
        s(&scen),
        "--runs",
        s(&runs),
        s(&runs.join("random")),
        "--out",
        s(&d.join("e3")),
    ]);
    assert_eq!(scores("e3").as_array().unwrap().len(), 1);
    // A bare sample file (no record beside it) is a human run named after its folder.
    let bare = d.join("p07");
    fs::create_dir_all(&bare).unwrap();
    fs::copy(&samples, bare.join("scenario_02_samples.csv")).unwrap();
    ok(&[
        "evaluate",
        "--scenarios",
        s(&scen),
        "--runs",
        s(&bare),
        "--out",
        s(&d.join("e4")),
    ]);
    assert_eq!(scores("e4")[0]["kind"], "human");
    assert_eq!(scores("e4")[0]["who"], "p07");
    // The same run scored against another seed's fields is refused, naming the run.
    let other = d.join("other");
    ok(&["scenarios", "--seed", "2", "--out", s(&other)]);
    let out = tidepool(&[
        "evaluate",
        "--scenarios",
        s(&other),
        "--runs",
        s(&runs),
        "--out",
        s(&d.join("e5")),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("random") && err.contains("not taken on this field"),
        "{err}"
    );
}

#[test]
fn field_folder_without_manifest_is_numbered_by_file_name() {
    let d = tmp("nomanifest");
    let scen = d.join("scen");
    ok(&["scenarios", "--seed", "1", "--out", s(&scen)]);
    let plain = d.join("plain");
    fs::create_dir_all(&plain).unwrap();
    for i in [2usize, 11] {
        fs::copy(
            scen.join(format!("scenario_{i:02}.csv")),
            plain.join(format!("field{i}.csv")),
        )
        .unwrap();
    }
    let runs = d.join("runs");
    ok(&[
        "simulate",
        "--planner",
        "random",
        "--scenarios",
        s(&scen),
        "--scenario",
        "11",
        "--out",
        s(&runs),
    ]);
    ok(&[
        "evaluate",
        "--scenarios",
        s(&plain),
        "--runs",
        s(&runs),
        "--no-over-time",
        "--out",
        s(&d.join("e")),
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("e/scores.json")).unwrap()).unwrap();
    assert_eq!(v[0]["scenario"], 11);
    assert_eq!(v[0]["family"], "mixture");
    fs::write(plain.join("notes.csv"), "x").unwrap();
    let out = tidepool(&[
        "evaluate",
        "--scenarios",
        s(&plain),
        "--runs",
        s(&runs),
        "--out",
        s(&d.join("e2")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no scenario number"));
}

#[test]
fn refit_every_and_segment_cap_are_recorded_with_the_run_and_each_held_fit_says_so() {
    let d = tmp("refit");
    #[rustfmt::skip]
    ok(&[
        "simulate", "--planner", "mi", "--cols", "15", "--rows", "9", "--budget", "30",
        "--max-waypoints", "8", "--refit-every", "3", "--out", s(&d),
    ]);
    let run: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("mi/scenario_01_run.json")).unwrap())
            .unwrap();
    assert_eq!(run["planner"]["refit_every"], 3);
    let notes: Vec<String> = run["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|st| !st["fit"].is_null())
        .map(|st| st["fit"]["notes"].to_string())
        .collect();
    assert!(notes.len() >= 4, "{notes:?}");
    for (i, n) in notes.iter().enumerate() {
        let held = n.contains("hyperparameters held from the fit");
        assert_eq!(held, i % 3 != 0, "fit {i}: {n}");
    }
    // A segment cap is recorded with the run as well.
    let capped = d.join("capped");
    #[rustfmt::skip]
    ok(&[
        "simulate", "--planner", "variance_rate", "--cols", "15", "--rows", "9", "--budget",
        "30", "--max-waypoints", "8", "--segment-cap", "2", "--out", s(&capped),
    ]);
    let run: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(capped.join("variance_rate/scenario_01_run.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(run["planner"]["segment_cap"], 2);
    assert!(
        run["planner"].get("refit_every").is_none(),
        "the default is not written"
    );
    let out = tidepool(&["simulate", "--planner", "mi", "--refit-every", "0"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--refit-every must be at least 1"),
        "{err}"
    );
}

#[test]
fn simulate_runs_a_planner_in_another_process_and_a_failing_one_is_named() {
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tidepool-external/tests/planners/first_unsampled.py");
    let planner = format!("exec:{py} {}", script.display());
    let d = tmp("exec");
    #[rustfmt::skip]
    ok(&[
        "simulate", "--planner", &planner, "--scenario", "2", "--budget", "40",
        "--max-waypoints", "10", "--out", s(&d),
    ]);
    // Its folder is a safe name for the command; its record names the command itself.
    let folders: Vec<PathBuf> = fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(folders.len(), 1, "{folders:?}");
    let name = folders[0]
        .file_name()
        .unwrap()
        .to_string_lossy()
        .to_string();
    assert!(name.starts_with("exec_") && !name.contains(' '), "{name}");
    let run: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(folders[0].join("scenario_02_run.json")).unwrap())
            .unwrap();
    assert_eq!(run["who"], planner.as_str());
    let command = &planner["exec:".len()..];
    assert_eq!(
        run["external"],
        serde_json::json!({"command": command, "name": "first_unsampled", "version": "1.0",
                           "options": {"order": "row-major"}})
    );
    // The planner's rule, the first cell not yet sampled: from the start in the north-west
    // corner down column 0 (21 cells), then one cell east at a time along row 0.
    let waypoints: Vec<(u64, u64)> = run["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["col"].as_u64().unwrap(), w["row"].as_u64().unwrap()))
        .collect();
    assert_eq!(waypoints, (0..10).map(|c| (c, 0)).collect::<Vec<_>>());
    assert_eq!(run["samples"].as_array().unwrap().len(), 21 + 9);
    let out = tidepool(&[
        "simulate",
        "--planner",
        "exec:sh -c 'exit 3'",
        "--scenario",
        "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("planner exec:sh -c 'exit 3': ended")
            && err.contains("exit status: 3"),
        "{err}"
    );
}

#[test]
fn bad_arguments_are_errors_not_panics() {
    for args in [
        &[
            "reproduce",
            "--seed",
            "18446744073709551615",
            "--repeats",
            "2",
            "--no-figures",
        ][..],
        &["reproduce", "--planners", "entropy,entropy", "--no-figures"],
        &["reproduce", "--planners", "nope", "--no-figures"],
        &["reproduce", "--coords", "deg,deg", "--no-figures"],
        &["reproduce", "--mixture-sd", "30,8", "--no-figures"],
        &["reproduce", "--mixture-sd", "8", "--no-figures"],
        &["reproduce", "--scenarios", "0", "--no-figures"],
        &["simulate", "--mean-scale", "weird"],
    ] {
        let out = tidepool(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(err.contains("error"), "{args:?}: {err}");
    }
}

#[test]
fn reproduce_is_identical_at_any_thread_count() {
    let a = tmp("rep1");
    let b = tmp("rep2");
    let common = [
        "reproduce",
        "--seed",
        "5",
        "--no-figures",
        "--planners",
        "entropy,random",
    ];
    let run = |d: &Path, threads: &str| {
        let mut args = common.to_vec();
        args.extend(["--threads", threads, "--out", s(d)]);
        ok(&args)
    };
    let out = run(&a, "1");
    run(&b, "2");
    assert!(String::from_utf8_lossy(&out.stdout).contains("GMM fields"));
    for f in [
        "results/scores.json",
        "results/table1.csv",
        "runs/entropy/scenario_03_samples.csv",
    ] {
        assert_eq!(
            fs::read(a.join(f)).unwrap(),
            fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
}

#[test]
fn summary_figures_are_the_family_boxes_only_and_record_the_planner_options() {
    let d = tmp("summary-figures");
    ok(&[
        "reproduce",
        "--scenarios",
        "2",
        "--summary-figures",
        "--no-over-time",
        "--planners",
        "random,lawnmower",
        "--kernel",
        "matern32",
        "--out",
        s(&d),
    ]);
    let mut names: Vec<String> = fs::read_dir(d.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let want: Vec<String> = ["gp", "v4_deg", "v4_m"]
        .iter()
        .flat_map(|k| [format!("families_{k}.png"), format!("families_{k}.svg")])
        .collect();
    assert_eq!(names, want);
    let svg = fs::read_to_string(d.join("figures/families_gp.svg")).unwrap();
    assert!(svg.contains("robot random") && svg.contains("GMM fields"));
    // The run record carries the planner options it ran with.
    let run: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(d.join("runs/lawnmower/scenario_01_run.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(run["planner"]["gp"]["kernel"], "matern32");
}

#[test]
fn reproduce_runs_n_fresh_scenarios_per_family() {
    let d = tmp("many");
    let out = ok(&[
        "reproduce",
        "--scenarios",
        "3",
        "--no-figures",
        "--planners",
        "random,lawnmower",
        "--out",
        s(&d),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    let random = text
        .lines()
        .find(|l| l.starts_with("gp") && l.contains("random"))
        .unwrap_or_else(|| panic!("no GP random row in\n{text}"));
    assert!(
        random.contains("n=6") && random.matches("n=3").count() == 2,
        "{random}"
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("scenarios/manifest.json")).unwrap())
            .unwrap();
    let families: Vec<&str> = manifest["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["family"].as_str().unwrap())
        .collect();
    assert_eq!(
        families,
        ["gp", "gp", "gp", "mixture", "mixture", "mixture"]
    );
    // The first three fields are the paper set's first three: ids draw their own streams.
    let paper = tmp("many-paper");
    ok(&["scenarios", "--out", s(&paper)]);
    assert_eq!(
        fs::read(d.join("scenarios/scenario_02.csv")).unwrap(),
        fs::read(paper.join("scenario_02.csv")).unwrap()
    );
}

/// `reproduce --cols --rows` runs the study on a larger area of the paper's cells, with
/// the budget and waypoints given: the manifest names the grid and the rules, every field
/// is that grid, every run keeps the rules, and the lattice floor has the budget's cells.
#[test]
fn reproduce_on_a_larger_grid_keeps_its_size_and_rules() {
    let d = tmp("larger");
    #[rustfmt::skip]
    let out = ok(&[
        "reproduce", "--cols", "45", "--rows", "23", "--budget", "60", "--max-waypoints", "12",
        "--planners", "entropy,mi,lattice", "--scenarios", "1", "--resamples", "0",
        "--no-figures", "--out", s(&d),
    ]);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("lattice: 60 cells on a 10 x 6 lattice"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(
        (m["grid"]["cols"].as_u64(), m["grid"]["rows"].as_u64()),
        (Some(45), Some(23))
    );
    assert_eq!(m["mission"]["budget"], 60);
    assert_eq!(m["mission"]["max_waypoints"], 12);
    for i in [1, 2] {
        let f =
            tidepool_core::io::read_field_csv(&d.join(format!("scenarios/scenario_{i:02}.csv")))
                .unwrap();
        assert_eq!((f.grid().cols(), f.grid().rows()), (45, 23));
        for who in ["entropy", "mi"] {
            let run: serde_json::Value = serde_json::from_str(
                &fs::read_to_string(d.join(format!("runs/{who}/scenario_{i:02}_run.json")))
                    .unwrap(),
            )
            .unwrap();
            assert_eq!(run["samples"].as_array().unwrap().len(), 60, "{who} {i}");
            assert!(
                run["waypoints"].as_array().unwrap().len() <= 12,
                "{who} {i}"
            );
        }
    }
}

#[test]
fn a_vehicle_log_off_the_cell_centres_scores_as_its_binned_samples() {
    let d = tmp("log");
    let (scen, runs) = random_run(&d, "3", &["--budget", "60"]);
    let samples = runs.join("random/scenario_03_samples.csv");
    // Each sample logged twice, a third of a cell north-east and south-west of its centre,
    // with times: binned, the same samples (the mean of two equal values).
    let (dlon, dlat) = (10.0 / 92_287.208 / 3.0, 10.0 / 110_923.991_2 / 3.0);
    let mut log = String::from("time,lon,lat,chlorophyll\n");
    for (i, line) in fs::read_to_string(&samples)
        .unwrap()
        .lines()
        .skip(1)
        .enumerate()
    {
        let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
        log += &format!("{},{},{},{}\n", 2 * i, v[0] + dlon, v[1] + dlat, v[2]);
        log += &format!("{},{},{},{}\n", 2 * i + 1, v[0] - dlon, v[1] - dlat, v[2]);
    }
    let vehicle = d.join("auv");
    fs::create_dir_all(&vehicle).unwrap();
    fs::write(vehicle.join("scenario_03_log.csv"), &log).unwrap();
    let grid = scen.join("scenario_03.csv");
    let est = |flag: &str, file: &std::path::Path, out: &str| {
        let out = d.join(out);
        let run = ok(&[
            "reconstruct",
            "--method",
            "v4",
            flag,
            s(file),
            "--grid",
            s(&grid),
            "--out",
            s(&out),
        ]);
        (
            fs::read_to_string(&out).unwrap(),
            String::from_utf8_lossy(&run.stderr).into_owned(),
        )
    };
    let (from_samples, _) = est("--samples", &samples, "a.csv");
    let (from_log, said) = est("--log", &vehicle.join("scenario_03_log.csv"), "b.csv");
    assert_eq!(from_log, from_samples);
    assert!(said.contains("120 rows binned into 60 cells"), "{said}");
    let bare = d.join("p01");
    fs::create_dir_all(&bare).unwrap();
    fs::copy(&samples, bare.join("scenario_03_samples.csv")).unwrap();
    let scores = |runs: &std::path::Path, out: &str| -> serde_json::Value {
        ok(&[
            "evaluate",
            "--scenarios",
            s(&scen),
            "--runs",
            s(runs),
            "--out",
            s(&d.join(out)),
        ]);
        let j: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(d.join(out).join("scores.json")).unwrap())
                .unwrap();
        j[0]["scores"].clone()
    };
    assert_eq!(scores(&vehicle, "e_log"), scores(&bare, "e_samples"));
    // A row outside the area is refused, naming its line.
    fs::write(
        vehicle.join("scenario_03_log.csv"),
        log + "999,-118.0,34.0,1\n",
    )
    .unwrap();
    let out = tidepool(&[
        "reconstruct",
        "--method",
        "v4",
        "--log",
        s(&vehicle.join("scenario_03_log.csv")),
        "--grid",
        s(&grid),
        "--out",
        s(&d.join("c.csv")),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("scenario_03_log.csv:122:"),
        "{err}"
    );
    assert!(err.contains("outside the area"), "{err}");
}

#[test]
fn scattered_points_import_to_a_field_folder_that_simulate_runs_on() {
    let d = tmp("points");
    // 200 points of a smooth surface scattered over a bay near 48.3 N (a deterministic
    // spiral, so the test needs no random numbers).
    let mut csv = String::from("lon,lat,chl\n");
    for i in 0..200 {
        let t = i as f64 / 200.0;
        let (a, r) = (t * 37.0, 0.5 * t.sqrt());
        let (x, y) = (0.5 + r * a.cos(), 0.5 + r * a.sin());
        let (lon, lat) = (
            -4.60 + 0.15 * x.clamp(0.0, 1.0),
            48.30 + 0.08 * y.clamp(0.0, 1.0),
        );
        csv += &format!("{lon},{lat},{}\n", 5.0 + 3.0 * x - 2.0 * y);
    }
    let points = d.join("survey.csv");
    fs::write(&points, csv).unwrap();
    let out = d.join("bay");
    let run = ok(&[
        "import",
        s(&points),
        "--window",
        "-4.60,48.30,-4.45,48.38",
        "--cells",
        "12,8",
        "--out",
        s(&out),
    ]);
    let said = String::from_utf8_lossy(&run.stderr);
    assert!(
        said.contains("200 points in ") && said.contains("of 96 cells"),
        "{said}"
    );
    let manifest = fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"family\": \"field\""), "{manifest}");
    ok(&[
        "simulate",
        "--scenarios",
        s(&out),
        "--planner",
        "lawnmower",
        "--budget",
        "30",
        "--out",
        s(&d.join("sim")),
    ]);
    // Points need their area and a grid; a point outside the window names its line.
    let e = tidepool(&[
        "import",
        s(&points),
        "--cells",
        "12,8",
        "--out",
        s(&d.join("x")),
    ]);
    assert!(String::from_utf8_lossy(&e.stderr).contains("give --window"));
    let e = tidepool(&[
        "import",
        s(&points),
        "--window",
        "-4.60,48.30,-4.50,48.38",
        "--cells",
        "12,8",
        "--out",
        s(&d.join("y")),
    ]);
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(
        !e.status.success() && err.contains("survey.csv:") && err.contains("outside the area"),
        "{err}"
    );
}

#[test]
fn a_time_budget_at_a_speed_ends_runs_at_its_track_length_and_the_tables_say_so() {
    let d = tmp("metres");
    let scen = d.join("scen");
    ok(&["scenarios", "--seed", "2", "--out", s(&scen)]);
    let runs = d.join("runs");
    // 400 s at 1.5 m/s: 600 m of track on the paper's 10 m cells.
    ok(&[
        "simulate",
        "--scenarios",
        s(&scen),
        "--scenario",
        "4",
        "--planner",
        "mi",
        "--budget-s",
        "400",
        "--at-speed",
        "1.5",
        "--out",
        s(&runs),
    ]);
    let run: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(runs.join("mi/scenario_04_run.json")).unwrap())
            .unwrap();
    assert_eq!(run["rules"]["budget_m"], 600.0);
    let travelled = run["travelled_m"].as_f64().unwrap();
    assert!(
        (travelled - 600.0).abs() < 1e-6,
        "the last leg spends the budget: {travelled}"
    );
    let samples = run["samples"].as_array().unwrap().len();
    assert!(samples > 20 && samples < 190, "{samples} cells in 600 m");
    let out = d.join("eval");
    ok(&[
        "evaluate",
        "--scenarios",
        s(&scen),
        "--runs",
        s(&runs),
        "--out",
        s(&out),
    ]);
    let table = fs::read_to_string(out.join("runs.csv")).unwrap();
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let first: Vec<&str> = table.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first[col("budget")], "600 m");
    assert_eq!(first[col("travelled_m")].parse::<f64>().unwrap(), 600.0);
    let e = tidepool(&["simulate", "--budget-s", "400", "--out", s(&d.join("x"))]);
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(!e.status.success() && err.contains("--at-speed"), "{err}");
}
