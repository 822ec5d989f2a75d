//! `tidepool bench missions`: whole missions of the planners on generated or given fields at
//! any grid size, one process per planner and scenario so that each reports its own peak
//! memory; seconds per mission (the planner's decisions and the mission's bookkeeping, not
//! the field's generation), waypoints, samples and peak resident memory, with the medians.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use tidepool_core::planner::Robot;
use tidepool_core::simulate::run_robot;
use tidepool_eval::batch::build_planner;

use super::common::{GridOpts, MissionArgs, MixtureOpts, PlannerArgs, scenarios_from};

/// Arguments of `tidepool bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand, Debug)]
enum What {
    /// Whole missions: seconds per mission and peak memory, per planner and grid.
    Missions(MissionsArgs),
}

/// Arguments of `tidepool bench missions`.
#[derive(clap::Args, Debug)]
pub struct MissionsArgs {
    /// Planners, comma-separated (each runs in its own process).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "entropy,variance_rate,mi"
    )]
    planners: Vec<Robot>,
    /// Scenario numbers, comma-separated (default 1 and 7: a GP draw and a mixture).
    #[arg(long, value_delimiter = ',', default_value = "1,7")]
    scenarios: Vec<usize>,
    /// Scenario folder (e.g. `tidepool import`'s); default: generated on --cols x --rows.
    #[arg(long)]
    from: Option<PathBuf>,
    #[command(flatten)]
    grid: GridOpts,
    #[command(flatten)]
    rules: MissionArgs,
    #[command(flatten)]
    planner_args: PlannerArgs,
    #[command(flatten)]
    mixture: MixtureOpts,
    /// Master seed of the scenarios and missions.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the rows as CSV here (and JSON beside it, `.json`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run one mission in this process and print its row as JSON (what the parent runs).
    #[arg(long, hide = true)]
    one: bool,
}

/// One mission's measurement.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Row {
    planner: String,
    scenario: usize,
    cols: usize,
    rows: usize,
    budget: usize,
    max_waypoints: usize,
    /// Waypoints between the planner GP's optimisations (1: the paper's protocol).
    refit_every: usize,
    seconds: f64,
    waypoints: usize,
    samples: usize,
    peak_mb: f64,
}

pub fn run(a: Args) -> Result<()> {
    match a.what {
        What::Missions(m) => missions(m),
    }
}

fn missions(a: MissionsArgs) -> Result<()> {
    if a.one {
        let row = one(&a)?;
        println!("{}", serde_json::to_string(&row)?);
        return Ok(());
    }
    let exe = std::env::current_exe().context("finding the tidepool binary")?;
    // The child gets the same arguments, one planner and one scenario at a time.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let keep: Vec<String> = strip(&args, &["--planners", "--scenarios", "--out"]);
    let mut rows = Vec::new();
    eprintln!(
        "{:>14} {:>8} {:>9} {:>10} {:>9} {:>8} {:>9}",
        "planner", "scenario", "grid", "seconds", "waypoints", "samples", "peak MB"
    );
    for p in &a.planners {
        for &s in &a.scenarios {
            let out = Command::new(&exe)
                .args(&keep)
                .args([
                    "--planners",
                    p.name(),
                    "--scenarios",
                    &s.to_string(),
                    "--one",
                ])
                .output()
                .with_context(|| format!("running {}", exe.display()))?;
            if !out.status.success() {
                bail!(
                    "{} on scenario {s}: {}",
                    p.name(),
                    String::from_utf8_lossy(&out.stderr).trim()
                );
            }
            let row: Row = serde_json::from_slice(&out.stdout)
                .with_context(|| format!("reading the row of {} on scenario {s}", p.name()))?;
            eprintln!(
                "{:>14} {:>8} {:>9} {:>10.3} {:>9} {:>8} {:>9.0}",
                row.planner,
                row.scenario,
                format!("{}x{}", row.cols, row.rows),
                row.seconds,
                row.waypoints,
                row.samples,
                row.peak_mb
            );
            rows.push(row);
        }
    }
    println!("planner,missions,median_seconds,max_peak_mb");
    for p in &a.planners {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.planner == p.name()).collect();
        let mut secs: Vec<f64> = mine.iter().map(|r| r.seconds).collect();
        let peak = mine.iter().map(|r| r.peak_mb).fold(0.0, f64::max);
        println!(
            "{},{},{:.3},{:.0}",
            p.name(),
            mine.len(),
            median(&mut secs),
            peak
        );
    }
    if let Some(path) = &a.out {
        let mut w =
            csv::Writer::from_path(path).with_context(|| format!("writing {}", path.display()))?;
        for r in &rows {
            w.serialize(r)?;
        }
        w.flush()?;
        let json = path.with_extension("json");
        std::fs::write(&json, serde_json::to_string_pretty(&rows)?)
            .with_context(|| format!("writing {}", json.display()))?;
    }
    Ok(())
}

/// The median (mean of the middle two for an even count); NaN for none.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// `args` without the options named in `drop` and their values (`--x v` or `--x=v`).
fn strip(args: &[String], drop: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    let mut skip = false;
    for a in args {
        if skip {
            skip = false;
            continue;
        }
        if drop.contains(&a.as_str()) {
            skip = true;
        } else if !drop.iter().any(|d| a.starts_with(&format!("{d}="))) {
            out.push(a.clone());
        }
    }
    out
}

/// The one mission of this process: its planner on its scenario.
fn one(a: &MissionsArgs) -> Result<Row> {
    let ([planner], [scenario]) = (a.planners.as_slice(), a.scenarios.as_slice()) else {
        bail!("--one takes one planner and one scenario");
    };
    let set = scenarios_from(a.from.as_deref(), a.seed, &a.mixture, &a.grid)?;
    let Some(s) = set.iter().find(|s| s.id == *scenario) else {
        bail!("no scenario numbered {scenario}");
    };
    let grid = *s.field.grid();
    let config = match a.rules.start_lonlat()? {
        None => a.rules.config()?,
        Some(_) => a.rules.config_on(&grid, &format!("scenario {scenario}"))?,
    };
    let opts = a.planner_args.opts()?;
    let t0 = Instant::now();
    let run = run_robot(
        planner.clone(),
        &opts,
        &s.field,
        *scenario,
        config,
        a.seed,
        build_planner,
    )?;
    let seconds = t0.elapsed().as_secs_f64();
    Ok(Row {
        planner: planner.name().to_string(),
        scenario: *scenario,
        cols: grid.cols(),
        rows: grid.rows(),
        budget: config.budget,
        max_waypoints: config.max_waypoints,
        refit_every: opts.refit_every,
        seconds,
        waypoints: run.waypoints.len(),
        samples: run.samples.len(),
        peak_mb: peak_resident_mb()?,
    })
}

/// The process's peak resident memory (VmHWM), MB.
fn peak_resident_mb() -> Result<f64> {
    let status =
        std::fs::read_to_string("/proc/self/status").context("reading /proc/self/status")?;
    let kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .context("no VmHWM in /proc/self/status")?;
    Ok(kb / 1024.0)
}
