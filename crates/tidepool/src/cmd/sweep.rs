//! `tidepool sweep`: a plan's grid of settings x planners x scenarios, as units that run
//! locally (every core) or as a Slurm job array, resume after a kill, and merge into the
//! same tables however they were sharded.

use std::path::{Path, PathBuf};
use std::process::Command as Process;

use anyhow::{Context, Result, anyhow, bail};
use serde_json::json;
use tidepool_eval::analysis::StatsConfig;
use tidepool_eval::sweep::slurm::{
    SlurmError, SlurmOption, SlurmOptions, array_script, merge_script, resubmit_list, shell_quote,
};
use tidepool_eval::sweep::{
    EXAMPLE_PLAN, Plan, claim_folder, draw_ratio_figures, merge, parse_plan, read_folder,
    run_units, shard, status, units, write_atomic,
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
    shard: Option<String>,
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

fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, k) = s
        .split_once('/')
        .ok_or_else(|| anyhow!("--shard {s:?}: expected I/K, e.g. 0/4"))?;
    let (i, k): (usize, usize) = (
        i.trim()
            .parse()
            .with_context(|| format!("--shard {s:?}: I"))?,
        k.trim()
            .parse()
            .with_context(|| format!("--shard {s:?}: K"))?,
    );
    if k == 0 || i >= k {
        bail!("--shard {s:?}: need 0 <= I < K");
    }
    Ok((i, k))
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
    let shard_of = a.shard.as_deref().map(parse_shard).transpose()?;
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    claim_folder(&dir, &plan)?;
    let copy = dir.join("plan.toml");
    if !copy.exists() {
        write_atomic(&copy, text.as_bytes())
            .with_context(|| format!("writing {}", copy.display()))?;
    }
    if a.slurm {
        return slurm(&a, &dir, &plan);
    }
    let all = units(&plan);
    let total = all.len();
    let todo = match shard_of {
        Some((i, k)) => shard(all, i, k),
        None => all,
    };
    let bars = Bars::new();
    let summary = with_threads(a.threads, || run_units(&plan, &dir, &todo, &bars))?;
    bars.finish();
    let label = a.shard.clone().unwrap_or_else(|| "all".into());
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
    let log = dir
        .join("logs")
        .join(format!("run_{}.json", label.replace('/', "of")));
    let record = json!({"shard": label, "summary": summary, "units_per_second_per_core": per_core});
    write_atomic(&log, format!("{record:#}\n").as_bytes())
        .with_context(|| format!("writing {}", log.display()))?;
    if let Some((u, e)) = summary.failed.first() {
        bail!(
            "{} units failed; the first, {u:?}: {e}",
            summary.failed.len()
        );
    }
    if shard_of.is_none() {
        merge_cmd(&dir)?;
    }
    Ok(())
}

/// Merges the sweep in `dir` into `dir/merged` (tables, figures); `report --sweep` too.
pub fn merge_cmd(dir: &Path) -> Result<()> {
    let rec = read_folder(dir)?;
    let m = merge(&rec.plan, dir, &stats())?;
    let out = dir.join("merged");
    for (name, bytes) in [
        ("runs.csv", &m.runs_csv),
        ("table1.csv", &m.table1_csv),
        ("versus.csv", &m.versus_csv),
        ("ratio_random.csv", &m.ratio_csv),
    ] {
        let p = out.join(name);
        write_atomic(&p, bytes).with_context(|| format!("writing {}", p.display()))?;
    }
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures).with_context(|| format!("creating {}", figures.display()))?;
    for stem in draw_ratio_figures(&m.ratios, &figures)? {
        println!("figure: {}", figures.join(stem).display());
    }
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
        None => std::fs::read_to_string(dir.join("slurm.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["shards"].as_u64())
            .map_or(1, |k| k as usize),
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
    std::fs::create_dir_all(dir.join("logs")).context("creating the log folder")?;
    let (array, merge) = (dir.join("sweep.sbatch"), dir.join("merge.sbatch"));
    write_atomic(&array, array_script(&exe, &dir, &o).as_bytes())?;
    write_atomic(&merge, merge_script(&exe, &dir, &o).as_bytes())?;
    write_atomic(
        &dir.join("slurm.json"),
        format!("{:#}\n", json!({"shards": o.shards})).as_bytes(),
    )?;
    println!(
        "wrote {} ({} tasks) and {}",
        array.display(),
        o.shards,
        merge.display()
    );
    if !a.submit {
        println!(
            "submit with: tidepool sweep --plan ... --out ... --slurm --shards {} --submit",
            o.shards
        );
        return Ok(());
    }
    let sbatch = |args: &[&str]| -> Result<String> {
        let out = Process::new("sbatch")
            .args(args)
            .output()
            .context("running sbatch (is Slurm installed and SLURM_CONF set?)")?;
        if !out.status.success() {
            bail!(
                "sbatch {args:?}: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        let id = String::from_utf8_lossy(&out.stdout).trim().to_string();
        Ok(id.split(';').next().unwrap_or("").to_string())
    };
    let array_id = sbatch(&["--parsable", &array.display().to_string()])?;
    let merge_id = sbatch(&[
        "--parsable",
        &format!("--dependency=afterok:{array_id}"),
        &merge.display().to_string(),
    ])?;
    println!("submitted: array job {array_id}, merge job {merge_id} (after the array succeeds)");
    Ok(())
}
