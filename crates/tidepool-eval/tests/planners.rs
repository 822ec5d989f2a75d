//! The planners past the paper keep the paper's mission rules on fresh scenarios of both
//! families: every mission spends the whole budget of 190 new cells within 40 waypoints, by
//! the path rule. Four scenarios per family prove the rule; runs over hundreds of scenarios
//! are `reproduce --scenarios N` (docs/results/).

use tidepool_core::Grid;
use tidepool_core::path::{Mission, MissionConfig};
use tidepool_core::planner::PlannerKind;
use tidepool_core::scenario::{Family, MixtureOverrides, generate_scenarios, study_specs};
use tidepool_eval::batch::{BatchConfig, run_missions};
use tidepool_eval::evaluation::Truth;
use tidepool_eval::progress::Silent;

/// Fresh scenarios per family.
const PER_FAMILY: usize = 4;

/// Runs `planner` on 8 fresh scenarios (4 per family) and checks every mission.
fn spends_the_budget_within_the_waypoint_limit(planner: PlannerKind) {
    let specs = study_specs(PER_FAMILY, &MixtureOverrides::default()).unwrap();
    let scenarios = generate_scenarios(&specs, 11, &Grid::paper()).unwrap();
    let truths: Vec<Truth<'_>> = scenarios.iter().map(Truth::from).collect();
    assert_eq!(truths.len(), 2 * PER_FAMILY);
    assert_eq!(
        truths
            .iter()
            .filter(|t| t.family == Family::Mixture)
            .count(),
        PER_FAMILY
    );
    let cfg = BatchConfig {
        planners: vec![planner.into()],
        ..BatchConfig::paper(11)
    };
    let runs = run_missions(&truths, &cfg, &Silent).unwrap();
    assert_eq!(runs.len(), 2 * PER_FAMILY);
    let rules = MissionConfig::default();
    for run in &runs {
        assert_eq!(run.samples.len(), rules.budget, "scenario {}", run.scenario);
        assert!(run.waypoints.len() <= rules.max_waypoints);
        // Replaying the waypoints through the mission reveals exactly the recorded samples.
        let truth = truths.iter().find(|t| t.id == run.scenario).unwrap();
        let mut m = Mission::new(truth.field.clone(), rules).unwrap();
        for w in &run.waypoints {
            m.tell(*w).unwrap();
        }
        assert_eq!(
            m.samples(),
            run.samples.as_slice(),
            "scenario {}",
            run.scenario
        );
    }
}

#[test]
fn variance_rate_spends_the_budget_within_the_waypoint_limit_on_both_families() {
    spends_the_budget_within_the_waypoint_limit(PlannerKind::VarianceRate);
}

#[test]
fn lookahead_spends_the_budget_within_the_waypoint_limit_on_both_families() {
    spends_the_budget_within_the_waypoint_limit(PlannerKind::Lookahead);
}

#[test]
fn ucb_spends_the_budget_within_the_waypoint_limit_on_both_families() {
    spends_the_budget_within_the_waypoint_limit(PlannerKind::Ucb);
}

#[test]
fn mi_spends_the_budget_within_the_waypoint_limit_on_both_families() {
    spends_the_budget_within_the_waypoint_limit(PlannerKind::Mi);
}
