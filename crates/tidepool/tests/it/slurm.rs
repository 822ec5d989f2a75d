//! A real single-node Slurm cluster (issue 11), as the sweep tests will use it: started by
//! scripts/slurm-cluster through tests/it/common/slurm.rs, it runs a job array, cancels one
//! task of another, and is stopped even when the test panics.
//!
//! Needs root and Debian's slurmctld, slurmd, slurm-client and munge (./scripts/test installs
//! them with apt-get when missing; a test never installs). TIDEPOOL_SKIP_SLURM=1 skips these
//! tests on purpose.

use crate::common;
use crate::common::slurm;

use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

use common::{s, tmp};
use slurm::Cluster;

const TIMEOUT: Duration = Duration::from_secs(60);

/// True while `pid` is a live process (a zombie, waiting for PID 1 to reap it, is not).
fn alive(pid: u32) -> bool {
    let Ok(stat) = fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    let state = stat.rsplit_once(") ").map(|(_, rest)| rest.chars().next());
    !matches!(state, Some(Some('Z')))
}

fn read_pid(path: &Path) -> u32 {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.trim().parse().unwrap()
}

#[test]
fn a_single_node_cluster_runs_a_job_array_and_cancels_a_task() {
    let Some(cluster) = Cluster::start() else {
        return;
    };
    let out = tmp("array");

    // sbatch --wait returns once every task has finished, with the highest exit code. It polls
    // 2 s, then 8 s after submitting: this takes 2 or 10 s.
    let t = Instant::now();
    let status = cluster
        .command("timeout")
        .arg(TIMEOUT.as_secs().to_string())
        .args([
            "sbatch",
            "--wait",
            "--quiet",
            "--array=0-3",
            "--chdir",
            s(&out),
        ])
        .args(["--output", &format!("{}/slurm-%A_%a.out", s(&out))])
        .args([
            "--wrap",
            "echo $SLURM_ARRAY_TASK_ID > task_$SLURM_ARRAY_TASK_ID",
        ])
        .status()
        .unwrap();
    assert!(
        status.success(),
        "sbatch --wait: {status}\n{}",
        cluster.logs()
    );
    eprintln!("4-task array: {:.2} s", t.elapsed().as_secs_f64());
    for i in 0..4 {
        let got = fs::read_to_string(out.join(format!("task_{i}"))).unwrap_or_default();
        assert_eq!(got, format!("{i}\n"), "task {i}'s file");
    }

    // Four sleeping tasks on the node's CPUs (2 here): cancel task 0 once it runs; the others
    // stay queued until the whole array is cancelled.
    let t = Instant::now();
    let job = cluster.ok(
        "sbatch",
        &[
            "--parsable",
            "--array=0-3",
            "--chdir",
            s(&out),
            "--output=/dev/null",
            "--wrap",
            "sleep 300",
        ],
    );
    let job = job.trim().split(';').next().unwrap().to_string();
    let task0 = format!("{job}_0");
    cluster.wait_for_state(&task0, "RUNNING", TIMEOUT);
    cluster.ok("scancel", &[&task0]);
    cluster.wait_until_gone(&task0, TIMEOUT);
    assert_eq!(cluster.job_state(&task0).as_deref(), Some("CANCELLED"));
    let left = cluster.ok("squeue", &["-h", "-r", "-j", &job, "-o", "%K"]);
    let mut left: Vec<&str> = left.split_whitespace().collect();
    left.sort();
    assert_eq!(
        left,
        ["1", "2", "3"],
        "the array's tasks left after cancelling task 0"
    );
    cluster.ok("scancel", &[&job]);
    cluster.wait_until_gone(&job, TIMEOUT);
    eprintln!("cancel: {:.2} s", t.elapsed().as_secs_f64());
    fs::remove_dir_all(&out).unwrap();
}

/// A test that panics with a cluster and a running job still stops both: Cluster's Drop runs
/// while the panic unwinds.
#[test]
fn a_panicking_test_still_stops_its_cluster_and_its_jobs() {
    let out = tmp("panic");
    let mut pids = Vec::new();
    let mut dir = None;
    let result = catch_unwind(AssertUnwindSafe(|| {
        let Some(cluster) = Cluster::start() else {
            return;
        };
        dir = Some(cluster.dir().to_path_buf());
        for name in ["munged", "slurmctld", "slurmd"] {
            pids.push(read_pid(&cluster.dir().join(format!("run/{name}.pid"))));
        }
        // The job's shell writes its PID, then becomes the sleep.
        let pid_file = out.join("job.pid");
        let wrap = "echo $$ > job.pid.new && mv job.pid.new job.pid && exec sleep 300";
        cluster.ok(
            "sbatch",
            &["--chdir", s(&out), "--output=/dev/null", "--wrap", wrap],
        );
        let t = Instant::now();
        while !pid_file.exists() {
            assert!(t.elapsed() < TIMEOUT, "the job never started");
            std::thread::sleep(Duration::from_millis(100));
        }
        pids.push(read_pid(&pid_file));
        assert!(pids.iter().all(|&p| alive(p)), "{pids:?} not all running");
        panic!("deliberate panic, with the cluster running (this message is expected)");
    }));
    let Some(dir) = dir else {
        fs::remove_dir_all(&out).unwrap();
        return; // skipped
    };
    assert!(result.is_err(), "the closure was meant to panic");
    let left: Vec<u32> = pids.iter().copied().filter(|&p| alive(p)).collect();
    assert!(
        left.is_empty(),
        "still running after the panic: {left:?} of munged, slurmctld, slurmd, job {pids:?}"
    );
    fs::remove_dir_all(&dir).unwrap();
    fs::remove_dir_all(&out).unwrap();
}

const SWEEP_PLAN: &str = r#"
scenarios = 2
planners = ["random", "lawnmower", "mi"]
[evaluation]
coords = ["m"]
[grid]
mixture_sd = [[8.0, 30.0], [20.0, 80.0]]
"#;

/// The merged tables of a sweep folder, byte for byte.
fn merged(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ["runs.csv", "table1.csv", "versus.csv"]
        .iter()
        .map(|n| {
            let p = dir.join("merged").join(n);
            (
                n.to_string(),
                fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
            )
        })
        .collect()
}

/// `sweep --slurm --submit`'s job ids (array, merge) from its output.
fn submitted(out: &str) -> (String, String) {
    let line = out
        .lines()
        .find(|l| l.starts_with("submitted: array job "))
        .unwrap_or_else(|| panic!("no job ids in\n{out}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    (
        words[3].trim_end_matches(',').to_string(),
        words[6].to_string(),
    )
}

#[test]
fn a_sweep_on_slurm_merges_to_the_local_bytes_even_after_a_cancelled_task_is_resubmitted() {
    let Some(cluster) = Cluster::start() else {
        return;
    };
    let exe = env!("CARGO_BIN_EXE_tidepool");
    let root = tmp("slurm-sweep");
    fs::create_dir_all(&root).unwrap();
    let plan = root.join("sweep.toml");
    fs::write(&plan, SWEEP_PLAN).unwrap();
    // 2 settings x 3 planners x 4 scenarios, locally and unsharded: the reference.
    let local = root.join("local");
    cluster.ok(exe, &["sweep", "--plan", s(&plan), "--out", s(&local)]);
    let reference = merged(&local);
    assert!(String::from_utf8_lossy(&reference[1].1).contains("s001,20.0,80.0,"));

    // The same sweep as a 4-task array and an afterok merge.
    let on_slurm = root.join("slurm");
    let args = [
        "sweep",
        "--plan",
        s(&plan),
        "--out",
        s(&on_slurm),
        "--slurm",
        "--shards",
        "4",
        "--submit",
    ];
    let (array, merge) = submitted(&cluster.ok(exe, &args));
    cluster.wait_until_gone(&array, TIMEOUT);
    cluster.wait_until_gone(&merge, TIMEOUT);
    assert_eq!(
        cluster.job_state(&merge).as_deref(),
        Some("COMPLETED"),
        "{}",
        cluster.logs()
    );
    assert_eq!(merged(&on_slurm), reference);

    // Again, but task 2 is cancelled while it runs: its shard stays incomplete, the merge
    // never starts, status names the shard, and resubmitting it alone completes the sweep.
    let cut = root.join("cut");
    let args = [
        "sweep",
        "--plan",
        s(&plan),
        "--out",
        s(&cut),
        "--slurm",
        "--shards",
        "4",
        "--max-parallel",
        "4",
        "--submit",
    ];
    let (array, merge) = submitted(&cluster.ok(exe, &args));
    let task = format!("{array}_2");
    cluster.wait_for_state(&task, "RUNNING", TIMEOUT);
    cluster.ok("scancel", &[&task]);
    cluster.wait_until_gone(&array, TIMEOUT);
    // The merge's dependency can no longer be met: it must not have run.
    assert_ne!(cluster.job_state(&merge).as_deref(), Some("COMPLETED"));
    cluster.ok("scancel", &[&merge]);
    assert!(!cut.join("merged").exists());
    let status = cluster.ok(exe, &["sweep", "status", s(&cut)]);
    let resubmit = status
        .lines()
        .find_map(|l| l.strip_prefix("resubmit: sbatch --array="))
        .unwrap_or_else(|| panic!("no resubmit line in\n{status}"));
    assert!(resubmit.starts_with("2 "), "{status}");
    assert!(status.contains("shard 2/4: "), "{status}");
    let refused = cluster
        .command(exe)
        .args(["sweep", "merge", s(&cut)])
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("missing"));
    let again = cluster.ok(
        "sbatch",
        &["--parsable", "--array=2", s(&cut.join("sweep.sbatch"))],
    );
    cluster.wait_until_gone(again.trim(), TIMEOUT);
    let status = cluster.ok(exe, &["sweep", "status", s(&cut)]);
    assert!(status.contains("complete"), "{status}");
    cluster.ok(exe, &["sweep", "merge", s(&cut)]);
    assert_eq!(merged(&cut), reference);
    let _ = fs::remove_dir_all(&root);
}

/// The binary's refusals (no cluster needed): a plan's mistake by file, line and key; a
/// Slurm option by the flag that set it; an incomplete sweep by what is missing.
#[test]
fn sweep_errors_name_the_plan_line_the_flag_and_the_missing_units() {
    let root = tmp("sweep-errors");
    let plan = root.join("sweep.toml");
    fs::write(
        &plan,
        "scenarios = 1\nplanners = [\"random\",\n  \"nope\"]\n",
    )
    .unwrap();
    let out = common::tidepool(&["sweep", "--plan", s(&plan), "--out", s(&root.join("a"))]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "{}:3: planners: unknown planner \"nope\"",
            plan.display()
        )),
        "{err}"
    );
    fs::write(&plan, "scenarios = 1\nplanners = [\"random\"]\n").unwrap();
    let out_dir = root.join("b");
    for (extra, says) in [
        (
            &["--partition", "b c"][..],
            "--partition \"b c\": only letters, digits and : - _ . , are allowed",
        ),
        (
            &["--cpus-per-task", "0"],
            "--cpus-per-task must be at least 1",
        ),
        (
            &["--max-parallel", "0"],
            "--max-parallel must be at least 1",
        ),
    ] {
        let mut args = vec!["sweep", "--plan", s(&plan), "--out", s(&out_dir), "--slurm"];
        args.extend_from_slice(extra);
        let out = common::tidepool(&args);
        assert!(!out.status.success(), "{extra:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{extra:?}: {err}");
    }
    let out = common::tidepool(&["sweep", "merge", s(&out_dir)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("2 of 2 units are not complete") && err.contains("(missing)"),
        "{err}"
    );
    let _ = fs::remove_dir_all(&root);
}
