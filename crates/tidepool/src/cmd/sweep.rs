//! `tidepool sweep`: a plan's grid of settings x planners x scenarios, as units that run
//! locally (every core) or as a Slurm job array, resume after a kill, and merge into the
//! same tables however they were sharded.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use tidepool_eval::analysis::StatsConfig;
use tidepool_eval::sweep::slurm::{
    SlurmError, SlurmOption, SlurmOptions, resubmit_list, shell_quote,
};
use tidepool_eval::sweep::{
    EXAMPLE_PLAN, Plan, RunLog, Shard, SlurmRecord, merge, parse_plan, prepare_folder, read_folder,
    run_units, shard, status, units, write_merged, write_slurm_scripts,
};

use super::common::with_threads;
use crate::progress::Bars;

#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(clap::Subcommand, Debug)]
enum Sub {
    /// Write a commented example plan.
    Init {
        /// Where to write it.
        #[arg(default_value = "sweep.toml")]
        path: PathBuf,
    },
    /// Merge a sweep's units into its tables (refuses, naming them, if units are missing).
    Merge {
        /// The sweep folder.
        dir: PathBuf,
    },
    /// Units done and missing per shard, from the files; the shards to resubmit.
    Status {
        /// The sweep folder.
        dir: PathBuf,
        /// Shards to count by (default: those of the folder's Slurm scripts, else 1).
        #[arg(long)]
        shards: Option<usize>,
    },
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    /// The plan (`tidepool sweep init` writes an example).
    #[arg(long)]
    plan: Option<PathBuf>,
    /// The sweep folder (units, tables, scripts).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only shard I of K (0-based), e.g. 2/8: every K-th unit from the I-th.
    #[arg(long, value_name = "I/K")]
    shard: Option<Shard>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write DIR/sweep.sbatch (a job array) and DIR/merge.sbatch instead of running.
    #[arg(long)]
    slurm: bool,
    /// Array tasks (shards) of --slurm.
    #[arg(long, default_value_t = 1)]
    shards: usize,
    /// Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// Slurm time limit per task, e.g. 02:00:00.
    #[arg(long)]
    time: Option<String>,
    /// Slurm memory per task, e.g. 4G.
    #[arg(long)]
    mem: Option<String>,
    /// CPUs per task (the task runs that many threads).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
    /// Array tasks running at once.
    #[arg(long)]
    max_parallel: Option<usize>,
    /// Submit the array and the merge (afterok) with sbatch and print the job ids.
    #[arg(long, requires = "slurm")]
    submit: bool,
}

pub fn run(a: Args) -> Result<()> {
    match a.command {
        Some(Sub::Init { path }) => init(&path),
        Some(Sub::Merge { dir }) => merge_cmd(&dir),
        Some(Sub::Status { dir, shards }) => status_cmd(&dir, shards),
        None => run_cmd(a.run),
    }
}

fn init(path: &Path) -> Result<()> {
    if path.exists() {
        bail!("{} exists; not overwriting it", path.display());
    }
    std::fs::write(path, EXAMPLE_PLAN).with_context(|| format!("writing {}", path.display()))?;
    println!(
        "wrote {}; run it with tidepool sweep --plan {} --out DIR",
        path.display(),
        path.display()
    );
    Ok(())
}

/// The merge's interval settings: fixed, so a merge is a function of the units alone.
fn stats() -> StatsConfig {
    StatsConfig::default()
}

fn load_plan(path: &Path) -> Result<(Plan, String)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let plan = parse_plan(&path.display().to_string(), &text)?;
    Ok((plan, text))
}

fn run_cmd(a: RunArgs) -> Result<()> {
    let plan_path = a
        .plan
        .as_deref()
        .ok_or_else(|| anyhow!("--plan is required (tidepool sweep init writes one)"))?;
    let dir = a
        .out
        .clone()
        .ok_or_else(|| anyhow!("--out DIR is required"))?;
    let (plan, text) = load_plan(plan_path)?;
    prepare_folder(&dir, &plan, &text)?;
    if a.slurm {
        return slurm(&a, &dir, &plan);
    }
    let all = units(&plan);
    let total = all.len();
    let todo = match a.shard {
        Some(s) => shard(all, s),
        None => all,
    };
    let bars = Bars::new();
    let summary = with_threads(a.threads, || run_units(&plan, &dir, &todo, &bars))?;
    bars.finish();
    let label = a.shard.map_or_else(|| "all".into(), |s| s.to_string());
    let per_core = summary.units_per_second_per_core();
    println!(
        "sweep {}: shard {label}: {} units, {} ran ({} redone), {} already complete, {} failed; {:.3} s wall on {} threads, {:.3} units/s/core; {total} units in the sweep",
        dir.display(),
        summary.units,
        summary.ran,
        summary.redone,
        summary.skipped,
        summary.failed.len(),
        summary.wall_seconds,
        summary.threads,
        per_core
    );
    RunLog::write(&dir, &label, &summary)?;
    if let Some((u, e)) = summary.failed.first() {
        bail!(
            "{} units failed; the first, {u:?}: {e}",
            summary.failed.len()
        );
    }
    if a.shard.is_none() {
        merge_cmd(&dir)?;
    }
    Ok(())
}

/// Merges the sweep in `dir` into `dir/merged` (tables, figures); `report --sweep` too.
pub fn merge_cmd(dir: &Path) -> Result<()> {
    let rec = read_folder(dir)?;
    let m = merge(&rec.plan, dir, &stats())?;
    for figure in write_merged(dir, &m)? {
        println!("figure: {}", figure.display());
    }
    let out = dir.join("merged");
    println!(
        "merged {} units of {} settings into {} (unit time {:.1} s)",
        rec.units,
        rec.plan.settings.len(),
        out.display(),
        m.unit_seconds
    );
    Ok(())
}

fn status_cmd(dir: &Path, shards: Option<usize>) -> Result<()> {
    let rec = read_folder(dir)?;
    let k = match shards {
        Some(k) if k > 0 => k,
        Some(_) => bail!("--shards must be at least 1"),
        None => SlurmRecord::read(dir).map_or(1, |r| r.shards),
    };
    let st = status(&rec.plan, dir, k);
    let (done, missing): (usize, usize) = st.iter().fold((0, 0), |a, s| (a.0 + s.0, a.1 + s.1));
    println!(
        "{}: {done} of {} units done, {missing} missing",
        dir.display(),
        done + missing
    );
    for (i, (d, m)) in st.iter().enumerate() {
        println!("  shard {i}/{k}: {d} done, {m} missing");
    }
    match resubmit_list(&st) {
        Some(list) => println!(
            "resubmit: sbatch --array={list} {}",
            shell_quote(&dir.join("sweep.sbatch").display().to_string())
        ),
        None => println!("complete: tidepool sweep merge {}", dir.display()),
    }
    Ok(())
}

/// A Slurm option's error said of the flag that set it (`--partition "a b": only ...`).
fn with_flag(e: &SlurmError) -> String {
    let flag = match e.option {
        SlurmOption::Shards => "--shards",
        SlurmOption::CpusPerTask => "--cpus-per-task",
        SlurmOption::MaxParallel => "--max-parallel",
        SlurmOption::Partition => "--partition",
        SlurmOption::Time => "--time",
        SlurmOption::Mem => "--mem",
    };
    format!("{flag} {}", e.problem)
}

fn slurm(a: &RunArgs, dir: &Path, plan: &Plan) -> Result<()> {
    let o = SlurmOptions {
        shards: a.shards,
        partition: a.partition.clone(),
        time: a.time.clone(),
        mem: a.mem.clone(),
        cpus_per_task: a.cpus_per_task,
        max_parallel: a.max_parallel,
    };
    o.check().map_err(|e| anyhow!(with_flag(&e)))?;
    let n = units(plan).len();
    if o.shards > n {
        bail!("--shards {} is more than the sweep's {n} units", o.shards);
    }
    let exe = std::env::current_exe().context("finding this program's path")?;
    let dir = std::path::absolute(dir).context("making the folder absolute")?;
    let scripts = write_slurm_scripts(&dir, &exe, &o)?;
    println!(
        "wrote {} ({} tasks) and {}",
        scripts.array.display(),
        o.shards,
        scripts.merge.display()
    );
    if !a.submit {
        println!(
            "submit with: tidepool sweep --plan ... --out ... --slurm --shards {} --submit",
            o.shards
        );
        return Ok(());
    }
    let (array_id, merge_id) = scripts.submit()?;
    println!("submitted: array job {array_id}, merge job {merge_id} (after the array succeeds)");
    Ok(())
}
