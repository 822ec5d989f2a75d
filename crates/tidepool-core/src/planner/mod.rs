//! Waypoint selectors behind one trait, [`Planner`]; [`PlannerKind`] names every one (the
//! paper's and those past it) and the virtual participants (scripted human strategies, see
//! [`agents`]). Each sees only a [`MissionView`], never the truth.

pub mod agents;
pub(crate) mod algebra;
pub mod assisted;
mod entropy;
mod kind;
mod lawnmower;
mod mi;
mod note;
mod random;
mod ucb;
mod variance_rate;

pub use entropy::{Acquisition, Candidates, EntropyPlanner, MeanScale};
pub use kind::{External, Launch, PlannerKind, Robot, UnknownPlanner};
pub use lawnmower::Lawnmower;
pub use mi::Mi;
pub use note::StepNote;
pub use random::RandomPlanner;
pub use ucb::Ucb;
pub use variance_rate::VarianceRate;

use rand::Rng as _;
use serde::{Deserialize, Serialize};

use faer::Mat;

use crate::gp::{FactorCache, FitNote, FitReport, Gp, GpConfig, Hyper, Prediction, Tuning};
use crate::path::MissionView;
use crate::rng::Rng;
use crate::{Cell, Result};

/// A planner's choice, with the diagnostics of the model behind it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The next waypoint.
    pub waypoint: Cell,
    /// The GP fit behind the choice, for model-based planners.
    pub fit: Option<FitReport>,
    /// Anything unusual (a fallback taken), for the step record.
    pub note: Option<StepNote>,
    /// In an assisted run, the assistant's suggestion and whether it was taken.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<crate::record::Suggested>,
}

impl Decision {
    /// A choice with no model behind it.
    pub fn plain(waypoint: Cell) -> Self {
        Decision {
            waypoint,
            fit: None,
            note: None,
            suggestion: None,
        }
    }
}

/// Builds a fresh planner for a robot's name with options: [`Robot::build_built_in`] in the
/// core, `tidepool_external::build_planner` where planners from outside may run too.
pub type BuildPlanner = fn(&Robot, &PlannerOpts) -> Result<Box<dyn Planner>>;

/// Chooses the next waypoint of a mission.
pub trait Planner: Send {
    /// A short stable name used in records and tables (e.g. `entropy`).
    fn name(&self) -> &str;
    /// The next waypoint given what has been seen so far.
    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision>;
    /// What a planner from outside Tidepool was (another process, a Python class), for its
    /// run record; `None` for the built-in planners.
    fn external(&self) -> Option<crate::record::ExternalPlanner> {
        None
    }
}

/// A uniformly random cell other than the current position (on a field with land, among
/// the water cells reachable from the start): the random planner's rule and every
/// model-based planner's first waypoint (no data yet).
pub fn random_cell(view: &MissionView<'_>, rng: &mut Rng) -> Cell {
    let n = view.grid.len();
    let here = view.grid.index(view.position);
    if view.chart.land().is_some() {
        let open: Vec<usize> = (0..n)
            .filter(|&i| i != here && view.chart.can_visit_index(i))
            .collect();
        if open.is_empty() {
            // Only the start is reachable: staying reveals it.
            return view.position;
        }
        return view.grid.cell(open[rng.random_range(0..open.len())]);
    }
    // Draw among the n - 1 other cells, then skip over the current one.
    let mut i = rng.random_range(0..n - 1);
    if i >= here {
        i += 1;
    }
    view.grid.cell(i)
}

/// The planner GP refitted on every sample seen (from `cfg`'s start, as the paper's planner
/// did), or, when there is nothing to fit or the fit fails, the decision to take instead: a
/// random waypoint, with the reason in its note. Shared by every model-based planner.
pub fn fit_or_fallback(
    view: &MissionView<'_>,
    cfg: &GpConfig,
    rng: &mut Rng,
) -> std::result::Result<Gp, Box<Decision>> {
    if view.samples.is_empty() {
        return Err(Box::new(Decision::plain(random_cell(view, rng))));
    }
    let (x, y) = training(view);
    Gp::fit(&x, &y, cfg).map_err(|e| {
        let mut d = Decision::plain(random_cell(view, rng));
        d.note = Some(StepNote::FitFailed {
            error: e.to_string(),
        });
        Box::new(d)
    })
}

/// The samples seen, as the GP's training points (grid coordinates) and targets.
fn training(view: &MissionView<'_>) -> (Vec<[f64; 2]>, Vec<f64>) {
    let x = view
        .samples
        .iter()
        .map(|s| view.grid.xy_grid(s.cell))
        .collect();
    let y = view.samples.iter().map(|s| s.value).collect();
    (x, y)
}

/// When a model-based planner optimises its GP's hyperparameters: before every waypoint
/// (`every` 1, the paper's protocol and the default), or every `every` waypoints, the GP
/// conditioned on all samples at the hyperparameters held in between (each such fit says
/// so in its report, [`FitNote::Held`]). On a large area the optimisation is most of a
/// waypoint's cost; its effect on RMSE is measured in docs/results/issue28.
#[derive(Debug, Clone)]
pub struct Refit {
    every: usize,
    /// The last optimised hyperparameters and the waypoints since that fit.
    held: Option<(Hyper, usize)>,
    /// Samples at the last call: fewer now means another mission.
    seen: usize,
    /// The posterior factor over the queries, extended between refits.
    factor: FactorCache,
}

impl Default for Refit {
    fn default() -> Self {
        Refit::every(1)
    }
}

impl Refit {
    /// Optimise before every `every`-th waypoint (1: every waypoint; 0 reads as 1).
    pub fn every(every: usize) -> Self {
        Refit {
            every: every.max(1),
            held: None,
            seen: 0,
            factor: FactorCache::default(),
        }
    }

    /// Drops the kept factor, so that the next waypoint solves V whole.
    #[cfg(test)]
    fn forget_factor(&mut self) {
        self.factor = FactorCache::default();
    }

    /// The posterior factor V at `xq` under this waypoint's `gp`, kept and extended by the
    /// new samples' rows while the hyperparameters are held ([`Gp::posterior_factor_cached`]);
    /// `None` at interval 1, whose planners solve their own.
    pub(crate) fn factor(&mut self, gp: &Gp, xq: &[[f64; 2]]) -> Option<&Mat<f64>> {
        (self.every > 1).then(|| self.kept_factor(gp, xq))
    }

    /// The posterior factor V at `xq` through the kept one, whatever the interval (a
    /// planner that checked [`interval`](Self::interval) itself).
    pub(crate) fn kept_factor(&mut self, gp: &Gp, xq: &[[f64; 2]]) -> &Mat<f64> {
        gp.posterior_factor_cached(xq, &mut self.factor)
    }

    /// The posterior at `xq` under this waypoint's `gp`: [`Gp::predict`] at interval 1,
    /// else from the kept factor ([`Gp::predict_from_factor`]).
    pub fn predict(&mut self, gp: &Gp, xq: &[[f64; 2]]) -> Prediction {
        match self.factor(gp, xq) {
            Some(v) => gp.predict_from_factor(xq, v),
            None => gp.predict(xq),
        }
    }

    /// The refit interval.
    pub fn interval(&self) -> usize {
        self.every
    }

    /// The planner GP for this waypoint (as [`fit_or_fallback`], which it is at `every`
    /// 1): optimised when the interval has passed, else fitted at the held
    /// hyperparameters; a held fit that fails is followed by an optimised one.
    pub fn fit(
        &mut self,
        view: &MissionView<'_>,
        cfg: &GpConfig,
        rng: &mut Rng,
    ) -> std::result::Result<Gp, Box<Decision>> {
        if view.samples.len() < self.seen || view.samples.is_empty() {
            // Another mission: nothing held carries over.
            self.held = None;
        }
        self.seen = view.samples.len();
        if let Some((hyper, after)) = self.held
            && after < self.every
            && !view.samples.is_empty()
        {
            let (x, y) = training(view);
            let fixed = GpConfig {
                init: hyper,
                tuning: Tuning::Fixed,
                ..*cfg
            };
            if let Ok(mut gp) = Gp::fit(&x, &y, &fixed) {
                gp.report.notes.push(FitNote::Held {
                    after,
                    every: self.every,
                });
                self.held = Some((hyper, after + 1));
                return Ok(gp);
            }
        }
        self.held = None;
        let gp = fit_or_fallback(view, cfg, rng)?;
        if self.every > 1 {
            self.held = Some((gp.hyper(), 1));
        }
        Ok(gp)
    }
}

/// The decision of a segment-scoring planner: the candidate with the highest finite score
/// (the first in the given order on ties), or a random waypoint with the reason when none
/// has one; the fit behind it recorded either way.
pub fn best_scored(
    scored: impl IntoIterator<Item = (Cell, f64)>,
    gp: &Gp,
    view: &MissionView<'_>,
    rng: &mut Rng,
) -> Decision {
    let mut best: Option<(Cell, f64)> = None;
    for (cell, value) in scored {
        if value.is_finite() && best.is_none_or(|(_, b)| value > b) {
            best = Some((cell, value));
        }
    }
    match best {
        Some((waypoint, _)) => Decision {
            waypoint,
            fit: Some(gp.report().clone()),
            note: None,
            suggestion: None,
        },
        None => Decision {
            waypoint: random_cell(view, rng),
            fit: Some(gp.report().clone()),
            suggestion: None,
            note: Some(StepNote::NoFiniteCandidate),
        },
    }
}

/// Settings shared by the named planners.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerOpts {
    /// Weight of the mean term of `entropy_mean` (the paper: 0.25).
    pub alpha: f64,
    /// Normalisation of the mean term of `entropy_mean`.
    pub mean_scale: MeanScale,
    /// The GP of the model-based planners.
    pub gp: GpConfig,
    /// Cells the GP planners may choose.
    pub candidates: Candidates,
    /// Waypoints per plan of `lookahead`.
    #[serde(default = "default_depth")]
    pub depth: usize,
    /// Steps `lookahead` follows at each level beyond the first.
    #[serde(default = "default_beam")]
    pub beam: usize,
    /// Weight of the standard deviation in `ucb`'s mu + beta sd.
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// Waypoints between optimisations of the planner GP's hyperparameters ([`Refit`]; 1,
    /// the paper's protocol, is the default and is not written).
    #[serde(default = "default_refit", skip_serializing_if = "is_default_refit")]
    pub refit_every: usize,
    /// `variance_rate` and `lookahead` score only the candidates that reveal at most this
    /// many times the pace (an approximation for large areas; `None`, every candidate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segment_cap: Option<usize>,
    /// Seconds a planner in another process (`exec:`) may take over each answer before its
    /// run fails (10 by default, not written then).
    #[serde(
        default = "default_exec_timeout",
        skip_serializing_if = "is_default_exec_timeout"
    )]
    pub exec_timeout: f64,
}

/// The default of [`PlannerOpts::exec_timeout`], in seconds.
pub const DEFAULT_EXEC_TIMEOUT: f64 = 10.0;

/// The longest [`PlannerOpts::exec_timeout`] taken, a day: a bound for a typo's sake.
pub const MAX_EXEC_TIMEOUT: f64 = 86_400.0;

fn default_exec_timeout() -> f64 {
    DEFAULT_EXEC_TIMEOUT
}

fn is_default_exec_timeout(s: &f64) -> bool {
    *s == DEFAULT_EXEC_TIMEOUT
}

fn default_refit() -> usize {
    1
}

fn is_default_refit(k: &usize) -> bool {
    *k == 1
}

fn default_beta() -> f64 {
    2.0
}

fn default_depth() -> usize {
    2
}

fn default_beam() -> usize {
    5
}

impl Default for PlannerOpts {
    fn default() -> Self {
        PlannerOpts {
            alpha: 0.25,
            mean_scale: MeanScale::SignSafe,
            gp: GpConfig::planner(),
            candidates: Candidates::All,
            depth: default_depth(),
            beam: default_beam(),
            beta: default_beta(),
            refit_every: default_refit(),
            segment_cap: None,
            exec_timeout: DEFAULT_EXEC_TIMEOUT,
        }
    }
}

/// A setting of [`PlannerOpts`] that has a rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerOption {
    /// `entropy_mean`'s mean weight.
    Alpha,
    /// `ucb`'s standard-deviation weight.
    Beta,
    /// `lookahead`'s plan length.
    Depth,
    /// `lookahead`'s beam.
    Beam,
    /// The planner GP's refit interval.
    RefitEvery,
    /// `variance_rate`'s and `lookahead`'s longest segment, in paces.
    SegmentCap,
    /// Seconds an `exec:` planner may take per answer.
    ExecTimeout,
}

impl PlannerOption {
    /// The option's name, as the command line spells it (`--alpha`, `--refit-every`).
    pub fn name(self) -> &'static str {
        match self {
            PlannerOption::Alpha => "alpha",
            PlannerOption::Beta => "beta",
            PlannerOption::Depth => "depth",
            PlannerOption::Beam => "beam",
            PlannerOption::RefitEvery => "refit-every",
            PlannerOption::SegmentCap => "segment-cap",
            PlannerOption::ExecTimeout => "exec-timeout",
        }
    }

    /// The option's key in a sweep plan's `[planner]` table (`refit_every`).
    pub fn key(self) -> &'static str {
        match self {
            PlannerOption::RefitEvery => "refit_every",
            PlannerOption::SegmentCap => "segment_cap",
            PlannerOption::ExecTimeout => "exec_timeout",
            other => other.name(),
        }
    }
}

impl std::fmt::Display for PlannerOption {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A planner setting that breaks its rule: the option, the rule, and the value given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{option} {rule}, got {value}")]
pub struct OptsError {
    /// Which setting.
    pub option: PlannerOption,
    /// What the value must be, e.g. `must be at least 1`.
    pub rule: &'static str,
    /// The value given.
    pub value: String,
}

impl PlannerOpts {
    /// Checks every setting against its rule: the one place the rules are written (the
    /// command line and the sweep plan both call it, each naming the option its own way).
    pub fn check(&self) -> std::result::Result<(), OptsError> {
        let bad = |option, rule, value: String| {
            Err(OptsError {
                option,
                rule,
                value,
            })
        };
        if !self.alpha.is_finite() {
            return bad(
                PlannerOption::Alpha,
                "must be a finite number",
                self.alpha.to_string(),
            );
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return bad(
                PlannerOption::Beta,
                "must be a finite number >= 0",
                self.beta.to_string(),
            );
        }
        if self.depth == 0 {
            return bad(
                PlannerOption::Depth,
                "must be at least 1",
                self.depth.to_string(),
            );
        }
        if self.beam == 0 {
            return bad(
                PlannerOption::Beam,
                "must be at least 1",
                self.beam.to_string(),
            );
        }
        if self.segment_cap == Some(0) {
            return bad(PlannerOption::SegmentCap, "must be at least 1", "0".into());
        }
        if self.refit_every == 0 {
            return bad(
                PlannerOption::RefitEvery,
                "must be at least 1",
                self.refit_every.to_string(),
            );
        }
        if !(self.exec_timeout > 0.0 && self.exec_timeout <= MAX_EXEC_TIMEOUT) {
            return bad(
                PlannerOption::ExecTimeout,
                "must be a number of seconds > 0 and at most 86400",
                self.exec_timeout.to_string(),
            );
        }
        Ok(())
    }
}

/// The small test mission: a 12 x 8 grid with a smooth field, budget 30, 10 waypoints.
#[cfg(test)]
pub(crate) fn small_mission() -> (crate::Field, crate::path::MissionConfig) {
    let g = crate::Grid::new(12, 8, 10.0, -118.5, 34.086).unwrap();
    let values: Vec<f64> = g
        .cells()
        .map(|c| (c.col as f64 * 0.6).sin() + (c.row as f64 * 0.4).cos())
        .collect();
    let cfg = crate::path::MissionConfig {
        budget: 30,
        max_waypoints: 10,
        start: None,
        budget_m: None,
    };
    (crate::Field::new(g, values).unwrap(), cfg)
}

/// A 30-cell mission of `planner` on a small smooth field (12 x 8, at most 10 waypoints),
/// checked against the rules every planner keeps: the whole budget spent, the waypoint
/// limit kept, every revealed cell new. Shared by the planners' tests.
#[cfg(test)]
pub(crate) fn small_mission_keeps_the_rules(planner: &mut dyn Planner) -> crate::record::RunRecord {
    let (field, cfg) = small_mission();
    let run = crate::simulate::run_planner(&field, 1, planner, cfg, 3).unwrap();
    assert_eq!(run.samples.len(), 30);
    assert!(run.waypoints.len() <= 10);
    let mut cells: Vec<Cell> = run.samples.iter().map(|s| s.cell).collect();
    cells.sort_by_key(|c| (c.row, c.col));
    cells.dedup();
    assert_eq!(cells.len(), 30, "every revealed cell is new");
    run
}

#[cfg(test)]
mod opts_tests {
    use super::*;

    #[test]
    fn check_names_the_first_setting_that_breaks_its_rule() {
        assert_eq!(PlannerOpts::default().check(), Ok(()));
        type Spoil = fn(&mut PlannerOpts);
        let cases: [(Spoil, PlannerOption); 10] = [
            (|o| o.alpha = f64::NAN, PlannerOption::Alpha),
            (|o| o.beta = -0.5, PlannerOption::Beta),
            (|o| o.beta = f64::INFINITY, PlannerOption::Beta),
            (|o| o.depth = 0, PlannerOption::Depth),
            (|o| o.beam = 0, PlannerOption::Beam),
            (|o| o.refit_every = 0, PlannerOption::RefitEvery),
            (|o| o.segment_cap = Some(0), PlannerOption::SegmentCap),
            (|o| o.exec_timeout = 0.0, PlannerOption::ExecTimeout),
            (|o| o.exec_timeout = f64::NAN, PlannerOption::ExecTimeout),
            (|o| o.exec_timeout = 1e9, PlannerOption::ExecTimeout),
        ];
        for (spoil, option) in cases {
            let mut o = PlannerOpts::default();
            spoil(&mut o);
            assert_eq!(o.check().unwrap_err().option, option);
        }
        let e = PlannerOpts {
            depth: 0,
            ..PlannerOpts::default()
        };
        assert_eq!(
            e.check().unwrap_err().to_string(),
            "depth must be at least 1, got 0"
        );
    }
}

#[cfg(test)]
mod note_tests {
    use super::*;
    use crate::path::Mission;

    #[test]
    fn a_failed_fit_and_no_finite_score_fall_back_with_their_notes() {
        let (field, cfg) = small_mission();
        let mut m = Mission::new(field, cfg).unwrap();
        m.tell(Cell::new(5, 5)).unwrap();
        let mut rng = crate::rng::stream(1, "notes", 0);
        let bad = GpConfig {
            noise_floor: 0.0,
            ..GpConfig::planner()
        };
        let d = fit_or_fallback(&m.view(), &bad, &mut rng).unwrap_err();
        let error = bad.check().unwrap_err().to_string();
        match &d.note {
            Some(StepNote::FitFailed { error: said }) => assert_eq!(*said, error),
            other => panic!("{other:?}"),
        }
        assert!(d.fit.is_none());
        let gp = fit_or_fallback(&m.view(), &GpConfig::planner(), &mut rng).unwrap();
        let d = best_scored([(Cell::new(0, 0), f64::NAN)], &gp, &m.view(), &mut rng);
        assert!(matches!(d.note, Some(StepNote::NoFiniteCandidate)), "{d:?}");
        assert_eq!(d.fit.as_ref(), Some(gp.report()));
    }
}

#[cfg(test)]
mod refit_tests {
    use super::*;

    /// `P` with its kept posterior factor dropped before every waypoint.
    struct Fresh<P>(P, fn(&mut P) -> &mut Refit);

    impl<P: Planner> Planner for Fresh<P> {
        fn name(&self) -> &str {
            self.0.name()
        }
        fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
            (self.1)(&mut self.0).forget_factor();
            self.0.next_waypoint(view, rng)
        }
    }

    fn mission(planner: &mut dyn Planner) -> crate::record::RunRecord {
        let (field, cfg) = small_mission();
        crate::simulate::run_planner(&field, 1, planner, cfg, 3).unwrap()
    }

    #[test]
    fn refit_every_3_optimises_every_third_fit_and_holds_its_hyperparameters_between() {
        let mut p = Mi::default();
        p.refit = Refit::every(3);
        let run = mission(&mut p);
        let fits: Vec<&FitReport> = run.steps.iter().filter_map(|s| s.fit.as_ref()).collect();
        assert!(fits.len() >= 7, "{}", fits.len());
        let mut held_from = None;
        for (i, f) in fits.iter().enumerate() {
            let held = f.notes.iter().find_map(|n| match n {
                FitNote::Held { after, every } => Some((*after, *every)),
                _ => None,
            });
            if i % 3 == 0 {
                assert_eq!(held, None, "fit {i} is optimised");
                assert!(f.evaluations > 0, "fit {i}");
                held_from = Some(f.hyper);
            } else {
                assert_eq!(held, Some((i % 3, 3)), "fit {i}");
                assert_eq!(f.evaluations, 0, "fit {i}");
                assert_eq!(
                    Some(f.hyper),
                    held_from,
                    "fit {i} keeps the hyperparameters"
                );
            }
        }
    }

    #[test]
    fn refit_every_1_is_the_papers_protocol() {
        let plain = mission(&mut Mi::default());
        let mut p = Mi::default();
        p.refit = Refit::every(1);
        let one = mission(&mut p);
        assert_eq!(one.waypoints, plain.waypoints);
        assert_eq!(one.samples, plain.samples);
        assert!(one.steps.iter().filter_map(|s| s.fit.as_ref()).all(|f| {
            f.evaluations > 0 && !f.notes.iter().any(|n| matches!(n, FitNote::Held { .. }))
        }));
    }

    /// The kept factor, extended by each waypoint's samples, chooses as V solved whole does,
    /// for each planner that keeps one.
    #[test]
    fn a_kept_posterior_factor_chooses_the_waypoints_a_fresh_one_does() {
        fn both<P: Planner + Clone>(p: P, refit: fn(&mut P) -> &mut Refit) {
            let mut kept = p.clone();
            *refit(&mut kept) = Refit::every(4);
            let mut fresh = Fresh(kept.clone(), refit);
            let (a, b) = (mission(&mut kept), mission(&mut fresh));
            assert_eq!(a.waypoints, b.waypoints, "{}", p.name());
            assert_eq!(a.samples, b.samples, "{}", p.name());
        }
        both(Mi::default(), |p| &mut p.refit);
        both(EntropyPlanner::new(Acquisition::Entropy), |p| &mut p.refit);
        both(Ucb::new(GpConfig::planner(), 2.0), |p| &mut p.refit);
    }
}
