//! Running every planner on every scenario, in parallel over missions. Each mission has
//! its own seeded stream, so results are identical at any thread count.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tidepool_core::Result;
use tidepool_core::path::MissionConfig;
use tidepool_core::planner::{PlannerKind, PlannerOpts, Robot};
use tidepool_core::record::RunRecord;
use tidepool_core::simulate::run_robot;

/// Every robot's planner, those from outside (`exec:`, `py:`) too: what batches and sweeps
/// give [`run_robot`].
pub use tidepool_external::build_planner;

use crate::evaluation::Truth;
use crate::progress::Observer;

/// What a batch of robot missions runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchConfig {
    /// Master seed of the missions' random streams.
    pub seed: u64,
    /// The robots to run: planners, or the unreachable lattice reference
    /// (`tidepool_core::simulate::lattice_run`).
    pub planners: Vec<Robot>,
    /// Settings of the named planners (alpha, mean scale, GP).
    pub planner: PlannerOpts,
    /// Budget, waypoint limit and start.
    pub mission: MissionConfig,
}

impl BatchConfig {
    /// The paper's robot study plus the lawnmower baseline.
    pub fn paper(seed: u64) -> Self {
        let mut planners: Vec<Robot> = PlannerKind::PAPER.map(Robot::from).to_vec();
        planners.push(PlannerKind::Lawnmower.into());
        BatchConfig {
            seed,
            planners,
            planner: PlannerOpts::default(),
            mission: MissionConfig::default(),
        }
    }
}

/// Runs every configured planner on every scenario; records come back ordered by
/// scenario, then planner, whatever the scheduling.
pub fn run_missions(
    truths: &[Truth<'_>],
    cfg: &BatchConfig,
    progress: &dyn Observer,
) -> Result<Vec<RunRecord>> {
    let jobs: Vec<(&Truth<'_>, &Robot)> = truths
        .iter()
        .flat_map(|s| cfg.planners.iter().map(move |p| (s, p)))
        .collect();
    progress.phase("missions", jobs.len());
    jobs.par_iter()
        .map(|&(s, robot)| {
            let (opts, mission) = (&cfg.planner, cfg.mission);
            let run = run_robot(
                robot.clone(),
                opts,
                s.field,
                s.id,
                mission,
                cfg.seed,
                build_planner,
            );
            progress.tick();
            run
        })
        .collect()
}
