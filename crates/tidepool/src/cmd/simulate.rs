//! `tidepool simulate`: planners on one or all scenarios, written as run files.

use std::path::PathBuf;

use anyhow::{Result, bail};
use tidepool_core::io::who_file_name;
use tidepool_core::planner::{Robot, UnknownPlanner};
use tidepool_eval::batch::{BatchConfig, run_missions};
use tidepool_eval::evaluation::Truth;

use super::common::{
    GridOpts, MissionArgs, MixtureOpts, PlannerArgs, scenarios_from, with_threads,
};
use crate::RunOpts;
use crate::progress::Bars;

/// Arguments of `tidepool simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A planner (or `lattice`, the floor), or `all`: the paper's three and the lawnmower.
    #[arg(long, default_value = "all", value_parser = robot_or_all)]
    planner: Choice,
    /// Scenario folder (from `tidepool scenarios`); default: generate from --seed.
    #[arg(long)]
    scenarios: Option<PathBuf>,
    /// Only this scenario number.
    #[arg(long)]
    scenario: Option<usize>,
    #[command(flatten)]
    planner_args: PlannerArgs,
    #[command(flatten)]
    rules: MissionArgs,
    /// Also draw each run's path and samples on its field (`maps/field_NN_<planner>`).
    #[arg(long)]
    maps: bool,
    #[command(flatten)]
    run: RunOpts,
    #[command(flatten)]
    mixture: MixtureOpts,
    #[command(flatten)]
    grid: GridOpts,
}

/// `--planner`: one robot, or the batch's default set.
#[derive(Debug, Clone)]
enum Choice {
    All,
    One(Robot),
}

fn robot_or_all(s: &str) -> Result<Choice, UnknownPlanner> {
    match s {
        "all" => Ok(Choice::All),
        _ => s.parse().map(Choice::One),
    }
}

pub fn run(a: Args) -> Result<()> {
    let out = a
        .run
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/runs"));
    let scenarios = scenarios_from(a.scenarios.as_deref(), a.run.seed, &a.mixture, &a.grid)?;
    let chosen: Vec<_> = scenarios
        .iter()
        .filter(|s| a.scenario.is_none_or(|k| k == s.id))
        .collect();
    if chosen.is_empty() {
        bail!("no scenario numbered {:?}", a.scenario);
    }
    let truths: Vec<Truth<'_>> = chosen.iter().map(|s| Truth::from(*s)).collect();
    let mut cfg = BatchConfig::paper(a.run.seed);
    if let Choice::One(robot) = &a.planner {
        cfg.planners = vec![robot.clone()];
    }
    cfg.planner = a.planner_args.opts()?;
    cfg.mission = a.rules.config()?;
    let bars = Bars::new();
    let runs = match a.rules.start_lonlat()? {
        None => with_threads(a.run.threads, || run_missions(&truths, &cfg, &bars))??,
        // Each scenario's own grid has its own cell under the point.
        Some(_) => {
            let mut runs = Vec::new();
            for t in &truths {
                let mut one = cfg.clone();
                one.mission = a
                    .rules
                    .config_on(t.field.grid(), &format!("scenario {}", t.id))?;
                let r = with_threads(a.run.threads, || {
                    run_missions(std::slice::from_ref(t), &one, &bars)
                })??;
                runs.extend(r);
            }
            runs
        }
    };
    bars.finish();
    for r in &runs {
        let grid = truths
            .iter()
            .find(|t| t.id == r.scenario)
            .map(|t| *t.field.grid())
            .unwrap_or_default();
        tidepool_core::io::write_run_files(&out.join(who_file_name(&r.who)), r, &grid)?;
    }
    if a.maps {
        let maps = tidepool_eval::figures::run_maps(&runs, &truths, &out, "maps")?;
        eprintln!("drew {} maps in {}", maps.len(), out.join("maps").display());
    }
    eprintln!("wrote {} runs to {}", runs.len(), out.display());
    Ok(())
}
