//! A sweep folder's files beyond the units: the plan's copy, each shard's run log, the
//! merged tables and figures, and the Slurm scripts with the record of their shards, each
//! written as one type and read back as it.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use super::slurm::{SlurmOptions, array_script, merge_script};
use super::{Merged, Plan, RunSummary, SweepError, claim_folder, draw_ratio_figures, write_atomic};

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), SweepError> {
    let text = serde_json::to_string_pretty(value).map_err(|source| SweepError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    write_atomic(path, format!("{text}\n").as_bytes()).map_err(io(path))
}

/// Makes `dir` the folder of `plan` (refusing one that holds another plan's sweep) and keeps
/// the plan's text there as `plan.toml`.
pub fn prepare_folder(dir: &Path, plan: &Plan, text: &str) -> Result<(), SweepError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    claim_folder(dir, plan)?;
    let copy = dir.join("plan.toml");
    if !copy.exists() {
        write_atomic(&copy, text.as_bytes()).map_err(io(&copy))?;
    }
    Ok(())
}

/// `logs/run_<shard>.json`: what one run of a shard (or of the whole sweep) did.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunLog {
    /// The shard, `I/K`, or `all`.
    pub shard: String,
    /// Units run, skipped and failed, with the wall time.
    pub summary: RunSummary,
    /// Units per second per core.
    pub units_per_second_per_core: f64,
}

impl RunLog {
    /// Writes the log of `summary`, the run of shard `shard`, into `dir/logs/`.
    pub fn write(dir: &Path, shard: &str, summary: &RunSummary) -> Result<PathBuf, SweepError> {
        let log = RunLog {
            shard: shard.to_string(),
            summary: summary.clone(),
            units_per_second_per_core: summary.units_per_second_per_core(),
        };
        let path = dir
            .join("logs")
            .join(format!("run_{}.json", shard.replace('/', "of")));
        write_json(&path, &log)?;
        Ok(path)
    }
}

/// Writes a merge's tables into `dir/merged/` and its figures into `dir/merged/figures/`;
/// returns the figures' paths (without extension: each is an SVG and a PNG).
pub fn write_merged(dir: &Path, m: &Merged) -> Result<Vec<PathBuf>, SweepError> {
    let out = dir.join("merged");
    for (name, bytes) in [
        ("runs.csv", &m.runs_csv),
        ("table1.csv", &m.table1_csv),
        ("versus.csv", &m.versus_csv),
        ("ratio_random.csv", &m.ratio_csv),
    ] {
        let p = out.join(name);
        write_atomic(&p, bytes).map_err(io(&p))?;
    }
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures).map_err(io(&figures))?;
    Ok(draw_ratio_figures(&m.ratios, &figures)?
        .into_iter()
        .map(|stem| figures.join(stem))
        .collect())
}

/// `slurm.json`: how many array tasks the folder's Slurm scripts run, for `status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SlurmRecord {
    /// Array tasks (shards).
    pub shards: usize,
}

impl SlurmRecord {
    /// The record of the scripts in `dir`, if they were written.
    pub fn read(dir: &Path) -> Option<SlurmRecord> {
        let text = std::fs::read_to_string(dir.join("slurm.json")).ok()?;
        serde_json::from_str(&text).ok()
    }
}

/// The Slurm scripts of a sweep folder.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmScripts {
    /// The job array (`sweep.sbatch`).
    pub array: PathBuf,
    /// The merge (`merge.sbatch`), to run after the array succeeds.
    pub merge: PathBuf,
}

/// Writes `dir/sweep.sbatch`, `dir/merge.sbatch` and `dir/slurm.json` for `o`, calling the
/// program `exe`; `dir` must be absolute (the scripts run from anywhere).
pub fn write_slurm_scripts(
    dir: &Path,
    exe: &Path,
    o: &SlurmOptions,
) -> Result<SlurmScripts, SweepError> {
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(io(&logs))?;
    let s = SlurmScripts {
        array: dir.join("sweep.sbatch"),
        merge: dir.join("merge.sbatch"),
    };
    write_atomic(&s.array, array_script(exe, dir, o).as_bytes()).map_err(io(&s.array))?;
    write_atomic(&s.merge, merge_script(exe, dir, o).as_bytes()).map_err(io(&s.merge))?;
    write_json(&dir.join("slurm.json"), &SlurmRecord { shards: o.shards })?;
    Ok(s)
}

/// What `sbatch` said when it refused or could not run.
#[derive(Debug, thiserror::Error)]
pub enum SubmitError {
    /// `sbatch` could not be started.
    #[error("running sbatch (is Slurm installed and SLURM_CONF set?): {0}")]
    NotRun(std::io::Error),
    /// `sbatch` refused the job.
    #[error("sbatch {args:?}: {stderr}")]
    Refused {
        /// Its arguments.
        args: Vec<String>,
        /// What it printed.
        stderr: String,
    },
}

fn sbatch(args: &[String]) -> Result<String, SubmitError> {
    let out = Command::new("sbatch")
        .args(args)
        .output()
        .map_err(SubmitError::NotRun)?;
    if !out.status.success() {
        return Err(SubmitError::Refused {
            args: args.to_vec(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    let id = String::from_utf8_lossy(&out.stdout).trim().to_string();
    Ok(id.split(';').next().unwrap_or("").to_string())
}

impl SlurmScripts {
    /// Submits the array, then the merge to run after it succeeds; returns their job ids.
    pub fn submit(&self) -> Result<(String, String), SubmitError> {
        let array = sbatch(&["--parsable".into(), self.array.display().to_string()])?;
        let merge = sbatch(&[
            "--parsable".into(),
            format!("--dependency=afterok:{array}"),
            self.merge.display().to_string(),
        ])?;
        Ok((array, merge))
    }
}
