//! `tidepool reproduce`: the robot half of the paper from scratch, once or over many seeds.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use tidepool_core::planner::Robot;
use tidepool_eval::batch::BatchConfig;
use tidepool_eval::reproduce::{Figures, Reproduce};

use super::common::{
    EvalArgs, GridOpts, MissionArgs, MixtureOpts, PAPER_PER_FAMILY, PlannerArgs, StatsArgs,
    with_threads,
};
use crate::RunOpts;
use crate::progress::Bars;

/// Arguments of `tidepool reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    run: RunOpts,
    /// Run the whole study for seeds S, S+1, ..., S+K-1 and pool the tables (numbers
    /// only: run files and figures are written for a single seed).
    #[arg(long, default_value_t = 1)]
    repeats: u64,
    /// Robots, comma-separated: planners, or `lattice` (the floor); default: entropy,
    /// entropy_mean, random, lawnmower.
    #[arg(long, value_delimiter = ',')]
    planners: Option<Vec<Robot>>,
    #[command(flatten)]
    planner_args: PlannerArgs,
    #[command(flatten)]
    eval: EvalArgs,
    #[command(flatten)]
    stats: StatsArgs,
    /// Skip the SVG/PNG figures (numbers only).
    #[arg(long)]
    no_figures: bool,
    /// Draw only the summary figures (Table 1 as boxes per family), not a map per run nor
    /// a box per field: for runs over many scenarios.
    #[arg(long, conflicts_with = "no_figures")]
    summary_figures: bool,
    #[command(flatten)]
    mixture: MixtureOpts,
    #[command(flatten)]
    grid: GridOpts,
    #[command(flatten)]
    rules: MissionArgs,
    /// Fresh scenarios per family (GP fields 1..=N, mixtures N+1..=2N); the paper has 6.
    #[arg(long, value_name = "N", default_value_t = PAPER_PER_FAMILY)]
    scenarios: usize,
}

pub fn run(a: Args) -> Result<()> {
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let out = a
        .run
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/reproduce"));
    let mut cfg = BatchConfig::paper(a.run.seed);
    if let Some(p) = &a.planners {
        cfg.planners = p.clone();
    }
    for (i, p) in cfg.planners.iter().enumerate() {
        if cfg.planners[..i].contains(p) {
            bail!("--planners names {p} twice");
        }
    }
    cfg.planner = a.planner_args.opts()?;
    let grid = a.grid.grid()?;
    cfg.mission = a.rules.config_on(&grid, "the generated grid")?;
    let Some(end) = a.run.seed.checked_add(a.repeats) else {
        bail!(
            "--seed {} with --repeats {} runs past the largest seed",
            a.run.seed,
            a.repeats
        );
    };
    let plan = Reproduce {
        seeds: (a.run.seed..end).collect(),
        specs: a.mixture.specs_per_family(a.scenarios)?,
        grid,
        per_family: a.scenarios,
        batch: cfg,
        eval: a.eval.config()?,
        intervals: a.stats.config(),
        figures: if a.summary_figures {
            Figures::Summary
        } else if a.no_figures {
            Figures::None
        } else {
            Figures::All
        },
    };
    let bars = Bars::new();
    let t0 = Instant::now();
    let studies = with_threads(a.run.threads, || plan.run(&bars))??;
    bars.finish();
    let compute = t0.elapsed().as_secs_f64();
    let (texts, manifest) = plan.write(&out, &studies, std::env::args().collect(), compute)?;
    let (fits, t_write) = (manifest.planner_gp_fits, manifest.seconds.writing);
    print!("{}", texts.table1);
    if plan.batch.planners.contains(&Robot::Lattice) {
        let budget = plan.batch.mission.budget;
        let cells = tidepool_core::simulate::lattice_cells(&plan.grid, budget)?;
        let count = |f: fn(&tidepool_core::Cell) -> usize| {
            let mut v: Vec<usize> = cells.iter().map(f).collect();
            v.sort_unstable();
            v.dedup();
            v.len()
        };
        println!(
            "lattice: {budget} cells on a {} x {} lattice revealed without a path (unreachable; a floor)",
            count(|c| c.col),
            count(|c| c.row)
        );
    }
    print!("{}{}", texts.versus, texts.per_seed);
    let (first, s0) = (&studies[0], studies[0].seconds);
    eprintln!(
        "reproduce: {} seed(s) x {} scenarios x {} planners in {compute:.3} s compute \
         (seed {}: scenarios {:.3} s, missions {:.3} s, evaluation {:.3} s); {fits} planner GP fits; \
         files {t_write:.2} s; results in {}",
        plan.seeds.len(),
        first.scenarios.len(),
        plan.batch.planners.len(),
        plan.seeds[0],
        s0[0],
        s0[1],
        s0[2],
        out.display()
    );
    Ok(())
}
