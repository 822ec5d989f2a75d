//! `tidepool evaluate`: any runs against any fields, both reconstructions.

use std::path::PathBuf;

use anyhow::Result;
use tidepool_core::record::RunKind;
use tidepool_eval::analysis::Scored;
use tidepool_eval::evaluation::{Truth, score_runs};
use tidepool_eval::results::{write_results, write_table};

use super::common::{EvalArgs, LoadedScenario, StatsArgs, load_runs, load_scenarios, with_threads};
use crate::progress::Bars;

/// Arguments of `tidepool evaluate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario folder with the true fields (from `tidepool scenarios`).
    #[arg(long)]
    scenarios: PathBuf,
    /// Run files or folders: `*_run.json` records or `scenario_NN_samples.csv` files.
    #[arg(long, num_args = 1.., required = true)]
    runs: Vec<PathBuf>,
    #[command(flatten)]
    eval: EvalArgs,
    #[command(flatten)]
    stats: StatsArgs,
    /// Who made runs read from bare sample files: human, robot or agent.
    #[arg(long, value_enum, default_value_t = RunKind::Human)]
    samples_kind: RunKind,
    /// Worker threads.
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder for scores and tables.
    #[arg(long, default_value = "out/evaluate")]
    out: PathBuf,
}

pub fn run(a: Args) -> Result<()> {
    let scenarios: Vec<LoadedScenario> = load_scenarios(&a.scenarios)?;
    let set = load_runs(&a.runs, &scenarios, a.samples_kind)?;
    let runs = set.runs;
    let truths: Vec<Truth<'_>> = scenarios.iter().map(Truth::from).collect();
    let cfg = a.eval.config()?;
    let bars = Bars::new();
    let scored = with_threads(a.threads, || score_runs(runs, &truths, &cfg, &bars))??;
    bars.finish();
    let n = scored.scores.len();
    let excluded = scored.excluded;
    let scored = Scored::new(scored.scores, set.participants);
    let text = write_results(&a.out, &scored, a.stats.config().as_ref())?;
    // Runs that cannot be reconstructed (a field finished without a sample) are left out as
    // the report leaves them out, and listed beside the results.
    write_table(&a.out, "excluded_runs", &excluded)?;
    print!("{text}");
    for e in &excluded {
        eprintln!(
            "left out: {} ({}) on scenario {}, {} samples: {}",
            e.who, e.kind, e.scenario, e.samples, e.reason
        );
    }
    eprintln!(
        "scored {n} runs ({} left out, listed in excluded_runs.csv); results in {}",
        excluded.len(),
        a.out.display()
    );
    Ok(())
}
