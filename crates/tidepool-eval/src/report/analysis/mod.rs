//! The report's numbers, from scored runs and the participant list: Table 1 with bootstrap
//! intervals, per-field spreads with each robot's percentile among the participants,
//! paired tests, the learning effect, the survey's strategies and the over-time boxes.
//! Every row states its n and serialises flat, for CSV and JSON alike.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};
use tidepool_core::record::{ParticipantRecord, RunKind};
use tidepool_core::scenario::Family;

use crate::evaluation::RunScores;

/// How intervals are computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StatsConfig {
    /// Bootstrap resamples per interval.
    pub resamples: usize,
    /// Interval level (0.95).
    pub level: f64,
    /// Seed of the bootstrap streams.
    pub seed: u64,
}

impl Default for StatsConfig {
    fn default() -> Self {
        StatsConfig {
            resamples: 10_000,
            level: 0.95,
            seed: 1,
        }
    }
}

/// The reconstructions the report shows, in order, with their names.
pub const RECONSTRUCTIONS: [(&str, &str); 3] = [
    ("v4_deg", "V4 (degrees, as the paper)"),
    ("gp", "GP"),
    ("v4_m", "V4 (metres)"),
];

/// Who made a run, as the report groups them.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Group {
    /// People (all participants pooled).
    Human,
    /// Scripted agents following one strategy (never counted as people).
    Agent(String),
    /// A robot planner.
    Robot(String),
}

impl Group {
    /// The label in tables: `human`, `agent:<strategy>` (without the `agent_` prefix of the
    /// planner name), or the planner name.
    pub fn label(&self) -> String {
        match self {
            Group::Human => "human".into(),
            Group::Agent(s) => format!("agent:{}", s.strip_prefix("agent_").unwrap_or(s)),
            Group::Robot(p) => p.clone(),
        }
    }

    /// People first, then agents by strategy, then robots in the paper's table order.
    fn rank(&self) -> (usize, crate::table::MethodKey) {
        match self {
            Group::Human => (0, (0, String::new())),
            Group::Agent(s) => (1, (0, s.clone())),
            Group::Robot(p) => (2, crate::table::method_rank(p)),
        }
    }
}

/// The participants' group label for per-field comparisons: `human`, or `agents` when the
/// study has no people yet (a rehearsal), so that agents are never shown as humans.
pub fn population_label(kind: RunKind) -> &'static str {
    match kind {
        RunKind::Agent => "agents (scripted)",
        _ => "humans",
    }
}

/// Scored runs with their groups, and the participants.
#[derive(Debug, Clone)]
pub struct Scored {
    /// Every run's scores.
    pub runs: Vec<RunScores>,
    /// Each run's group, by index.
    pub groups: Vec<Group>,
    /// Groups in table order.
    pub order: Vec<Group>,
    /// The participants (people and agents).
    pub participants: Vec<ParticipantRecord>,
    /// `Human` when the study has people, else `Agent` (agents stand in for them).
    pub population: RunKind,
}

impl Scored {
    /// Groups `runs`: agents by the strategy in their participant record.
    pub fn new(runs: Vec<RunScores>, participants: Vec<ParticipantRecord>) -> Scored {
        let strategy: HashMap<&str, &str> = participants
            .iter()
            .filter_map(|p| p.strategy.as_deref().map(|s| (p.code.as_str(), s)))
            .collect();
        let groups: Vec<Group> = runs
            .iter()
            .map(|r| match r.kind {
                RunKind::Human => Group::Human,
                RunKind::Agent => Group::Agent(
                    strategy
                        .get(r.who.as_str())
                        .map_or_else(|| r.who.clone(), |s| s.to_string()),
                ),
                RunKind::Robot => Group::Robot(r.who.clone()),
            })
            .collect();
        let mut order: Vec<Group> = groups.clone();
        order.sort_by_key(Group::rank);
        order.dedup();
        let population = if runs.iter().any(|r| r.kind == RunKind::Human) {
            RunKind::Human
        } else {
            RunKind::Agent
        };
        Scored {
            runs,
            groups,
            order,
            participants,
            population,
        }
    }

    /// Style index of a group: its place in the table order (same colour in every figure).
    pub fn style(&self, g: &Group) -> usize {
        self.order.iter().position(|o| o == g).unwrap_or(0)
    }

    /// Indices of the participant runs (humans, or agents when there are no humans).
    pub fn population_runs(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.runs.len()).filter(|&i| self.runs[i].kind == self.population)
    }

    /// The robots' groups, in table order.
    pub fn robots(&self) -> Vec<&Group> {
        self.order
            .iter()
            .filter(|g| matches!(g, Group::Robot(_)))
            .collect()
    }

    /// Field ids with runs, ascending, with their families.
    pub fn fields(&self) -> Vec<(usize, Family)> {
        let mut f: BTreeMap<usize, Family> = BTreeMap::new();
        for r in &self.runs {
            f.insert(r.scenario, r.family);
        }
        f.into_iter().collect()
    }
}

/// The true RMSE of run `r` under reconstruction `key`, if scored.
pub fn rmse_of(r: &RunScores, key: &str) -> Option<f64> {
    r.scores.iter().find(|s| s.key() == key).map(|s| s.rmse)
}

pub(super) fn paper_unit_of(r: &RunScores, key: &str) -> Option<f64> {
    r.scores
        .iter()
        .find(|s| s.key() == key)
        .map(|s| s.paper_unit)
}

pub(super) fn family_name(f: Family) -> String {
    f.to_string()
}

pub(super) fn in_family(f: Family, subset: &str) -> bool {
    subset == "all" || family_name(f) == subset
}

/// The subsets every table is split by: all fields, then each family.
pub const SUBSETS: [&str; 3] = ["all", "GP", "GMM"];

mod learning;
mod summary;
mod tables;
#[cfg(test)]
mod tests;

pub use learning::{LearningPoint, LearningRow, learning, learning_points, orders_vary};
pub use summary::{OverTimeBox, StrategyRow, best_participant, best_robot, over_time, strategies};
pub use tables::{FieldRow, MeanRow, PairedRow, paired_tests, per_field, table1};
