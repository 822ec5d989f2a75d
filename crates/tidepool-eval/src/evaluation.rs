//! Scoring runs against the truth: both reconstructions and the over-time series.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tidepool_core::gp::FitReport;
use tidepool_core::io::LoadedScenario;
use tidepool_core::metrics::{checkpoints_for, paper_unit, rmse};
use tidepool_core::reconstruct::{GpMethod, Reconstructor, V4Method};
use tidepool_core::record::{RunKind, RunRecord};
use tidepool_core::scenario::Family;
use tidepool_core::{CoordFrame, Error, Field, Grid, Result, Sample};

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

/// A reconstruction runs are scored with, as tables and figures name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reconstruction {
    /// MATLAB's V4 spline in lon/lat degrees (the paper's frame).
    V4Deg,
    /// The evaluation GP.
    Gp,
    /// V4 in metres.
    V4M,
    /// V4 in grid units (10 per cell, whatever their size): unit-free.
    V4Grid,
}

impl Reconstruction {
    /// Every reconstruction in the order tables show them.
    pub const ALL: [Reconstruction; 4] = [
        Reconstruction::V4Deg,
        Reconstruction::Gp,
        Reconstruction::V4M,
        Reconstruction::V4Grid,
    ];

    /// V4 in coordinate frame `coords`.
    pub fn v4(coords: CoordFrame) -> Reconstruction {
        match coords {
            CoordFrame::Deg => Reconstruction::V4Deg,
            CoordFrame::M => Reconstruction::V4M,
            CoordFrame::Grid => Reconstruction::V4Grid,
        }
    }

    /// The key in file names and table cells: `v4_deg`, `gp`, `v4_m`, `v4_grid`.
    pub fn key(self) -> &'static str {
        match self {
            Reconstruction::V4Deg => "v4_deg",
            Reconstruction::Gp => "gp",
            Reconstruction::V4M => "v4_m",
            Reconstruction::V4Grid => "v4_grid",
        }
    }

    /// The name in captions and headings.
    pub fn title(self) -> &'static str {
        match self {
            Reconstruction::V4Deg => "V4 (degrees, as the paper)",
            Reconstruction::Gp => "GP",
            Reconstruction::V4M => "V4 (metres)",
            Reconstruction::V4Grid => "V4 (grid units)",
        }
    }
}

impl std::fmt::Display for Reconstruction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

impl<'a> From<&'a LoadedScenario> for Truth<'a> {
    fn from(s: &'a LoadedScenario) -> Self {
        Truth {
            id: s.id,
            family: s.family,
            field: &s.field,
        }
    }
}

impl<'a> From<&'a tidepool_core::scenario::Scenario> for Truth<'a> {
    fn from(s: &'a tidepool_core::scenario::Scenario) -> Self {
        Truth {
            id: s.id,
            family: s.spec.family(),
            field: &s.field,
        }
    }
}

/// One reconstruction's error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// True RMSE, sqrt(SSE / N).
    pub rmse: f64,
    /// The paper's unit, sqrt(SSE) / N.
    pub paper_unit: f64,
    /// The GP fit, for GP.
    pub fit: Option<FitReport>,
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
    /// The run's budget (`190 cells`, `5000 m`; empty when its record does not say).
    #[serde(default)]
    pub budget: String,
    /// Track length travelled, metres, when its record says.
    #[serde(default)]
    pub travelled_m: Option<f64>,
    /// Final reconstructions: V4 in each frame, then GP.
    pub scores: Vec<Score>,
    /// GP error over time (empty unless asked for).
    pub over_time: Vec<TimePoint>,
    /// The steps shown a suggestion (an assisted condition), in order.
    #[serde(default)]
    pub suggestions: Vec<SuggestionStep>,
}

impl RunScores {
    /// Steps shown a suggestion.
    pub fn suggested(&self) -> usize {
        self.suggestions.len()
    }

    /// Of those, steps whose waypoint was the suggested cell.
    pub fn taken(&self) -> usize {
        self.suggestions.iter().filter(|s| s.taken).count()
    }
}

/// One step that was shown a suggestion: when in the mission, how far from where the
/// participant stood, and whether they took it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SuggestionStep {
    /// Samples collected before the step.
    pub samples_before: usize,
    /// Distance from the position before the step (the start or the last waypoint) to the
    /// suggested cell, metres.
    pub distance_m: f64,
    /// True when the waypoint set was the suggested cell.
    pub taken: bool,
}

/// The suggestion steps of `run` on `grid`.
fn suggestion_steps(run: &RunRecord, grid: &Grid) -> Vec<SuggestionStep> {
    let mut at = run.start;
    let mut before = 0;
    let mut out = Vec::new();
    for st in &run.steps {
        if let Some(g) = st.suggestion {
            let ([x0, y0], [x1, y1]) = (grid.xy_m(at), grid.xy_m(g.cell));
            out.push(SuggestionStep {
                samples_before: before,
                distance_m: (x1 - x0).hypot(y1 - y0),
                taken: g.taken,
            });
        }
        at = st.waypoint;
        before = st.samples_after;
    }
    out
}

fn score(
    method: &dyn Reconstructor,
    reconstruction: Reconstruction,
    samples: &[Sample],
    truth: &Field,
) -> Result<Score> {
    let est = method.reconstruct(samples, truth.grid())?;
    Ok(Score {
        reconstruction,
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
        scores.push(score(
            &V4Method { coords },
            Reconstruction::v4(coords),
            samples,
            truth,
        )?);
    }
    let n = samples.len();
    let mut over_time = Vec::new();
    if cfg.over_time {
        for k in checkpoints_for(n) {
            // The last checkpoint is the full run: its score is the final GP score.
            let s = score(&cfg.gp, Reconstruction::Gp, &samples[..k], truth)?;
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
    if scores
        .iter()
        .all(|s| s.reconstruction != Reconstruction::Gp)
    {
        scores.push(score(&cfg.gp, Reconstruction::Gp, samples, truth)?);
    }
    Ok((scores, over_time))
}

/// Checks that measured samples (a vehicle's) can be scored against `truth`: every cell on
/// its grid and on its water.
pub fn check_cells_on(samples: &[Sample], truth: &Field) -> Result<()> {
    for (i, s) in samples.iter().enumerate() {
        if !truth.grid().contains(s.cell) {
            return Err(Error::invalid(
                "samples",
                format!("sample {} at {} is off the field's grid", i + 1, s.cell),
            ));
        }
        if truth.is_land(s.cell) {
            return Err(Error::invalid(
                "samples",
                format!("sample {} at {} is on the field's land", i + 1, s.cell),
            ));
        }
    }
    Ok(())
}

/// Checks that a run was taken on `truth`: every sampled cell lies on its grid and
/// carries the field's value there. Catches a run scored against another seed's field.
pub fn check_run_against(samples: &[Sample], truth: &Field) -> Result<()> {
    check_cells_on(samples, truth)?;
    for (i, s) in samples.iter().enumerate() {
        let t = truth.at(s.cell);
        if (s.value - t).abs() > 1e-9 * t.abs().max(1.0) {
            return Err(Error::invalid(
                "samples",
                format!(
                    "sample {} at {} has value {} but the field has {t}: the run was not taken \
                     on this field (another seed or other scenario options?)",
                    i + 1,
                    s.cell,
                    s.value
                ),
            ));
        }
    }
    Ok(())
}

/// A run that could not be scored: which run, and the core error underneath.
#[derive(Debug, thiserror::Error)]
#[error("{who} ({}) on scenario {scenario}: {source}", .kind.name())]
pub struct RunError {
    /// Planner name or participant code.
    pub who: String,
    /// Robot, human or agent.
    pub kind: RunKind,
    /// The run's scenario number.
    pub scenario: usize,
    /// Why.
    #[source]
    pub source: Error,
}

impl RunError {
    /// `source`, said of `run`.
    fn of(run: &RunRecord, source: Error) -> RunError {
        RunError {
            who: run.who.clone(),
            kind: run.kind,
            scenario: run.scenario,
            source,
        }
    }
}

/// The truth of `run`, checked: a field of its number whose values its samples carry (or,
/// for measured samples, a vehicle's, whose grid holds them).
fn truth_of<'t, 'a>(run: &RunRecord, truths: &'t [Truth<'a>]) -> Result<&'t Truth<'a>, RunError> {
    let truth = truths
        .iter()
        .find(|t| t.id == run.scenario)
        .ok_or_else(|| RunError::of(run, Error::invalid("scenario", "no field has this number")))?;
    let checked = if run.measured {
        check_cells_on(&run.samples, truth.field)
    } else {
        check_run_against(&run.samples, truth.field)
    };
    checked.map_err(|e| RunError::of(run, e))?;
    Ok(truth)
}

/// Scores one run after checking it against its truth; errors name the run.
pub fn evaluate_run(
    run: &RunRecord,
    truths: &[Truth<'_>],
    cfg: &EvalConfig,
) -> Result<RunScores, RunError> {
    let context = |source: Error| RunError::of(run, source);
    let truth = truth_of(run, truths)?;
    let (scores, over_time) = evaluate_samples(&run.samples, truth.field, cfg).map_err(context)?;
    Ok(RunScores {
        scenario: run.scenario,
        seed: run.seed,
        family: truth.family,
        who: run.who.clone(),
        kind: run.kind,
        samples: run.samples.len(),
        budget: run.rules.map(|r| r.budget_name()).unwrap_or_default(),
        travelled_m: run.travelled_m,
        scores,
        over_time,
        suggestions: suggestion_steps(run, truth.field.grid()),
    })
}

/// A run that could not be scored (a participant who finished a field with no samples), with
/// the reason: listed and counted, never dropped silently.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Excluded {
    /// Participant code or planner.
    pub who: String,
    /// `human`, `agent` or `robot`.
    pub kind: String,
    /// Field id.
    pub scenario: usize,
    /// Samples the run collected.
    pub samples: usize,
    /// Why it could not be scored.
    pub reason: String,
}

/// The runs that could be scored with their scores (same order), and those left out.
#[derive(Debug, Clone)]
pub struct ScoredRuns {
    /// The runs scored.
    pub runs: Vec<RunRecord>,
    /// Their scores, in the same order.
    pub scores: Vec<RunScores>,
    /// The runs left out, with why.
    pub excluded: Vec<Excluded>,
}

/// Scores `runs` as a study's runs are scored (`evaluate` and the report alike): a run with
/// no samples (a field finished without a click, which the study allows) is left out and
/// listed in [`ScoredRuns::excluded`]; every other run must score. A run without a field of
/// its number, whose samples are not its field's, or that fails to reconstruct is an error.
pub fn score_runs(
    runs: Vec<RunRecord>,
    truths: &[Truth<'_>],
    cfg: &EvalConfig,
    progress: &dyn Observer,
) -> Result<ScoredRuns, RunError> {
    let (empty, runs): (Vec<RunRecord>, Vec<RunRecord>) =
        runs.into_iter().partition(|r| r.samples.is_empty());
    let mut excluded = Vec::with_capacity(empty.len());
    for r in &empty {
        truth_of(r, truths)?;
        excluded.push(Excluded {
            who: r.who.clone(),
            kind: r.kind.name().to_string(),
            scenario: r.scenario,
            samples: 0,
            reason: "no samples to reconstruct from (the field was finished without one)".into(),
        });
    }
    let scores = evaluate_runs(&runs, truths, cfg, progress)?;
    Ok(ScoredRuns {
        runs,
        scores,
        excluded,
    })
}

/// Scores all runs in parallel, keeping their order.
pub fn evaluate_runs(
    runs: &[RunRecord],
    truths: &[Truth<'_>],
    cfg: &EvalConfig,
    progress: &dyn Observer,
) -> Result<Vec<RunScores>, RunError> {
    progress.phase("evaluation", runs.len());
    runs.par_iter()
        .map(|r| {
            let s = evaluate_run(r, truths, cfg);
            progress.tick();
            s
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use tidepool_core::path::MissionConfig;
    use tidepool_core::planner::{PlannerKind, PlannerOpts};
    use tidepool_core::simulate::run_planner;
    use tidepool_core::{Cell, Grid};

    fn field(shift: f64) -> Field {
        let g = Grid::paper();
        let v = g
            .cells()
            .map(|c| {
                let [x, y] = g.xy_m(c);
                10.0 + 5.0 * ((x + shift) / 70.0).sin() * (y / 50.0).cos()
            })
            .collect();
        Field::new(g, v).unwrap()
    }

    fn run_on(f: &Field) -> RunRecord {
        let mut p = PlannerKind::Random.build(&PlannerOpts::default());
        run_planner(f, 1, p.as_mut(), MissionConfig::default(), 2).unwrap()
    }

    /// Each suggestion is placed after the samples of the steps before it and measured from
    /// where the vehicle stood: the start, then each waypoint in turn.
    #[test]
    fn suggestions_are_measured_from_the_position_before_their_step() {
        let f = field(0.0);
        let mut run = run_on(&f);
        run.start = Cell::new(0, 0);
        let at = [
            Cell::new(5, 0),
            Cell::new(5, 5),
            Cell::new(9, 5),
            Cell::new(9, 8),
        ];
        let shown = [
            Some((Cell::new(3, 4), false)),
            Some((Cell::new(5, 5), true)),
            None,
            Some((Cell::new(12, 9), false)),
        ];
        run.steps.truncate(4);
        for (k, st) in run.steps.iter_mut().enumerate() {
            st.waypoint = at[k];
            st.samples_after = 6 + 5 * k;
            st.suggestion =
                shown[k].map(|(cell, taken)| tidepool_core::record::Suggested { cell, taken });
        }
        let got = suggestion_steps(&run, f.grid());
        let want = [
            // from the start (0, 0) to (3, 4): 50 m, before any sample
            (0, 50.0, false),
            // from (5, 0) to (5, 5): 50 m, after step 0's 6 samples
            (6, 50.0, true),
            // from (9, 5), after step 2's 16 samples, to (12, 9): 50 m
            (16, 50.0, false),
        ];
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert_eq!((g.samples_before, g.taken), (w.0, w.2));
            assert!((g.distance_m - w.1).abs() < 1e-12, "{g:?}");
        }
    }

    #[test]
    fn over_time_uses_prefixes_in_collection_order_and_ends_at_the_final_score() {
        let f = field(0.0);
        let run = run_on(&f);
        let cfg = EvalConfig::default();
        let (scores, ot) = evaluate_samples(&run.samples, &f, &cfg).unwrap();
        let keys: Vec<Reconstruction> = scores.iter().map(|s| s.reconstruction).collect();
        assert_eq!(
            keys,
            [
                Reconstruction::V4Deg,
                Reconstruction::V4M,
                Reconstruction::Gp
            ]
        );
        let ks: Vec<usize> = ot.iter().map(|t| t.samples).collect();
        assert_eq!(ks, tidepool_core::metrics::OVER_TIME_CHECKPOINTS.to_vec());
        assert_eq!(ot.last().unwrap().rmse, scores[2].rmse);
        // The 40-sample point is the GP on exactly the first 40 samples.
        let first40 = score(&cfg.gp, Reconstruction::Gp, &run.samples[..40], &f).unwrap();
        assert_eq!(ot[1].rmse, first40.rmse);
        // Error falls as samples accumulate on this smooth field.
        assert!(ot.last().unwrap().rmse < ot[0].rmse);
    }

    #[test]
    fn a_run_from_another_field_is_refused_with_its_name() {
        let (a, b) = (field(0.0), field(30.0));
        let run = run_on(&a);
        let truths = [Truth {
            id: 1,
            family: Family::Gp,
            field: &b,
        }];
        let cfg = EvalConfig {
            over_time: false,
            ..EvalConfig::default()
        };
        let err = evaluate_run(&run, &truths, &cfg).unwrap_err();
        assert!(
            matches!(err.source, Error::Invalid { ref field, .. } if field == "samples"),
            "the core error is kept as the source: {err:?}"
        );
        assert_eq!((err.who.as_str(), err.scenario), ("random", 1));
        let e = err.to_string();
        assert!(
            e.contains("random") && e.contains("scenario 1") && e.contains("not taken"),
            "{e}"
        );
        let ok = [Truth {
            id: 1,
            family: Family::Gp,
            field: &a,
        }];
        assert!(evaluate_run(&run, &ok, &cfg).is_ok());
        let mut off = run.clone();
        off.samples[5].cell = Cell::new(99, 0);
        assert!(
            evaluate_run(&off, &ok, &cfg)
                .unwrap_err()
                .to_string()
                .contains("off the field")
        );
    }
}
