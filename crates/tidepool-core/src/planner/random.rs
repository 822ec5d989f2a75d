//! The random planner: every waypoint a uniformly random cell (the paper's baseline).

use super::{Decision, Planner, random_cell};
use crate::Result;
use crate::path::MissionView;
use crate::rng::Rng;

/// Picks every waypoint uniformly at random among the cells other than the current one.
#[derive(Debug, Clone, Copy, Default)]
pub struct RandomPlanner;

impl Planner for RandomPlanner {
    fn name(&self) -> &str {
        "random"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        Ok(Decision::plain(random_cell(view, rng)))
    }
}
