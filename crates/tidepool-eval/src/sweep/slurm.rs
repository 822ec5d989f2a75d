//! The batch scripts of a sweep on Slurm: a job array whose task I runs shard I of K with
//! the task's CPUs, and a merge job (submitted with `--dependency=afterok:<array>`).

use std::path::Path;

/// What the array asks of the cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// Shards (array tasks).
    pub shards: usize,
    /// Partition (`--partition`), the cluster's default when `None`.
    pub partition: Option<String>,
    /// Time limit per task (`--time`, e.g. `02:00:00`).
    pub time: Option<String>,
    /// Memory per task (`--mem`, e.g. `4G`).
    pub mem: Option<String>,
    /// CPUs per task; the task runs that many threads.
    pub cpus_per_task: usize,
    /// Tasks running at once (`%M` of `--array`), all when `None`.
    pub max_parallel: Option<usize>,
}

/// One of the [`SlurmOptions`], to name it in an error (the binary maps it to its flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlurmOption {
    /// [`SlurmOptions::shards`].
    Shards,
    /// [`SlurmOptions::cpus_per_task`].
    CpusPerTask,
    /// [`SlurmOptions::max_parallel`].
    MaxParallel,
    /// [`SlurmOptions::partition`].
    Partition,
    /// [`SlurmOptions::time`].
    Time,
    /// [`SlurmOptions::mem`].
    Mem,
}

impl SlurmOption {
    /// The option's name in messages (`shards`, `cpus per task`, ...).
    pub fn name(self) -> &'static str {
        match self {
            SlurmOption::Shards => "shards",
            SlurmOption::CpusPerTask => "cpus per task",
            SlurmOption::MaxParallel => "tasks at once",
            SlurmOption::Partition => "partition",
            SlurmOption::Time => "time",
            SlurmOption::Mem => "mem",
        }
    }
}

impl std::fmt::Display for SlurmOption {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What is wrong with a Slurm option's value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SlurmProblem {
    /// A count that must be at least 1 is 0.
    #[error("must be at least 1")]
    Zero,
    /// A value bound for an `#SBATCH` line with characters other than the plain ones (or
    /// empty).
    #[error("{0:?}: only letters, digits and : - _ . , are allowed")]
    Unsafe(String),
}

/// A Slurm option the scripts cannot take: which one and why (`partition "a b": only
/// letters, ...`); the binary says it of its own flag.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{option} {problem}")]
pub struct SlurmError {
    /// The option at fault.
    pub option: SlurmOption,
    /// What is wrong with it.
    pub problem: SlurmProblem,
}

impl SlurmOptions {
    /// Checks the options; values go into `#SBATCH` lines, so only plain characters pass.
    pub fn check(&self) -> Result<(), SlurmError> {
        for (option, zero) in [
            (SlurmOption::Shards, self.shards == 0),
            (SlurmOption::CpusPerTask, self.cpus_per_task == 0),
            (SlurmOption::MaxParallel, self.max_parallel == Some(0)),
        ] {
            if zero {
                return Err(SlurmError {
                    option,
                    problem: SlurmProblem::Zero,
                });
            }
        }
        for (option, v) in [
            (SlurmOption::Partition, &self.partition),
            (SlurmOption::Time, &self.time),
            (SlurmOption::Mem, &self.mem),
        ] {
            if let Some(v) = v
                && (v.is_empty()
                    || !v
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || ":-_.,".contains(c)))
            {
                return Err(SlurmError {
                    option,
                    problem: SlurmProblem::Unsafe(v.clone()),
                });
            }
        }
        Ok(())
    }
}

/// `s` quoted for a POSIX shell.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn header(job: &str, dir: &Path, o: &SlurmOptions, log: &str) -> String {
    let mut h = format!("#!/bin/bash\n#SBATCH --job-name={job}\n");
    if let Some(p) = &o.partition {
        h += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &o.time {
        h += &format!("#SBATCH --time={t}\n");
    }
    if let Some(m) = &o.mem {
        h += &format!("#SBATCH --mem={m}\n");
    }
    h += &format!(
        "#SBATCH --output={}\n",
        dir.join("logs").join(log).display()
    );
    h
}

/// `DIR/sweep.sbatch`: the array, task I running `--shard I/K`.
pub fn array_script(exe: &Path, dir: &Path, o: &SlurmOptions) -> String {
    let mut s = header("tidepool-sweep", dir, o, "sweep_%A_%a.out");
    let last = o.shards - 1;
    let limit = o.max_parallel.map(|m| format!("%{m}")).unwrap_or_default();
    s += &format!(
        "#SBATCH --array=0-{last}{limit}\n#SBATCH --cpus-per-task={}\nset -euo pipefail\n",
        o.cpus_per_task
    );
    s += &format!(
        "exec {} sweep --plan {} --out {} --shard \"${{SLURM_ARRAY_TASK_ID}}/{}\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        shell_quote(&exe.display().to_string()),
        shell_quote(&dir.join("plan.toml").display().to_string()),
        shell_quote(&dir.display().to_string()),
        o.shards
    );
    s
}

/// `DIR/merge.sbatch`: the merge, once the array is done.
pub fn merge_script(exe: &Path, dir: &Path, o: &SlurmOptions) -> String {
    let mut s = header("tidepool-merge", dir, o, "merge_%j.out");
    s += "#SBATCH --cpus-per-task=1\nset -euo pipefail\n";
    s += &format!(
        "exec {} sweep merge {}\n",
        shell_quote(&exe.display().to_string()),
        shell_quote(&dir.display().to_string())
    );
    s
}

/// The `--array` list of the shards that still have missing units, ready to paste
/// (`sbatch --array=1,3 DIR/sweep.sbatch`); `None` when every shard is complete.
pub fn resubmit_list(status: &[(usize, usize)]) -> Option<String> {
    let ids: Vec<String> = status
        .iter()
        .enumerate()
        .filter(|(_, (_, missing))| *missing > 0)
        .map(|(i, _)| i.to_string())
        .collect();
    (!ids.is_empty()).then(|| ids.join(","))
}
