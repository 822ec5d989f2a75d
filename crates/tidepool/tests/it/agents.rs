//! End-to-end tests of `tidepool agents`: virtual participants written in the export's
//! layout, scored by `tidepool evaluate`, repeatable by seed, refusing bad arguments.

use crate::common::*;

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use tidepool_core::record::{PARTICIPANTS_FILE, ParticipantRecord, RunKind, RunRecord};

/// Every file below `dir`, by path relative to it, with its bytes; `manifest.json` is left
/// out (it records the command line, output folder included).
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, p: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in fs::read_dir(p).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if p.file_name().is_some_and(|n| n != "manifest.json") {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn participants(dir: &Path) -> Vec<ParticipantRecord> {
    serde_json::from_str(&fs::read_to_string(dir.join(PARTICIPANTS_FILE)).unwrap()).unwrap()
}

#[test]
fn agents_play_the_study_and_evaluate_scores_them() {
    let d = tmp("study");
    let (sc, ag) = (d.join("sc"), d.join("ag"));
    let out = ok(&[
        "agents",
        "--participants",
        "4",
        "--scenarios",
        s(&sc),
        "--out",
        s(&ag),
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("48 runs"));
    // The missing scenario folder was made with the paper's set, as `serve` makes it.
    assert!(sc.join("manifest.json").exists());

    let ps = participants(&ag);
    assert_eq!(ps.len(), 4);
    let mut strategies: Vec<_> = ps.iter().map(|p| p.strategy.clone().unwrap()).collect();
    assert_eq!(
        strategies,
        [
            "agent_coverage",
            "agent_maxima",
            "agent_boundaries",
            "agent_coverage_boundaries"
        ]
    );
    strategies.dedup();
    assert_eq!(strategies.len(), 4);
    assert_eq!(ps[0].code, "agent-01-coverage");
    assert_eq!(
        ps[3].survey.as_ref().unwrap().strategies,
        ["coverage", "boundaries"]
    );
    let mut runs = 0;
    for p in &ps {
        assert_eq!(p.kind, RunKind::Agent);
        assert_eq!(p.order_kind, tidepool_study::Order::Fixed);
        assert_eq!(p.order, (1..=12).collect::<Vec<_>>());
        for id in &p.order {
            let f = ag
                .join(&p.folder)
                .join(format!("scenario_{id:02}_run.json"));
            let run: RunRecord = serde_json::from_str(&fs::read_to_string(&f).unwrap()).unwrap();
            assert_eq!(run.kind, RunKind::Agent, "{f:?}");
            assert_eq!(run.who, p.code);
            assert_eq!(run.scenario, *id);
            assert_eq!(run.samples.len(), 190, "{f:?}");
            assert!(run.waypoints.len() <= 1000);
            let csv = f.with_file_name(format!("scenario_{id:02}_samples.csv"));
            assert!(csv.exists(), "{csv:?}");
            runs += 1;
        }
    }
    assert_eq!(runs, 48);
    let all = files(&ag);
    assert_eq!(
        all.keys()
            .filter(|k| k.to_string_lossy().ends_with("_run.json"))
            .count(),
        48
    );

    ok(&[
        "evaluate",
        "--scenarios",
        s(&sc),
        "--runs",
        s(&ag),
        "--out",
        s(&d.join("ev")),
    ]);
    let scores: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("ev/scores.json")).unwrap()).unwrap();
    let scores = scores.as_array().unwrap();
    assert_eq!(scores.len(), 48);
    assert!(
        scores.iter().all(|r| r["kind"] == "agent"),
        "{:?}",
        scores[0]
    );

    // The same seed gives the same bytes; another seed other paths.
    let again = d.join("again");
    ok(&["agents", "--scenarios", s(&sc), "--out", s(&again)]);
    assert_eq!(files(&again), all);
    let other = d.join("other");
    ok(&[
        "agents",
        "--scenarios",
        s(&sc),
        "--seed",
        "2",
        "--out",
        s(&other),
    ]);
    let other = files(&other);
    assert_eq!(other.len(), all.len());
    let p = Path::new("agent-02-maxima/scenario_05_run.json");
    assert_ne!(other[p], all[p]);
}

#[test]
fn orders_are_the_servers_and_strategies_cycle() {
    let d = tmp("orders");
    let (sc, ag) = (d.join("sc"), d.join("ag"));
    ok(&[
        "agents",
        "--participants",
        "3",
        "--strategies",
        "maxima,agent_boundaries",
        "--order",
        "counterbalanced",
        "--scenarios",
        s(&sc),
        "--out",
        s(&ag),
    ]);
    let ps = participants(&ag);
    let codes: Vec<&str> = ps.iter().map(|p| p.code.as_str()).collect();
    assert_eq!(
        codes,
        ["agent-01-maxima", "agent-02-boundaries", "agent-03-maxima"]
    );
    // Rows of the Williams square the server gives its participants 0, 1, 2.
    assert_eq!(ps[0].order, [1, 2, 12, 3, 11, 4, 10, 5, 9, 6, 8, 7]);
    assert_eq!(ps[1].order, [2, 3, 1, 4, 12, 5, 11, 6, 10, 7, 9, 8]);
    assert!(
        ps.iter()
            .all(|p| p.order_kind == tidepool_study::Order::Counterbalanced)
    );
    // The run files are named by scenario, whatever the order.
    assert!(ag.join("agent-03-maxima/scenario_12_run.json").exists());

    // Random orders: permutations of the 12 fields, the same for the same --order-seed
    // (the server's rule), different for another.
    let random = |seed: &str, name: &str| {
        let out = d.join(name);
        ok(&[
            "agents",
            "--participants",
            "2",
            "--order",
            "random",
            "--order-seed",
            seed,
            "--scenarios",
            s(&sc),
            "--out",
            s(&out),
        ]);
        participants(&out)
            .into_iter()
            .map(|p| p.order)
            .collect::<Vec<_>>()
    };
    let (a, b, c) = (random("5", "r5"), random("5", "r5b"), random("6", "r6"));
    assert_eq!(a, b);
    assert_ne!(a, c);
    for o in a.iter().chain(&c) {
        let mut sorted = o.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (1..=12).collect::<Vec<_>>());
    }
    let mut cfg = tidepool_study::StudyConfig::new(
        (1..=12)
            .map(|id| tidepool_study::StudyScenario {
                id,
                field: tidepool_core::Field::new(
                    tidepool_core::Grid::paper(),
                    vec![0.0; tidepool_core::Grid::paper().len()],
                )
                .unwrap(),
            })
            .collect(),
        "orders-test-token",
    );
    cfg.order = tidepool_study::Order::Random;
    cfg.order_seed = 5;
    assert_eq!(a[1], cfg.order_for(1));
}

#[test]
fn bad_arguments_are_refused_with_a_message() {
    let d = tmp("bad");
    let sc = d.join("sc");
    let out_dir = d.join("ag");
    let fails = |extra: &[&str], needle: &str| {
        let mut args = vec!["agents", "--scenarios", s(&sc), "--out", s(&out_dir)];
        args.extend_from_slice(extra);
        let out = tidepool(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{extra:?} succeeded");
        assert!(err.contains(needle), "{extra:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    };
    fails(&["--strategies", "coverage,zigzag"], "zigzag");
    fails(&["--participants", "0"], "--participants");
    fails(&["--order", "sideways"], "sideways");
    assert!(!out_dir.exists(), "nothing is written on bad arguments");
}

/// A study file rehearsed by agents: each meets the conditions the server would give it, is
/// shown the server's suggestions in the assisted one and takes them with its probability,
/// and answers the file's grouping question.
#[test]
fn agents_rehearse_a_study_file_with_an_assisted_condition() {
    let d = tmp("agents-study");
    let study = d.join("study.toml");
    let text = template_study(
        "[1, 2, 3, 4]",
        &[("unassisted", None), ("assisted", Some("variance_rate"))],
    )
    .replace("budget = 190", "budget = 60");
    fs::write(&study, text).unwrap();
    let ag = d.join("ag");
    ok(&[
        "agents",
        "--study",
        s(&study),
        "--participants",
        "2",
        "--strategies",
        "coverage,maxima",
        "--accept",
        "1",
        "--accept-for",
        "maxima=0",
        "--out",
        s(&ag),
    ]);
    let ps = participants(&ag);
    let names = |p: &ParticipantRecord| -> Vec<String> { p.conditions.values().cloned().collect() };
    assert_eq!(
        names(&ps[0]),
        ["unassisted", "assisted", "unassisted", "assisted"]
    );
    assert_eq!(
        names(&ps[1]),
        ["assisted", "unassisted", "assisted", "unassisted"]
    );
    let options = ["computer science or robotics", "oceanography or biology"];
    for (i, p) in ps.iter().enumerate() {
        let answers = &p.survey.as_ref().unwrap().answers;
        assert_eq!(answers["background"], options[i], "{answers:?}");
        for (&id, condition) in &p.conditions {
            let run: RunRecord = serde_json::from_str(
                &fs::read_to_string(
                    ag.join(&p.folder)
                        .join(format!("scenario_{id:02}_run.json")),
                )
                .unwrap(),
            )
            .unwrap();
            assert_eq!(run.samples.len(), 60);
            let shown: Vec<_> = run.steps.iter().map(|s| s.suggestion).collect();
            if condition == "unassisted" {
                assert!(shown.iter().all(Option::is_none), "{}: {id}", p.code);
                continue;
            }
            assert!(shown.iter().all(Option::is_some), "{}: {id}", p.code);
            let taken = shown.iter().flatten().filter(|s| s.taken).count();
            if i == 0 {
                // coverage takes every suggestion: its path is the assistant's.
                assert_eq!(taken, shown.len());
                for (step, s) in run.steps.iter().zip(shown.iter().flatten()) {
                    assert_eq!(step.waypoint, s.cell);
                }
            } else {
                // maxima takes none (it may still land on one by its own choice).
                assert!(taken <= 1, "{taken}");
            }
        }
    }
    report_shows_conditions_and_groups(&d, &study, &ag, &ps);
    // Refused: a probability outside [0, 1], an unknown strategy, --order with --study.
    for (args, says) in [
        (vec!["--accept", "1.5"], "not a probability"),
        (vec!["--accept-for", "luck=0.5"], "unknown strategy"),
        (vec!["--accept-for", "maxima"], "STRATEGY=P"),
        (vec!["--order", "random"], "cannot be used with"),
    ] {
        let mut all = vec!["agents", "--study", s(&study), "--out", s(&ag)];
        all.extend(args);
        let out = tidepool(&all);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{all:?} succeeded");
        assert!(e.contains(says) && !e.contains("panicked"), "{all:?}: {e}");
    }
}

/// The rehearsal's report, with the assisting planner alone on the same fields at the same
/// budget: every number of the condition and group tables recomputed here from the run
/// records and the per-run scores of `tables/runs.json`.
fn report_shows_conditions_and_groups(d: &Path, study: &Path, ag: &Path, ps: &[ParticipantRecord]) {
    let robot = d.join("robot");
    for field in ["1", "2", "3", "4"] {
        ok(&[
            "simulate",
            "--planner",
            "variance_rate",
            "--scenarios",
            s(&d.join("study-scenarios")),
            "--scenario",
            field,
            "--budget",
            "60",
            "--out",
            s(&robot),
        ]);
    }
    let rep = d.join("report");
    ok(&[
        "report",
        "--study",
        s(study),
        "--runs",
        s(ag),
        s(&robot),
        "--resamples",
        "200",
        "--no-over-time",
        "--out",
        s(&rep),
    ]);
    let table = |name: &str| -> Vec<serde_json::Value> {
        serde_json::from_str(&fs::read_to_string(rep.join(format!("tables/{name}.json"))).unwrap())
            .unwrap()
    };
    let gp = |rows: Vec<serde_json::Value>| -> Vec<serde_json::Value> {
        rows.into_iter()
            .filter(|r| r["reconstruction"] == "gp")
            .collect()
    };
    // Per-run GP RMSE, (who, field) -> value.
    let rmse: BTreeMap<(String, u64), f64> = gp(table("runs"))
        .iter()
        .map(|r| {
            let key = (
                r["who"].as_str().unwrap().to_string(),
                r["scenario"].as_u64().unwrap(),
            );
            (key, r["rmse"].as_f64().unwrap())
        })
        .collect();
    let near = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs().max(1.0);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // The runs of each condition, with their records.
    let mut by: BTreeMap<&str, Vec<(String, u64, RunRecord)>> = BTreeMap::new();
    for p in ps {
        for (&id, condition) in &p.conditions {
            let path = ag
                .join(&p.folder)
                .join(format!("scenario_{id:02}_run.json"));
            let run: RunRecord = serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap();
            by.entry(condition)
                .or_default()
                .push((p.code.clone(), id as u64, run));
        }
    }
    let conditions = gp(table("conditions"));
    assert_eq!(conditions.len(), 2);
    for row in &conditions {
        let runs = &by[row["condition"].as_str().unwrap()];
        let v: Vec<f64> = runs
            .iter()
            .map(|(w, f, _)| rmse[&(w.clone(), *f)])
            .collect();
        assert!(near(row["mean_rmse"].as_f64().unwrap(), mean(&v)), "{row}");
        let shown: Vec<_> = runs
            .iter()
            .flat_map(|r| r.2.steps.iter().filter_map(|s| s.suggestion))
            .collect();
        assert_eq!(row["suggested"], shown.len());
        assert_eq!(row["taken"], shown.iter().filter(|s| s.taken).count());
    }
    // Table 1 by condition holds the same means.
    let t1 = gp(table("table1_by_condition"));
    for row in &conditions {
        let label = format!("agents [{}]", row["condition"].as_str().unwrap());
        let t = t1
            .iter()
            .find(|t| t["method"] == label.as_str() && t["family"] == "all")
            .unwrap_or_else(|| panic!("{label} not in Table 1 by condition"));
        assert!(near(
            t["rmse"].as_f64().unwrap(),
            row["mean_rmse"].as_f64().unwrap()
        ));
    }
    // Against the planner alone: per field the condition's mean minus the robot's RMSE.
    let alone = gp(table("planner_alone"));
    assert_eq!(alone.len(), 2);
    for row in &alone {
        assert_eq!(row["planner"], "variance_rate");
        let runs = &by[row["condition"].as_str().unwrap()];
        let mut per: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for (w, f, _) in runs {
            per.entry(*f).or_default().push(rmse[&(w.clone(), *f)]);
        }
        let robot = |f: u64| rmse[&("variance_rate".to_string(), f)];
        let d: Vec<f64> = per.iter().map(|(f, v)| mean(v) - robot(*f)).collect();
        assert_eq!(row["fields"], d.len());
        assert!(
            near(row["mean_difference"].as_f64().unwrap(), mean(&d)),
            "{row}"
        );
        let better = runs
            .iter()
            .filter(|(w, f, _)| rmse[&(w.clone(), *f)] < robot(*f))
            .count();
        assert_eq!(row["runs_better"], better);
        assert_eq!(row["runs"], runs.len());
        assert!(row["note"].is_null(), "{row}");
    }
    // Acceptance over the mission: bins of 20 samples collected before each suggestion.
    let mut bins: BTreeMap<u64, (usize, usize)> = BTreeMap::new();
    for (_, _, run) in &by["assisted"] {
        let mut before = 0;
        for st in &run.steps {
            if let Some(g) = st.suggestion {
                let e = bins.entry(before as u64 / 20 * 20).or_default();
                e.0 += 1;
                e.1 += usize::from(g.taken);
            }
            before = st.samples_after;
        }
    }
    let acc: Vec<_> = table("acceptance")
        .into_iter()
        .filter(|r| r["by"] == "samples")
        .collect();
    assert_eq!(acc.len(), bins.len());
    for r in &acc {
        let (shown, taken) = bins[&(r["lo"].as_f64().unwrap() as u64)];
        assert_eq!(
            (r["suggested"].clone(), r["taken"].clone()),
            (shown.into(), taken.into())
        );
    }
    // Groups by the study file's group_by: one agent per background, each its own mean,
    // and U of the first group (by name) is 1 when its value is the larger.
    let groups = gp(table("groups"));
    let person_mean = |code: &str| -> f64 {
        let v: Vec<f64> = rmse
            .iter()
            .filter(|((w, _), _)| w == code)
            .map(|(_, v)| *v)
            .collect();
        mean(&v)
    };
    let (a, b) = (person_mean(&ps[0].code), person_mean(&ps[1].code));
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[0]["group"], "computer science or robotics");
    assert!(near(groups[0]["mean_rmse"].as_f64().unwrap(), a));
    assert!(near(groups[1]["mean_rmse"].as_f64().unwrap(), b));
    let test = &gp(table("group_tests"))[0];
    assert_eq!(test["test"], "mann_whitney");
    assert_eq!(
        test["statistic"].as_f64().unwrap(),
        if a > b { 1.0 } else { 0.0 }
    );
    assert!(near(test["p_value"].as_f64().unwrap(), 1.0));
    let html = fs::read_to_string(rep.join("index.html")).unwrap();
    for says in [
        "<h2>Conditions</h2>",
        "Table 1 by condition",
        "Participants against the planner alone",
        "Suggestions taken over the mission",
        "Groups by <code>background</code>",
        "Table 1 by group",
        "Per field by group",
    ] {
        assert!(html.contains(says), "the report page lacks {says:?}");
    }
    for fig in [
        "fig3_per_field_v4_by_condition",
        "fig4_per_field_gp_by_condition",
        "acceptance_over_mission",
        "acceptance_by_distance",
    ] {
        assert!(rep.join(format!("figures/{fig}.svg")).exists(), "{fig}");
    }
}

/// A planner in another process assists as a built-in one does: an agent that takes every
/// suggestion follows its rule (the first cell from the south-west that is not taken), one
/// process started afresh for each suggestion.
#[test]
fn an_exec_planner_assists_a_rehearsed_study_and_an_agent_taking_it_follows_its_rule() {
    let d = tmp("agents-exec");
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tidepool-external/tests/planners/first_unsampled.py");
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| "python3".into());
    let assist = format!("exec:{py} {}", script.display());
    let study = d.join("study.toml");
    let text = template_study("[1]", &[("assisted", Some(&assist))])
        .replace("budget = 190", "budget = 20");
    fs::write(&study, text).unwrap();
    let ag = d.join("ag");
    ok(&[
        "agents",
        "--study",
        s(&study),
        "--participants",
        "1",
        "--strategies",
        "coverage",
        "--accept",
        "1",
        "--out",
        s(&ag),
    ]);
    let p = &participants(&ag)[0];
    let run: RunRecord = serde_json::from_str(
        &fs::read_to_string(ag.join(&p.folder).join("scenario_01_run.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(run.samples.len(), 20);
    let (mut before, mut position) = (0, run.start);
    for step in &run.steps {
        let s = step.suggestion.expect("every step was shown a suggestion");
        assert!(s.taken && s.cell == step.waypoint, "{s:?}");
        // The rule over what was sampled before this step, and where the vehicle was.
        let taken: Vec<_> = run.samples[..before]
            .iter()
            .map(|x| x.cell)
            .chain([position])
            .collect();
        let rule = (0..21)
            .flat_map(|r| (0..41).map(move |c| tidepool_core::Cell::new(c, r)))
            .find(|c| !taken.contains(c))
            .unwrap();
        assert_eq!(step.waypoint, rule);
        (before, position) = (step.samples_after, step.waypoint);
    }
}
