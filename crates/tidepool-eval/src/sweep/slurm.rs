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

impl SlurmOptions {
    /// Checks the options; values go into `#SBATCH` lines, so only plain characters pass.
    pub fn check(&self) -> Result<(), String> {
        if self.shards == 0 || self.cpus_per_task == 0 || self.max_parallel == Some(0) {
            return Err("--shards, --cpus-per-task and --max-parallel must be at least 1".into());
        }
        for (flag, v) in [
            ("--partition", &self.partition),
            ("--time", &self.time),
            ("--mem", &self.mem),
        ] {
            if let Some(v) = v
                && (v.is_empty()
                    || !v
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || ":-_.,".contains(c)))
            {
                return Err(format!(
                    "{flag} {v:?}: only letters, digits and : - _ . , are allowed"
                ));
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
