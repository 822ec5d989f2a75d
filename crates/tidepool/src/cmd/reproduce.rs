//! `tidepool reproduce`: the robot half of the paper from scratch, once or over many seeds.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use tidepool_core::planner::{PlannerKind, Robot};
use tidepool_eval::analysis::{
    Group, Scored, SeedRow, per_seed, per_seed_text, versus, versus_text,
};
use tidepool_eval::batch::BatchConfig;
use tidepool_eval::evaluation::{RunScores, Truth};
use tidepool_eval::figures::{run_set_figures, summary_figures};
use tidepool_eval::results::{
    Replication, ReproduceManifest, Seconds, replicate, write_csv, write_json, write_results,
    write_table, write_text,
};

use super::common::{
    EvalArgs, MixtureOpts, PAPER_PER_FAMILY, PlannerArgs, StatsArgs, VERSION, with_threads,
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
    let eval = a.eval.config()?;
    let bars = Bars::new();
    let t0 = Instant::now();
    let Some(end) = a.run.seed.checked_add(a.repeats) else {
        bail!(
            "--seed {} with --repeats {} runs past the largest seed",
            a.run.seed,
            a.repeats
        );
    };
    let seeds: Vec<u64> = (a.run.seed..end).collect();
    let specs = a.mixture.specs_per_family(a.scenarios)?;
    let studies = with_threads(a.run.threads, || {
        seeds
            .iter()
            .map(|&s| replicate(s, &specs, &cfg, &eval, &bars))
            .collect::<Result<Vec<Replication>, _>>()
    })??;
    bars.finish();
    let compute = t0.elapsed().as_secs_f64();
    let seconds: Vec<[f64; 3]> = studies.iter().map(|s| s.seconds).collect();

    let t = Instant::now();
    let first = &studies[0];
    if a.repeats == 1 {
        tidepool_core::io::write_scenario_set(
            &out.join("scenarios"),
            &first.scenarios,
            Some(a.run.seed),
        )?;
        for r in &first.runs {
            tidepool_core::io::write_run_files(
                &out.join("runs").join(&r.who),
                r,
                first.scenarios[0].field.grid(),
            )?;
        }
    }
    let all_scores: Vec<RunScores> = studies
        .iter()
        .flat_map(|s| s.scores.iter().cloned())
        .collect();
    let scored = Scored::new(all_scores, Vec::new());
    let intervals = a.stats.config();
    let text = write_results(&out.join("results"), &scored, intervals.as_ref())?;
    // Every other robot against the paper's planner, paired by scenario, and against the floor.
    let entropy = Group::from(PlannerKind::Entropy);
    let floor = Group::from(Robot::Lattice);
    let vs_text = if scored.order.contains(&entropy) && scored.robots().len() > 1 {
        let floor = scored.order.contains(&floor).then_some(&floor);
        let rows = versus(&scored, &entropy, floor, intervals.as_ref());
        write_table(&out.join("results"), "versus_entropy", &rows)?;
        versus_text(&rows)
    } else {
        String::new()
    };
    // Per-seed means only say something over several seeds.
    let mut seed_text = String::new();
    if a.repeats > 1 {
        let seed_rows: Vec<SeedRow> = per_seed(&scored);
        seed_text = per_seed_text(&seed_rows);
        write_csv(&out.join("results/per_seed.csv"), &seed_rows)?;
        write_text(&out.join("results/per_seed.txt"), &seed_text)?;
    }
    if a.summary_figures {
        summary_figures(&scored, &out, "figures")?;
    } else if !a.no_figures && a.repeats == 1 {
        let truths: Vec<_> = first.scenarios.iter().map(Truth::from).collect();
        // One seed: its scores are all of `scored`.
        run_set_figures(&scored, &first.runs, &truths, &out, "figures")?;
    }
    let t_write = t.elapsed().as_secs_f64();
    let steps = || studies.iter().flat_map(|s| &s.runs).flat_map(|r| &r.steps);
    let fits = steps().filter(|s| s.fit.is_some()).count();
    let evals: usize = steps()
        .filter_map(|s| s.fit.as_ref().map(|f| f.evaluations))
        .sum();
    let manifest = ReproduceManifest {
        tool: "tidepool".into(),
        version: VERSION.into(),
        command: std::env::args().collect(),
        seeds: seeds.clone(),
        scenario_specs: specs,
        scenarios_per_family: a.scenarios,
        planners: cfg.planners.clone(),
        planner: cfg.planner.clone(),
        mission: cfg.mission,
        evaluation: eval,
        intervals,
        seconds: Seconds {
            per_seed_scenarios_missions_evaluation: seconds.clone(),
            compute_total: compute,
            writing: t_write,
        },
        planner_gp_fits: fits,
        planner_lml_evaluations: evals,
    };
    write_json(&out.join("manifest.json"), &manifest)?;
    print!("{text}");
    if scored.order.contains(&floor) {
        println!(
            "lattice: 190 cells on a 19 x 10 lattice revealed without a path (unreachable; a floor)"
        );
    }
    print!("{vs_text}{seed_text}");
    eprintln!(
        "reproduce: {} seed(s) x {} scenarios x {} planners in {compute:.3} s compute \
         (seed {}: scenarios {:.3} s, missions {:.3} s, evaluation {:.3} s); {fits} planner GP fits; \
         files {t_write:.2} s; results in {}",
        seeds.len(),
        first.scenarios.len(),
        cfg.planners.len(),
        seeds[0],
        seconds[0][0],
        seconds[0][1],
        seconds[0][2],
        out.display()
    );
    Ok(())
}
