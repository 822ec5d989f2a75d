//! The coverage agents: a zigzag over the whole field, and the paper's best human's
//! strategy, a sparse zigzag followed by boundary following.

use super::boundaries::boundary_step;
use super::plan::{boustrophedon, sawtooth};
use super::{decide, largest_gap, reveals_something};
use crate::path::MissionView;
use crate::planner::{Decision, Planner};
use crate::rng::Rng;
use crate::{Cell, Result};

/// A pattern followed click by click; skips clicks that would reveal nothing.
#[derive(Debug, Clone, Default)]
struct Pattern {
    clicks: Vec<Cell>,
    next: usize,
}

impl Pattern {
    /// The next click of the pattern that reveals something, if any is left.
    fn next(&mut self, view: &MissionView<'_>) -> Option<Cell> {
        while let Some(&c) = self.clicks.get(self.next) {
            self.next += 1;
            if reveals_something(view, c) {
                return Some(c);
            }
        }
        None
    }
}

/// The whole budget of a mission (revealed so far plus what is left).
fn total_budget(view: &MissionView<'_>) -> usize {
    view.budget_left + view.samples.len()
}

/// `agent_coverage`: a boustrophedon over the whole field. Lanes east-west or north-south
/// (a coin flip), as many as the budget can pay for, spaced evenly with a random offset of
/// the first lane; clicks at the lane ends and 1-3 along each lane. With budget left after
/// the pattern, it clicks into the largest unexplored region.
#[derive(Debug, Clone, Default)]
pub struct CoverageAgent {
    pattern: Pattern,
}

impl Planner for CoverageAgent {
    fn name(&self) -> &str {
        "agent_coverage"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        if view.waypoints.is_empty() {
            self.pattern = Pattern {
                clicks: boustrophedon(view.grid, view.position, total_budget(view), rng),
                next: 0,
            };
        }
        let wanted = self
            .pattern
            .next(view)
            .unwrap_or_else(|| largest_gap(view, rng));
        Ok(decide(view, Some(wanted), rng))
    }
}

/// `agent_coverage_boundaries`, the paper's best human: a sparse sawtooth zigzag from edge
/// to edge over the whole field with about half the budget, then the boundary rule of
/// [`BoundaryAgent`](super::BoundaryAgent) with the rest, on the crossings the zigzag found.
#[derive(Debug, Clone, Default)]
pub struct CoverageBoundaryAgent {
    pattern: Pattern,
}

impl Planner for CoverageBoundaryAgent {
    fn name(&self) -> &str {
        "agent_coverage_boundaries"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        if view.waypoints.is_empty() {
            self.pattern = Pattern {
                clicks: sawtooth(view.grid, view.position, total_budget(view) / 2, rng),
                next: 0,
            };
        }
        let wanted = self
            .pattern
            .next(view)
            .unwrap_or_else(|| boundary_step(view, rng).unwrap_or_else(|| largest_gap(view, rng)));
        Ok(decide(view, Some(wanted), rng))
    }
}
