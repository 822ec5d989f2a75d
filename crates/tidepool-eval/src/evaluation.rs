//! Scoring runs against the truth: both reconstructions and the over-time series.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tidepool_core::gp::FitReport;
use tidepool_core::metrics::{checkpoints_for, paper_unit, rmse};
use tidepool_core::reconstruct::{GpMethod, Reconstructor, V4Method};
use tidepool_core::record::{RunKind, RunRecord};
use tidepool_core::scenario::Family;
use tidepool_core::{CoordFrame, Error, Field, Result, Sample};

use crate::progress::Observer;

/// How runs are scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalConfig {
    /// Coordinate frames V4 is run in (the first is the headline one).
    pub v4_coords: Vec<CoordFrame>,
    /// The evaluation GP.
    pub gp: GpMethod,
    /// Also refit the GP after 20, 40, ..., 180, 190 samples.
    pub over_time: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            v4_coords: vec![CoordFrame::Deg, CoordFrame::M],
            gp: GpMethod::default(),
            over_time: true,
        }
    }
}

/// The ground truth a run is scored against.
#[derive(Debug, Clone, Copy)]
pub struct Truth<'a> {
    /// Scenario number (1-based).
    pub id: usize,
    /// Field family.
    pub family: Family,
    /// The true field.
    pub field: &'a Field,
}

/// One reconstruction's error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// `v4` or `gp`.
    pub method: String,
    /// Coordinates the method worked in.
    pub coords: CoordFrame,
    /// True RMSE, sqrt(SSE / N).
    pub rmse: f64,
    /// The paper's unit, sqrt(SSE) / N.
    pub paper_unit: f64,
    /// The GP fit, for GP.
    pub fit: Option<FitReport>,
}

impl Score {
    /// The key used in tables: `gp`, `v4_deg`, `v4_m`.
    pub fn key(&self) -> String {
        match self.method.as_str() {
            "v4" => format!("v4_{}", self.coords.name()),
            m => m.to_string(),
        }
    }
}

/// GP error after the first `samples` samples, in collection order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimePoint {
    /// Samples used.
    pub samples: usize,
    /// True RMSE.
    pub rmse: f64,
    /// The paper's unit.
    pub paper_unit: f64,
}

/// Everything measured about one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunScores {
    /// Scenario number.
    pub scenario: usize,
    /// Seed of the run (robots: the study's master seed), so repeated studies stay apart.
    pub seed: u64,
    /// Field family.
    pub family: Family,
    /// Planner name or participant code.
    pub who: String,
    /// Robot, human or agent.
    pub kind: RunKind,
    /// Samples collected.
    pub samples: usize,
    /// Final reconstructions: V4 in each frame, then GP.
    pub scores: Vec<Score>,
    /// GP error over time (empty unless asked for).
    pub over_time: Vec<TimePoint>,
}

fn score(method: &dyn Reconstructor, samples: &[Sample], truth: &Field) -> Result<Score> {
    let est = method.reconstruct(samples, &truth.grid)?;
    Ok(Score {
        method: method.name().to_string(),
        coords: est.coords,
        rmse: rmse(&est.field, truth)?,
        paper_unit: paper_unit(&est.field, truth)?,
        fit: est.fit,
    })
}

/// Scores one run (samples in collection order) against its truth.
pub fn evaluate_samples(
    samples: &[Sample],
    truth: &Field,
    cfg: &EvalConfig,
) -> Result<(Vec<Score>, Vec<TimePoint>)> {
    let mut scores = Vec::new();
    for &coords in &cfg.v4_coords {
        scores.push(score(&V4Method { coords }, samples, truth)?);
    }
    let n = samples.len();
    let mut over_time = Vec::new();
    if cfg.over_time {
        for k in checkpoints_for(n) {
            // The last checkpoint is the full run: its score is the final GP score.
            let s = score(&cfg.gp, &samples[..k], truth)?;
            over_time.push(TimePoint {
                samples: k,
                rmse: s.rmse,
                paper_unit: s.paper_unit,
            });
            if k == n {
                scores.push(s);
            }
        }
    }
    if scores.iter().all(|s| s.method != "gp") {
        scores.push(score(&cfg.gp, samples, truth)?);
    }
    Ok((scores, over_time))
}

/// Scores one run; errors if the run's scenario has no truth.
pub fn evaluate_run(run: &RunRecord, truths: &[Truth<'_>], cfg: &EvalConfig) -> Result<RunScores> {
    let truth = truths
        .iter()
        .find(|t| t.id == run.scenario)
        .ok_or_else(|| {
            Error::invalid(
                "scenario",
                format!(
                    "run of {} names scenario {} which has no field",
                    run.who, run.scenario
                ),
            )
        })?;
    let (scores, over_time) = evaluate_samples(&run.samples, truth.field, cfg)?;
    Ok(RunScores {
        scenario: run.scenario,
        seed: run.seed,
        family: truth.family,
        who: run.who.clone(),
        kind: run.kind,
        samples: run.samples.len(),
        scores,
        over_time,
    })
}

/// Scores all runs in parallel, keeping their order.
pub fn evaluate_runs(
    runs: &[RunRecord],
    truths: &[Truth<'_>],
    cfg: &EvalConfig,
    progress: &dyn Observer,
) -> Result<Vec<RunScores>> {
    progress.phase("evaluation", runs.len());
    runs.par_iter()
        .map(|r| {
            let s = evaluate_run(r, truths, cfg);
            progress.tick();
            s
        })
        .collect()
}
