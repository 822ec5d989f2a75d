//! `tidepool evaluate`: any runs against any fields, both reconstructions.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use tidepool_core::record::RunKind;
use tidepool_eval::evaluation::{RunScores, Truth, evaluate_runs};
use tidepool_eval::table::{over_time, table1, table1_text};

use super::common::{EvalArgs, LoadedScenario, load_runs, load_scenarios, with_threads};
use crate::output::{ensure_dir, write_csv, write_json, write_text};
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
    /// Who made runs read from bare sample files: human, robot or agent.
    #[arg(long, default_value = "human")]
    samples_kind: String,
    /// Worker threads.
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder for scores and tables.
    #[arg(long, default_value = "out/evaluate")]
    out: PathBuf,
}

/// One row of the per-field table: a run's score with one reconstruction.
#[derive(serde::Serialize)]
pub struct PerFieldRow<'a> {
    pub scenario: usize,
    pub family: String,
    pub who: &'a str,
    pub kind: String,
    pub reconstruction: String,
    pub samples: usize,
    pub rmse: f64,
    pub paper_unit: f64,
}

/// Flattens scores into per-field rows.
pub fn per_field_rows(scores: &[RunScores]) -> Vec<PerFieldRow<'_>> {
    scores
        .iter()
        .flat_map(|s| {
            s.scores.iter().map(move |sc| PerFieldRow {
                scenario: s.scenario,
                family: s.family.to_string(),
                who: &s.who,
                kind: s.kind.name().to_string(),
                reconstruction: sc.key(),
                samples: s.samples,
                rmse: sc.rmse,
                paper_unit: sc.paper_unit,
            })
        })
        .collect()
}

/// Writes scores.json, per_field.csv, table1.{csv,json,txt} and over_time.{csv,json}.
pub fn write_results(dir: &Path, scores: &[RunScores]) -> Result<String> {
    ensure_dir(dir)?;
    write_json(&dir.join("scores.json"), scores)?;
    write_csv(&dir.join("per_field.csv"), &per_field_rows(scores))?;
    let t1 = table1(scores);
    write_csv(&dir.join("table1.csv"), &t1)?;
    write_json(&dir.join("table1.json"), &t1)?;
    let text = table1_text(&t1);
    write_text(&dir.join("table1.txt"), &text)?;
    let ot = over_time(scores);
    write_csv(&dir.join("over_time.csv"), &ot)?;
    write_json(&dir.join("over_time.json"), &ot)?;
    Ok(text)
}

pub fn run(a: Args) -> Result<()> {
    let scenarios: Vec<LoadedScenario> = load_scenarios(&a.scenarios)?;
    let kind = match a.samples_kind.as_str() {
        "human" => RunKind::Human,
        "robot" => RunKind::Robot,
        "agent" => RunKind::Agent,
        other => bail!("--samples-kind: expected human, robot or agent, got {other:?}"),
    };
    let runs = load_runs(&a.runs, &scenarios, kind)?;
    let truths: Vec<Truth<'_>> = scenarios.iter().map(|s| s.truth()).collect();
    let cfg = a.eval.config()?;
    let bars = Bars::new();
    let scores = with_threads(a.threads, || evaluate_runs(&runs, &truths, &cfg, &bars))??;
    bars.finish();
    let text = write_results(&a.out, &scores)?;
    print!("{text}");
    eprintln!(
        "scored {} runs; results in {}",
        scores.len(),
        a.out.display()
    );
    Ok(())
}
