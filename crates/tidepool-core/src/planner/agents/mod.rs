//! Virtual participants: scripted agents for the strategies the paper's participants
//! reported (coverage, find maxima, find boundaries, and coverage then boundaries, the
//! best human's). Each is a [`Planner`](super::Planner) through the same Mission as people
//! and robots, sees only the [`MissionView`] (never the truth), clicks many short segments
//! as people do, and takes every random choice from the stream it is given. None fits a
//! model: a whole 12-scenario session takes milliseconds.
//!
//! Every waypoint an agent returns reveals at least one new cell (a rule with no such move
//! falls back to a random unrevealed cell), so with budget left a mission ends after at most
//! `budget` waypoints, well inside the study's cap of 1000.

mod boundaries;
mod coverage;
mod maxima;
mod plan;

pub use boundaries::BoundaryAgent;
pub use coverage::{CoverageAgent, CoverageBoundaryAgent};
pub use maxima::MaximaAgent;
pub use plan::{boustrophedon, sawtooth};

use rand::Rng as _;

use super::{Decision, PlannerKind, StepNote, random_cell};
use crate::path::MissionView;
use crate::rng::Rng;
use crate::{Cell, Grid};

/// The mission rules of the human study, which agents play under.
pub use crate::path::HUMAN_RULES;

/// What a virtual participant says about itself: its planner, a short form for
/// participant codes, the survey boxes its strategy corresponds to and a one-line answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AgentInfo {
    /// The planner (its name `agent_coverage`, ... is stable in records and tables).
    pub kind: PlannerKind,
    /// The name without the `agent_` prefix (`coverage`, ...).
    pub short: &'static str,
    /// The survey's strategy boxes it would tick (`coverage`, `maxima`, `boundaries`).
    pub survey: &'static [&'static str],
    /// Its one-line answer to "What was your strategy?".
    pub description: &'static str,
}

/// The four strategies in the order of [`PlannerKind::AGENTS`].
pub const AGENTS: [AgentInfo; 4] = [
    AgentInfo {
        kind: PlannerKind::AgentCoverage,
        short: "coverage",
        survey: &["coverage"],
        description: "A zigzag over the whole field, lanes spaced so that the budget covers it.",
    },
    AgentInfo {
        kind: PlannerKind::AgentMaxima,
        short: "maxima",
        survey: &["maxima"],
        description: "Climbed towards the highest values seen; jumped to unexplored areas at a peak.",
    },
    AgentInfo {
        kind: PlannerKind::AgentBoundaries,
        short: "boundaries",
        survey: &["boundaries"],
        description: "Followed the edges between high and low values; explored when none was known.",
    },
    AgentInfo {
        kind: PlannerKind::AgentCoverageBoundaries,
        short: "coverage_boundaries",
        survey: &["coverage", "boundaries"],
        description: "A sparse zigzag with half the budget, then followed the edges it had crossed.",
    },
];

/// The agent of planner name `name` or short name `short` (`agent_maxima` or `maxima`).
pub fn agent_info(name: &str) -> Option<&'static AgentInfo> {
    AGENTS
        .iter()
        .find(|a| a.kind.name() == name || a.short == name)
}

impl AgentInfo {
    /// The planner name (`agent_coverage`, ...).
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }
}

/// True when `cell` has not been revealed yet.
fn unrevealed(view: &MissionView<'_>, cell: Cell) -> bool {
    !view.revealed[view.grid.index(cell)]
}

/// True when travelling from the current position to `to` (round land when it must)
/// reveals at least one new cell.
fn reveals_something(view: &MissionView<'_>, to: Cell) -> bool {
    view.route(to)
        .is_some_and(|path| path.into_iter().any(|c| unrevealed(view, c)))
}

/// Squared distance between two cells, in cells.
fn dist2(a: Cell, b: Cell) -> i64 {
    let dc = a.col as i64 - b.col as i64;
    let dr = a.row as i64 - b.row as i64;
    dc * dc + dr * dr
}

/// The vector from `a` to `b`, in cells.
fn delta(a: Cell, b: Cell) -> [f64; 2] {
    [b.col as f64 - a.col as f64, b.row as f64 - a.row as f64]
}

/// The cell nearest to the point (`col`, `row`), clamped onto the grid.
fn clamp_cell(grid: &Grid, col: f64, row: f64) -> Cell {
    let c = col.round().clamp(0.0, (grid.cols() - 1) as f64) as usize;
    let r = row.round().clamp(0.0, (grid.rows() - 1) as f64) as usize;
    Cell::new(c, r)
}

/// The unit vector of `v`, or `None` for a (nearly) zero vector.
fn unit(v: [f64; 2]) -> Option<[f64; 2]> {
    let n = v[0].hypot(v[1]);
    (n > 1e-9).then(|| [v[0] / n, v[1] / n])
}

/// The direction of the last segment travelled (previous waypoint or start to position).
fn travel_direction(view: &MissionView<'_>) -> Option<[f64; 2]> {
    let n = view.waypoints.len();
    let from = match n {
        0 => return None,
        1 => view.start,
        _ => view.waypoints[n - 2],
    };
    unit(delta(from, view.position))
}

/// The typical change between neighbouring samples (the median over consecutive samples
/// that are 8-neighbours): the noise scale a person reads off the colours, or `None`
/// before any two neighbours were seen.
fn roughness(view: &MissionView<'_>) -> Option<f64> {
    let mut steps: Vec<f64> = view
        .samples
        .windows(2)
        .filter(|w| dist2(w[0].cell, w[1].cell) <= 2)
        .map(|w| (w[1].value - w[0].value).abs())
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    Some(steps[steps.len() / 2])
}

/// A uniformly random unrevealed cell other than the current position; any other cell
/// when none is left.
fn random_unrevealed(view: &MissionView<'_>, rng: &mut Rng) -> Cell {
    let open: Vec<Cell> = view
        .grid
        .cells()
        .filter(|&c| c != view.position && unrevealed(view, c) && view.can_visit(c))
        .collect();
    if open.is_empty() {
        return random_cell(view, rng);
    }
    open[rng.random_range(0..open.len())]
}

/// The middle of the largest unexplored region: a cell drawn at random among those whose
/// distance to the nearest revealed cell (the position, before any) is at least 90% of the
/// largest such distance.
fn largest_gap(view: &MissionView<'_>, rng: &mut Rng) -> Cell {
    let seen: Vec<Cell> = if view.samples.is_empty() {
        vec![view.position]
    } else {
        view.samples.iter().map(|s| s.cell).collect()
    };
    let gaps: Vec<(Cell, i64)> = view
        .grid
        .cells()
        .map(|c| (c, seen.iter().map(|&s| dist2(c, s)).min().unwrap_or(0)))
        .collect();
    let max = gaps.iter().map(|g| g.1).max().unwrap_or(0);
    if max == 0 {
        return random_unrevealed(view, rng);
    }
    // d >= 0.9 max  <=>  d^2 >= 0.81 max^2.
    let near: Vec<Cell> = gaps
        .iter()
        .filter(|g| 100 * g.1 >= 81 * max)
        .map(|g| g.0)
        .collect();
    near[rng.random_range(0..near.len())]
}

/// The decision for `wanted`, or a random unrevealed cell (with a note) when travelling to
/// `wanted` would reveal nothing: the guard that keeps every agent's mission finite. A
/// person who wants a cell on land, or on water cut off by land, clicks the nearest water
/// they can reach instead.
fn decide(view: &MissionView<'_>, wanted: Option<Cell>, rng: &mut Rng) -> Decision {
    let wanted = match view.chart.land() {
        Some(_) => wanted.and_then(|w| view.chart.nearest_visitable(w)),
        None => wanted,
    };
    match wanted {
        Some(w) if reveals_something(view, w) => Decision::plain(w),
        _ => {
            let mut d = Decision::plain(random_unrevealed(view, rng));
            d.note = Some(StepNote::NoMove);
            d
        }
    }
}

#[cfg(test)]
mod tests;
