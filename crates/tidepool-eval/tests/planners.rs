//! The planners past the paper keep the paper's mission rules on many fresh scenarios: every
//! mission spends the whole budget of 190 new cells within 40 waypoints, by the path rule.

use tidepool_core::Grid;
use tidepool_core::path::{Mission, MissionConfig};
use tidepool_core::scenario::{Family, MixtureOverrides, generate_scenarios, study_specs};
use tidepool_eval::batch::{BatchConfig, run_missions};
use tidepool_eval::evaluation::Truth;
use tidepool_eval::progress::Silent;

/// Runs `planner` on 50 fresh scenarios (25 per family) and checks every mission.
fn spends_the_budget_within_the_waypoint_limit_on_50_scenarios(planner: &str) {
    let specs = study_specs(25, &MixtureOverrides::default()).unwrap();
    let scenarios = generate_scenarios(&specs, 11, &Grid::paper()).unwrap();
    let truths: Vec<Truth<'_>> = scenarios.iter().map(Truth::from).collect();
    assert_eq!(truths.len(), 50);
    assert_eq!(
        truths
            .iter()
            .filter(|t| t.family == Family::Mixture)
            .count(),
        25
    );
    let cfg = BatchConfig {
        planners: vec![planner.into()],
        ..BatchConfig::paper(11)
    };
    let runs = run_missions(&truths, &cfg, &Silent).unwrap();
    assert_eq!(runs.len(), 50);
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
fn variance_rate_spends_the_budget_within_the_waypoint_limit_on_50_scenarios() {
    spends_the_budget_within_the_waypoint_limit_on_50_scenarios("variance_rate");
}

#[test]
fn lookahead_spends_the_budget_within_the_waypoint_limit_on_50_scenarios() {
    spends_the_budget_within_the_waypoint_limit_on_50_scenarios("lookahead");
}

#[test]
fn ucb_spends_the_budget_within_the_waypoint_limit_on_50_scenarios() {
    spends_the_budget_within_the_waypoint_limit_on_50_scenarios("ucb");
}

#[test]
fn mi_spends_the_budget_within_the_waypoint_limit_on_50_scenarios() {
    spends_the_budget_within_the_waypoint_limit_on_50_scenarios("mi");
}
