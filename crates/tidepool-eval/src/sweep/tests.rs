use super::slurm::{
    SlurmError, SlurmOption, SlurmOptions, SlurmProblem, array_script, resubmit_list,
};
use super::*;
use crate::progress::Silent;

const PLAN: &str = r#"
scenarios = 1
planners = ["random", "lawnmower"]
[evaluation]
coords = ["m"]
[grid]
mixture_sd = [[8.0, 30.0], [20.0, 80.0]]
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tidepool-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn stats() -> StatsConfig {
    StatsConfig {
        resamples: 200,
        seed: 1,
        ..StatsConfig::default()
    }
}

fn tables(m: &Merged) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    (
        m.runs_csv.clone(),
        m.table1_csv.clone(),
        m.versus_csv.clone(),
    )
}

#[test]
fn a_shard_is_read_as_i_of_k_and_anything_else_is_refused_naming_why() {
    assert_eq!("2/8".parse(), Ok(Shard { index: 2, count: 8 }));
    assert_eq!(
        " 0 / 1 ".parse::<Shard>().map(|s| s.to_string()),
        Ok("0/1".into())
    );
    for (text, problem) in [
        ("3", "expected I/K, e.g. 0/4"),
        ("a/4", "I is not a whole number"),
        ("1/-4", "K is not a whole number"),
        ("4/4", "need 0 <= I < K"),
        ("0/0", "need 0 <= I < K"),
    ] {
        assert_eq!(
            text.parse::<Shard>().unwrap_err().problem,
            problem,
            "{text}"
        );
    }
}

#[test]
fn shards_partition_the_units_in_one_order() {
    let plan = parse_plan("p", PLAN).unwrap();
    let all = units(&plan);
    // 2 settings x 1 seed x 2 scenarios (one per family) x 2 planners.
    assert_eq!(all.len(), 8);
    assert_eq!(family_of(&plan, 1), Family::Gp);
    assert_eq!(family_of(&plan, 2), Family::Mixture);
    // Each of 2 shards gets both planners' units.
    for i in 0..2 {
        let mine = shard(all.clone(), Shard { index: i, count: 2 });
        for p in ["random", "lawnmower"] {
            assert_eq!(
                mine.iter().filter(|u| u.planner == p).count(),
                2,
                "shard {i} {p}"
            );
        }
    }
    let mut back: Vec<Unit> = (0..3)
        .flat_map(|i| shard(all.clone(), Shard { index: i, count: 3 }))
        .collect();
    back.sort_by_key(|u| all.iter().position(|v| v == u).unwrap());
    assert_eq!(back, all);
}

#[test]
fn sharded_and_resumed_sweeps_merge_to_the_same_bytes_and_a_gap_is_named() {
    let plan = parse_plan("p", PLAN).unwrap();
    let whole = tmp("whole");
    claim_folder(&whole, &plan).unwrap();
    let s = run_units(&plan, &whole, &units(&plan), &Silent);
    assert_eq!((s.ran, s.skipped, s.failed.len()), (8, 0, 0), "{s:?}");
    let reference = tables(&merge(&plan, &whole, &stats()).unwrap());

    let parts = tmp("parts");
    claim_folder(&parts, &plan).unwrap();
    for i in [2, 0] {
        run_units(
            &plan,
            &parts,
            &shard(units(&plan), Shard { index: i, count: 3 }),
            &Silent,
        );
    }
    // Shard 1 has not run: the merge refuses and names a unit of it.
    let missing = shard(units(&plan), Shard { index: 1, count: 3 });
    let e = merge(&plan, &parts, &stats()).unwrap_err();
    let SweepError::Incomplete {
        total,
        missing: gaps,
    } = &e
    else {
        panic!("{e}");
    };
    assert_eq!(*total, 8);
    assert_eq!(
        gaps.iter().map(|g| &g.unit).collect::<Vec<_>>(),
        missing.iter().collect::<Vec<_>>()
    );
    assert!(gaps.iter().all(|g| g.corrupt.is_none()), "{e}");
    assert_eq!(gaps[0].path, missing[0].path(&parts));
    let text = e.to_string();
    assert!(
        text.starts_with("3 of 8 units") && text.contains("missing"),
        "{text}"
    );
    assert!(
        text.contains(&missing[0].path(&parts).display().to_string()),
        "{text}"
    );
    assert_eq!(status(&plan, &parts, 3), vec![(3, 0), (0, 3), (2, 0)]);
    assert_eq!(
        resubmit_list(&status(&plan, &parts, 3)).as_deref(),
        Some("1")
    );
    run_units(&plan, &parts, &missing, &Silent);
    assert_eq!(tables(&merge(&plan, &parts, &stats()).unwrap()), reference);

    // A torn file (a writer killed mid-write without the rename) and a tampered one are
    // detected and redone; the rest are skipped.
    let torn = &units(&plan)[3];
    let bytes = std::fs::read(torn.path(&parts)).unwrap();
    std::fs::write(torn.path(&parts), &bytes[..bytes.len() / 2]).unwrap();
    let tampered = &units(&plan)[5];
    let text = std::fs::read_to_string(tampered.path(&parts)).unwrap();
    let changed = text.replacen("\"rmse\":", "\"rmse\":1", 1);
    assert_ne!(changed, text);
    std::fs::write(tampered.path(&parts), changed).unwrap();
    assert!(matches!(read_unit(&parts, torn), UnitState::Corrupt(_)));
    assert!(matches!(read_unit(&parts, tampered), UnitState::Corrupt(_)));
    let again = run_units(&plan, &parts, &units(&plan), &Silent);
    assert_eq!(
        (again.ran, again.redone, again.skipped),
        (2, 2, 6),
        "{again:?}"
    );
    assert_eq!(tables(&merge(&plan, &parts, &stats()).unwrap()), reference);
    // The blob-size figure's numbers: lawnmower's GP-model RMSE over random's, on the
    // mixture field (scenario 2) of each setting, by hand from the unit files.
    let m = merge(&plan, &parts, &stats()).unwrap();
    let gp = |u: &Unit| match read_unit(&parts, u) {
        UnitState::Done(r, _) => {
            crate::analysis::rmse_of(&r.scores, crate::evaluation::Reconstruction::Gp).unwrap()
        }
        other => panic!("{other:?}"),
    };
    for (setting, x) in [(0, 19.0), (1, 50.0)] {
        let unit = |planner: &str| Unit {
            setting,
            seed: 1,
            scenario: 2,
            planner: planner.into(),
        };
        let want = gp(&unit("lawnmower")) / gp(&unit("random"));
        let p = m
            .ratios
            .iter()
            .find(|p| p.axis == "mixture_sd" && p.x == x && p.planner == "lawnmower")
            .unwrap();
        assert_eq!((p.n, p.mean_ratio), (1, want));
    }
    assert!(
        String::from_utf8_lossy(&m.ratio_csv).starts_with("axis,x,family,planner,n,mean_ratio")
    );
    let head = String::from_utf8(reference.1.clone()).unwrap();
    assert!(head.starts_with("setting,mixture_sd_min,"), "{head}");
    assert!(head.contains("s001,20.0,80.0,"), "{head}");
    for d in [whole, parts] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_folder_keeps_its_plan() {
    let plan = parse_plan("p", PLAN).unwrap();
    let d = tmp("claim");
    claim_folder(&d, &plan).unwrap();
    claim_folder(&d, &plan).unwrap();
    let other = parse_plan("p", &PLAN.replace("scenarios = 1", "scenarios = 2")).unwrap();
    let e = claim_folder(&d, &other).unwrap_err();
    assert!(
        matches!(&e, SweepError::AnotherPlan { dir } if *dir == d),
        "{e}"
    );
    assert!(e.to_string().contains("another plan"), "{e}");
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn the_array_script_runs_shard_i_of_k_with_the_tasks_cpus_and_refuses_odd_values() {
    let o = SlurmOptions {
        shards: 4,
        partition: Some("short".into()),
        time: Some("01:00:00".into()),
        mem: Some("2G".into()),
        cpus_per_task: 2,
        max_parallel: Some(2),
    };
    o.check().unwrap();
    let s = array_script(Path::new("/opt/tidepool"), Path::new("/data/it's"), &o);
    assert!(s.contains("#SBATCH --array=0-3%2\n"), "{s}");
    assert!(s.contains("#SBATCH --partition=short\n#SBATCH --time=01:00:00\n#SBATCH --mem=2G\n"));
    assert!(
        s.contains("--shard \"${SLURM_ARRAY_TASK_ID}/4\" --threads \"${SLURM_CPUS_PER_TASK:-1}\"")
    );
    assert!(s.contains(r"--out '/data/it'\''s'"), "{s}");
    for bad in ["a\n#SBATCH --x", "b c", ""] {
        let o = SlurmOptions {
            partition: Some(bad.into()),
            ..o.clone()
        };
        assert_eq!(
            o.check().unwrap_err(),
            SlurmError {
                option: SlurmOption::Partition,
                problem: SlurmProblem::Unsafe(bad.into())
            }
        );
    }
    let zero = SlurmOptions {
        cpus_per_task: 0,
        ..o.clone()
    };
    let e = zero.check().unwrap_err();
    assert_eq!(
        (e.option, &e.problem),
        (SlurmOption::CpusPerTask, &SlurmProblem::Zero)
    );
    // The library's message names the option, not a command-line flag.
    assert_eq!(e.to_string(), "cpus per task must be at least 1");
}

#[test]
fn a_depth_one_lookahead_variant_runs_under_its_name_and_equals_variance_rate() {
    let text = "scenarios = 1\nfamilies = [\"mixture\"]\nplanners = [\"variance_rate\", \"la1\"]\n\
                [evaluation]\ncoords = [\"m\"]\n\
                [[variant]]\nname = \"la1\"\nplanner = \"lookahead\"\noptions = { depth = 1 }\n";
    let plan = parse_plan("p", text).unwrap();
    let d = tmp("variant");
    claim_folder(&d, &plan).unwrap();
    let s = run_units(&plan, &d, &units(&plan), &Silent);
    assert_eq!((s.ran, s.failed.len()), (2, 0), "{s:?}");
    let result = |who: &str| match read_unit(
        &d,
        &units(&plan).into_iter().find(|u| u.planner == who).unwrap(),
    ) {
        UnitState::Done(r, _) => r,
        other => panic!("{other:?}"),
    };
    let (vr, la1) = (result("variance_rate"), result("la1"));
    assert_eq!(
        (vr.run.who.as_str(), la1.run.who.as_str()),
        ("variance_rate", "la1")
    );
    assert_eq!(la1.run.planner.as_ref().unwrap().depth, 1);
    assert_eq!(vr.run.waypoints, la1.run.waypoints);
    assert_eq!(vr.scores.scores, la1.scores.scores);
    let _ = std::fs::remove_dir_all(d);
}

/// A `size` axis runs each setting's units on its own grid of the paper's cells (GP draws
/// on each from their own factor), and a size below 2 x 2 is refused naming the key.
#[test]
fn a_size_axis_runs_each_setting_on_its_own_grid() {
    let text = "scenarios = 1\nplanners = [\"random\"]\n[mission]\nbudget = 20\n\
                [evaluation]\ncoords = [\"m\"]\n[grid]\nsize = [[41, 21], [23, 12]]\n";
    let plan = parse_plan("p", text).unwrap();
    assert_eq!(
        plan.settings.iter().map(|s| s.size).collect::<Vec<_>>(),
        [[41, 21], [23, 12]]
    );
    let d = tmp("size");
    claim_folder(&d, &plan).unwrap();
    let all = units(&plan);
    let s = run_units(&plan, &d, &all, &Silent);
    assert_eq!((s.ran, s.failed.len()), (4, 0), "{s:?}");
    for u in &all {
        let UnitState::Done(r, _) = read_unit(&d, u) else {
            panic!("{u:?} not done")
        };
        let [cols, rows] = plan.settings[u.setting].size;
        assert!(
            r.run
                .samples
                .iter()
                .all(|x| x.cell.col < cols && x.cell.row < rows),
            "{u:?}"
        );
        assert_eq!(r.run.samples.len(), 20);
    }
    let _ = std::fs::remove_dir_all(d);
    let bad = parse_plan(
        "p",
        "scenarios = 1\nplanners = [\"random\"]\n[grid]\nsize = [[1, 9]]\n",
    )
    .unwrap_err()
    .to_string();
    assert!(bad.contains("grid.size") && bad.contains("1 x 9"), "{bad}");
}

/// A plan may name planners in other processes: each `exec:` unit starts its command, its
/// file lands in a safe folder of its own and its record says what it was; a command that
/// fails or outlasts the plan's `exec_timeout` fails its own units only (named, left to redo),
/// never the rest of the sweep.
#[test]
fn exec_planners_run_in_a_sweep_and_a_failing_one_fails_only_its_units() {
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tidepool-external/tests/planners/first_unsampled.py");
    let good = format!("exec:{py} {}", script.display());
    let crash = "exec:sh -c 'exit 3'";
    let hang = "exec:sleep 30";
    let text = format!(
        "scenarios = 1\nplanners = ['random', '{good}', \"{crash}\", '{hang}']\n\
         [planner]\nexec_timeout = 0.5\n[evaluation]\ncoords = [\"m\"]\n"
    );
    let plan = parse_plan("p", &text).unwrap();
    assert_eq!(plan.planner.exec_timeout, 0.5);
    let d = tmp("exec");
    claim_folder(&d, &plan).unwrap();
    let all = units(&plan);
    let s = run_units(&plan, &d, &all, &Silent);
    // 2 scenarios (one per family) x 4 planners: random and the Python planner run.
    assert_eq!((s.ran, s.failed.len()), (4, 4), "{s:?}");
    for (u, e) in &s.failed {
        assert!(u.planner == crash || u.planner == hang, "{u:?}");
        let why = if u.planner == crash {
            "exit status: 3"
        } else {
            "within 0.5 s"
        };
        assert!(e.contains(&u.planner) && e.contains(why), "{e}");
    }
    let unit = all.iter().find(|u| u.planner == good).unwrap();
    let file = unit.path(&d);
    assert_eq!(
        file.parent().unwrap().parent().unwrap(),
        d.join("units/s000")
    );
    let UnitState::Done(r, _) = read_unit(&d, unit) else {
        panic!("{file:?}");
    };
    assert_eq!(r.run.who, good);
    let ext = r
        .run
        .external
        .as_ref()
        .expect("the record names the command");
    assert_eq!(ext.command, &good["exec:".len()..]);
    // Its rule: the first cell in row-major order from the south-west that is not taken.
    assert_eq!(r.run.waypoints[0], tidepool_core::Cell::new(0, 0));
    assert_eq!(r.run.waypoints.len(), plan.mission.max_waypoints);
    // The failed units are missing, so a rerun tries them again and the merge names them.
    let again = run_units(&plan, &d, &all, &Silent);
    assert_eq!((again.skipped, again.failed.len()), (4, 4), "{again:?}");
    let SweepError::Incomplete { missing, .. } = merge(&plan, &d, &stats()).unwrap_err() else {
        panic!("the merge should name the failed units");
    };
    assert_eq!(missing.len(), 4);
    let _ = std::fs::remove_dir_all(d);
}
