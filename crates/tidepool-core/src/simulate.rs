//! Driving a planner through a Mission to the end: the robot half of the study.

use std::time::Instant;

use crate::path::{Mission, MissionConfig};
use crate::planner::Planner;
use crate::record::{RunKind, RunRecord, StepRecord};
use crate::rng::{self, Rng};
use crate::{Field, Result};

/// Runs `planner` over `truth` until the mission is done; the planner's stream is
/// `rng::stream(seed, "mission", scenario)` so a run is repeatable on its own.
pub fn run_planner(
    truth: &Field,
    scenario: usize,
    planner: &mut dyn Planner,
    config: MissionConfig,
    seed: u64,
) -> Result<RunRecord> {
    let mut r: Rng = rng::stream(seed, planner.name(), scenario as u64);
    let mut mission = Mission::new(truth.clone(), config)?;
    let mut steps = Vec::new();
    while !mission.is_done() {
        let t0 = Instant::now();
        let decision = planner.next_waypoint(&mission.view(), &mut r)?;
        let seconds = t0.elapsed().as_secs_f64();
        let reveal = mission.tell(decision.waypoint)?;
        steps.push(StepRecord {
            waypoint: decision.waypoint,
            revealed: reveal.samples.len(),
            samples_after: mission.samples().len(),
            truncated: reveal.truncated,
            fit: decision.fit,
            note: decision.note,
            seconds,
        });
    }
    Ok(RunRecord {
        scenario,
        who: planner.name().to_string(),
        kind: RunKind::Robot,
        seed,
        start: mission.start(),
        waypoints: mission.waypoints().to_vec(),
        samples: mission.samples().to_vec(),
        steps,
    })
}
