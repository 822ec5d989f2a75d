//! A throwaway single-node Slurm cluster for end-to-end tests, started by
//! `scripts/slurm-cluster` (munged, slurmctld and slurmd from Debian's packages, everything in
//! a fresh folder, free ports, no systemd, no cgroups; needs root).
//!
//! ```ignore
//! let Some(cluster) = Cluster::start() else { return }; // None only with TIDEPOOL_SKIP_SLURM=1
//! let out = cluster.command("sbatch").args(["--parsable", "--wrap", "true"]).output().unwrap();
//! let sweep = cluster.command(env!("CARGO_BIN_EXE_tidepool")).args(["sweep", "--slurm", "--submit"]);
//! ```
//!
//! Every Slurm client (and anything that calls one, such as `tidepool sweep --slurm`) must run
//! through [`Cluster::command`]: it carries `SLURM_CONF`, without which the clients look for
//! a cluster in DNS and fail. Dropping the `Cluster` stops it, also when the test panics; a test
//! process killed outright is covered by the script's watchdog (`start --owner`).
//!

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A running cluster; stopped (`scripts/slurm-cluster stop`) on drop.
pub struct Cluster {
    dir: PathBuf,
    env: Vec<(String, String)>,
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/slurm-cluster")
}

fn run_script(args: &[&str]) -> Output {
    Command::new(script())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", script().display()))
}

fn text(out: &Output) -> String {
    format!(
        "status: {}\n--- stdout\n{}--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

impl Cluster {
    /// Starts a cluster in a fresh folder; returns once the node is idle (about 1.5 s).
    /// `None` only when TIDEPOOL_SKIP_SLURM=1 asks to skip, said loudly on stderr. Tests never
    /// install anything: a missing Slurm fails with the script's message naming the command
    /// that installs it (`scripts/slurm-cluster install`, which ./scripts/test runs); any
    /// failure to start panics with the script's output, so that a test that never ran never
    /// reads "ok".
    pub fn start() -> Option<Cluster> {
        if std::env::var("TIDEPOOL_SKIP_SLURM").is_ok_and(|v| v == "1") {
            eprintln!(
                "SKIPPED (TIDEPOOL_SKIP_SLURM=1): this test needs a Slurm cluster and did not run"
            );
            return None;
        }
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "tidepool-slurm-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let owner = std::process::id().to_string();
        let dir_arg = dir.to_str().expect("a UTF-8 temporary folder");
        let out = run_script(&["start", dir_arg, "--owner", &owner]);
        if !out.status.success() {
            let _ = run_script(&["stop", dir_arg]); // the script stops what it started; to be sure
            panic!("slurm-cluster start {dir_arg} failed\n{}", text(&out));
        }
        eprint!("{}", String::from_utf8_lossy(&out.stderr));
        let env: Vec<(String, String)> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| l.strip_prefix("export ")?.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let cluster = Cluster { dir, env };
        assert!(
            cluster.env.iter().any(|(k, _)| k == "SLURM_CONF"),
            "slurm-cluster start printed no SLURM_CONF\n{}",
            text(&out)
        );
        Some(cluster)
    }

    /// The cluster's folder (config, state, spool, logs under `log/`).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// `program` with the cluster's environment, and none of the `SLURM_*` variables of the
    /// test's own environment (a CI job that itself runs under Slurm would leak its job's).
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new(program);
        for (k, _) in std::env::vars_os() {
            if k.to_string_lossy().starts_with("SLURM_") {
                c.env_remove(k);
            }
        }
        c.envs(self.env.iter().map(|(k, v)| (k, v)));
        c
    }

    /// Runs `program args` on the cluster; panics unless it succeeds; returns its stdout.
    pub fn ok(&self, program: &str, args: &[&str]) -> String {
        let out = self
            .command(program)
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("cannot run {program}: {e}"));
        assert!(
            out.status.success(),
            "{program} {args:?} failed\n{}",
            text(&out)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// The job's state while it is in the queue (`squeue -h -j JOB -o %T`, e.g. PENDING,
    /// RUNNING, COMPLETING), `None` once it has left it. For an array job id, the first task's.
    pub fn queued_state(&self, job: &str) -> Option<String> {
        let out = self
            .command("squeue")
            .args(["-h", "-j", job, "-o", "%T"])
            .output()
            .expect("squeue runs");
        // squeue fails ("Invalid job id") once slurmctld has purged the job: gone too.
        let s = String::from_utf8_lossy(&out.stdout);
        s.lines().next().map(|l| l.trim().to_string())
    }

    /// The job's state from slurmctld's records (`scontrol show job`), finished jobs included
    /// for MinJobAge (300 s) after the end, e.g. COMPLETED, CANCELLED, FAILED.
    pub fn job_state(&self, job: &str) -> Option<String> {
        let out = self
            .command("scontrol")
            .args(["-o", "show", "job", job])
            .output()
            .expect("scontrol runs");
        let s = String::from_utf8_lossy(&out.stdout);
        let field = s
            .split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))?;
        Some(field.to_string())
    }

    /// Waits until the job is in state `state` in the queue; panics after `timeout`.
    pub fn wait_for_state(&self, job: &str, state: &str, timeout: Duration) {
        let t = Instant::now();
        loop {
            let now = self.queued_state(job);
            if now.as_deref() == Some(state) {
                return;
            }
            assert!(
                t.elapsed() < timeout,
                "job {job} not {state} after {timeout:?} (now {now:?})"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Waits until the job (every task of an array) has left the queue; panics after `timeout`.
    pub fn wait_until_gone(&self, job: &str, timeout: Duration) {
        let t = Instant::now();
        while let Some(state) = self.queued_state(job) {
            assert!(
                t.elapsed() < timeout,
                "job {job} still queued ({state}) after {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// The last lines of the daemons' logs, for a failure message.
    pub fn logs(&self) -> String {
        let mut all = String::new();
        for name in [
            "slurmctld.log",
            "slurmd.log",
            "munged.log",
            "slurmctld.out",
            "slurmd.out",
        ] {
            let Ok(log) = std::fs::read_to_string(self.dir.join("log").join(name)) else {
                continue;
            };
            let lines: Vec<&str> = log.lines().collect();
            all += &format!("----- {name} (last 40 lines)\n");
            for l in &lines[lines.len().saturating_sub(40)..] {
                all += l;
                all.push('\n');
            }
        }
        all
    }
}

impl Drop for Cluster {
    /// Stops the cluster whatever happened. After a panic, prints the logs' tails and keeps the
    /// folder; otherwise removes it, and fails the test if the cluster would not stop.
    fn drop(&mut self) {
        let panicking = std::thread::panicking();
        if panicking {
            eprintln!(
                "Slurm cluster in {} (kept for its logs):\n{}",
                self.dir.display(),
                self.logs()
            );
        }
        let out = run_script(&["stop", self.dir.to_str().unwrap()]);
        let failed = format!(
            "slurm-cluster stop {} failed\n{}",
            self.dir.display(),
            text(&out)
        );
        match (out.status.success(), panicking) {
            (true, false) => drop(std::fs::remove_dir_all(&self.dir)),
            (true, true) => {}
            (false, true) => eprintln!("{failed}"), // a second panic would abort
            (false, false) => panic!("{failed}"),
        }
    }
}
