//! `tidepool reproduce`: the robot half of the paper from scratch.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use serde_json::json;
use tidepool_core::CoordFrame;
use tidepool_eval::batch::{BatchConfig, run_missions};
use tidepool_eval::evaluation::{EvalConfig, Truth, evaluate_runs};

use super::common::{VERSION, generate_scenarios, with_threads, write_run, write_scenarios};
use super::evaluate::write_results;
use crate::RunOpts;
use crate::figures;
use crate::output::write_json;
use crate::progress::Bars;

/// Arguments of `tidepool reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    run: RunOpts,
    /// Planners, comma-separated (default: entropy, entropy_mean, random, lawnmower).
    #[arg(long, value_delimiter = ',')]
    planners: Option<Vec<String>>,
    /// Weight of the mean term of entropy_mean.
    #[arg(long, default_value_t = 0.25)]
    alpha: f64,
    /// Coordinates for V4, comma-separated; the first is the headline (paper: deg).
    #[arg(long, default_value = "deg,m", value_delimiter = ',')]
    coords: Vec<CoordFrame>,
    /// Skip the SVG/PNG figures (numbers only).
    #[arg(long)]
    no_figures: bool,
}

pub fn run(a: Args) -> Result<()> {
    let out = a
        .run
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/reproduce"));
    let mut cfg = BatchConfig::paper(a.run.seed);
    if let Some(p) = &a.planners {
        cfg.planners = p.clone();
    }
    cfg.alpha = a.alpha;
    let eval = EvalConfig {
        v4_coords: a.coords.clone(),
        ..EvalConfig::default()
    };
    let bars = Bars::new();
    let t0 = Instant::now();
    let (scenarios, runs, scores, times) = with_threads(a.run.threads, || -> Result<_> {
        let t = Instant::now();
        let scenarios = generate_scenarios(a.run.seed)?;
        let t_scen = t.elapsed().as_secs_f64();
        let truths: Vec<Truth<'_>> = scenarios.iter().map(|s| s.truth()).collect();
        let t = Instant::now();
        let runs = run_missions(&truths, &cfg, &bars)?;
        let t_miss = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let scores = evaluate_runs(&runs, &truths, &eval, &bars)?;
        let t_eval = t.elapsed().as_secs_f64();
        Ok((scenarios, runs, scores, [t_scen, t_miss, t_eval]))
    })??;
    bars.finish();
    let compute = t0.elapsed().as_secs_f64();

    let t = Instant::now();
    write_scenarios(&out.join("scenarios"), &scenarios, Some(a.run.seed))?;
    for r in &runs {
        write_run(&out.join("runs").join(&r.who), r, &scenarios[0].field.grid)?;
    }
    let text = write_results(&out.join("results"), &scores)?;
    if !a.no_figures {
        figures::reproduce_figures(&out.join("figures"), &scenarios, &runs, &scores)?;
    }
    let t_write = t.elapsed().as_secs_f64();
    let fits: usize = runs
        .iter()
        .flat_map(|r| &r.steps)
        .filter(|s| s.fit.is_some())
        .count();
    let evals: usize = runs
        .iter()
        .flat_map(|r| &r.steps)
        .filter_map(|s| s.fit.as_ref().map(|f| f.evaluations))
        .sum();
    write_json(
        &out.join("manifest.json"),
        &json!({
            "tool": "tidepool", "version": VERSION, "command": std::env::args().collect::<Vec<_>>(),
            "seed": a.run.seed, "planners": cfg.planners, "alpha": cfg.alpha,
            "mission": cfg.mission, "evaluation": eval,
            "seconds": {"scenarios": times[0], "missions": times[1], "evaluation": times[2],
                        "compute_total": compute, "writing": t_write},
            "planner_gp_fits": fits, "planner_lml_evaluations": evals,
        }),
    )?;
    print!("{text}");
    eprintln!(
        "reproduce: {} scenarios x {} planners in {compute:.3} s (scenarios {:.3} s, missions {:.3} s, evaluation {:.3} s); files {t_write:.2} s; results in {}",
        scenarios.len(),
        cfg.planners.len(),
        times[0],
        times[1],
        times[2],
        out.display()
    );
    Ok(())
}
