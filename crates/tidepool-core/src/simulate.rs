//! Driving a planner through a Mission to the end: the robot half of the study, and the
//! virtual participants (scripted agents) that rehearse the human half. One loop for both.

use std::time::Instant;

use crate::path::{Mission, MissionConfig};
use crate::planner::Planner;
use crate::record::{RunKind, RunRecord, StepRecord};
use crate::rng::{self, Rng};
use crate::{Field, Result};

/// Who made a run, as its record names them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunIdentity {
    /// Planner name or participant code (the record's `who`).
    pub who: String,
    /// Robot, human or agent.
    pub kind: RunKind,
    /// The master seed the run's stream was derived from.
    pub seed: u64,
}

/// Runs `planner` over `truth` until the mission is done, drawing every random choice
/// from `rng`, and records every step: the one mission loop of robots and agents.
pub fn run_mission(
    truth: &Field,
    scenario: usize,
    planner: &mut dyn Planner,
    config: MissionConfig,
    rng: &mut Rng,
    id: RunIdentity,
) -> Result<RunRecord> {
    let mut mission = Mission::new(truth.clone(), config)?;
    let mut steps = Vec::new();
    while !mission.is_done() {
        let t0 = Instant::now();
        let decision = planner.next_waypoint(&mission.view(), rng)?;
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
        who: id.who,
        kind: id.kind,
        seed: id.seed,
        start: mission.start(),
        waypoints: mission.waypoints().to_vec(),
        samples: mission.samples().to_vec(),
        steps,
    })
}

/// Runs `planner` over `truth` until the mission is done. The planner's stream is
/// `rng::stream(seed, "mission", scenario)`: a run is repeatable on its own, and every
/// planner's random first waypoint on a scenario is the same cell (paired comparisons).
pub fn run_planner(
    truth: &Field,
    scenario: usize,
    planner: &mut dyn Planner,
    config: MissionConfig,
    seed: u64,
) -> Result<RunRecord> {
    let mut r: Rng = rng::stream(seed, "mission", scenario as u64);
    let id = RunIdentity {
        who: planner.name().to_string(),
        kind: RunKind::Robot,
        seed,
    };
    run_mission(truth, scenario, planner, config, &mut r, id)
}

/// The stream of virtual participant `participant` (0-based) on `scenario` under master
/// `seed`: any single agent run is repeatable on its own, whatever else was run.
pub fn agent_stream(seed: u64, participant: usize, scenario: usize) -> Rng {
    let own = rng::derive_seed(seed, "agent", participant as u64);
    rng::stream(own, "agent-mission", scenario as u64)
}

/// Runs virtual participant `participant` (0-based, code `code`) with the agent `planner`
/// over `truth` on its own stream ([`agent_stream`]). The record has kind `Agent`, who =
/// `code` and seed = `seed`; decision times are recorded as 0 (a computer's microseconds
/// are no person's think time), so an agent study is repeatable byte for byte.
pub fn run_agent(
    truth: &Field,
    scenario: usize,
    planner: &mut dyn Planner,
    config: MissionConfig,
    code: &str,
    participant: usize,
    seed: u64,
) -> Result<RunRecord> {
    let mut r = agent_stream(seed, participant, scenario);
    let id = RunIdentity {
        who: code.to_string(),
        kind: RunKind::Agent,
        seed,
    };
    let mut run = run_mission(truth, scenario, planner, config, &mut r, id)?;
    for s in &mut run.steps {
        s.seconds = 0.0;
    }
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Grid;
    use crate::planner::{PlannerOpts, by_name};

    fn smooth() -> Field {
        let g = Grid::paper();
        let v = g
            .cells()
            .map(|c| {
                let [x, y] = g.xy_m(c);
                10.0 + 5.0 * (x / 60.0).sin() * (y / 45.0).cos()
            })
            .collect();
        Field::new(g, v).unwrap()
    }

    #[test]
    fn gp_planner_mission_follows_the_paper_rules() {
        let truth = smooth();
        let opts = PlannerOpts::default();
        let mut p = by_name("entropy", &opts).unwrap();
        let run = run_planner(&truth, 3, p.as_mut(), MissionConfig::default(), 9).unwrap();
        assert_eq!(run.samples.len(), 190);
        assert!(run.steps.len() <= 40);
        assert_eq!(run.start, truth.grid().top_left());
        assert_eq!(run.samples[0].cell, run.start);
        // First waypoint: no data, so random and no fit; every later one from a fit.
        assert!(run.steps[0].fit.is_none());
        assert!(
            run.steps[1..]
                .iter()
                .all(|s| s.fit.as_ref().is_some_and(|f| f.evaluations > 0))
        );
        let last = run.steps.last().unwrap();
        assert_eq!(last.samples_after, 190);
        let total: usize = run.steps.iter().map(|s| s.revealed).sum();
        assert_eq!(total, 190);
        for s in &run.samples {
            assert_eq!(s.value, truth.at(s.cell));
        }
        // Paired first waypoint across planners, and a repeatable run.
        let mut r = by_name("random", &opts).unwrap();
        let rr = run_planner(&truth, 3, r.as_mut(), MissionConfig::default(), 9).unwrap();
        assert_eq!(rr.waypoints[0], run.waypoints[0]);
        let mut p2 = by_name("entropy", &opts).unwrap();
        let again = run_planner(&truth, 3, p2.as_mut(), MissionConfig::default(), 9).unwrap();
        assert_eq!(again.waypoints, run.waypoints);
        let other = run_planner(
            &truth,
            4,
            by_name("random", &opts).unwrap().as_mut(),
            MissionConfig::default(),
            9,
        )
        .unwrap();
        assert_ne!(other.waypoints, rr.waypoints);
    }

    #[test]
    fn waypoint_limit_caps_missions() {
        let truth = smooth();
        let cfg = MissionConfig {
            max_waypoints: 3,
            ..MissionConfig::default()
        };
        let mut p = by_name("entropy_mean", &PlannerOpts::default()).unwrap();
        let run = run_planner(&truth, 1, p.as_mut(), cfg, 1).unwrap();
        assert_eq!(run.waypoints.len(), 3);
    }

    /// Caught: on seed 18's mixture field 12 the first samples were all background, the
    /// fitted length scale was 13 km, every predictive variance fell below 1/(2 pi e) so
    /// every entropy was negative, and H/max(H) flipped: entropy+mean spent 39 of its 40
    /// waypoints between two sampled cells (7 samples in all).
    #[test]
    fn entropy_mean_keeps_exploring_when_every_entropy_is_negative_seed18_field12() {
        let s = &crate::scenario::paper_scenarios(18, &Grid::paper()).unwrap()[11];
        let mut p = by_name("entropy_mean", &PlannerOpts::default()).unwrap();
        let run = run_planner(&s.field, 12, p.as_mut(), MissionConfig::default(), 18).unwrap();
        assert!(
            run.steps.iter().all(|st| st.revealed > 0),
            "{:?}",
            run.waypoints
        );
        assert_eq!(run.samples.len(), 190);
    }
}
