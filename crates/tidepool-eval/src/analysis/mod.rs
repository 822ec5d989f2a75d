//! The one analysis of scored runs, shared by `reproduce`, `evaluate` and `report`: runs
//! grouped by who made them ([`Group`]), Table 1 (bootstrap intervals optional), per-field
//! spreads with each robot's percentile among the participants, paired tests, the learning
//! effect, the survey's strategies, the over-time boxes and per-seed means. Every row states
//! its n and serialises flat, for CSV and JSON alike.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};
use tidepool_core::planner::{PlannerKind, Robot};
use tidepool_core::record::{ParticipantRecord, RunKind};
use tidepool_core::scenario::Family;

use crate::evaluation::{Reconstruction, RunScores};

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

/// The paper's Table 1 in its own unit, sqrt(SSE)/N: (reconstruction, group label, value).
pub const PAPER_TABLE1: [(Reconstruction, &str, f64); 8] = [
    (Reconstruction::Gp, "human", 0.048),
    (Reconstruction::Gp, "entropy", 0.029),
    (Reconstruction::Gp, "entropy_mean", 0.037),
    (Reconstruction::Gp, "random", 0.056),
    (Reconstruction::V4Deg, "human", 0.064),
    (Reconstruction::V4Deg, "entropy", 0.042),
    (Reconstruction::V4Deg, "entropy_mean", 0.048),
    (Reconstruction::V4Deg, "random", 0.083),
];

/// The paper's Table 1 value for a reconstruction and group, if it has one.
pub fn paper_value(reconstruction: Reconstruction, group: &Group) -> Option<f64> {
    let label = group.label();
    PAPER_TABLE1
        .iter()
        .find(|(r, m, _)| *r == reconstruction && *m == label)
        .map(|t| t.2)
}

/// The fields a table row averages over: all of them, or one family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Subset {
    /// Every field.
    #[serde(rename = "all")]
    All,
    /// The GP-draw fields.
    #[serde(rename = "GP")]
    Gp,
    /// The Gaussian-mixture fields.
    #[serde(rename = "GMM")]
    Gmm,
    /// Fields of one's own (imported).
    #[serde(rename = "field")]
    Field,
}

impl Subset {
    /// All fields, then each family: the columns of every table (a family's column only
    /// where it has fields).
    pub const ALL: [Subset; 4] = [Subset::All, Subset::Gp, Subset::Gmm, Subset::Field];

    /// The subset of one family's fields.
    pub fn of(family: Family) -> Subset {
        match family {
            Family::Gp => Subset::Gp,
            Family::Mixture => Subset::Gmm,
            Family::Field => Subset::Field,
        }
    }

    /// Whether a field of `family` belongs to the subset.
    pub fn contains(self, family: Family) -> bool {
        self == Subset::All || self == Subset::of(family)
    }

    /// The name in tables: `all`, `GP`, `GMM`, `field`.
    pub fn name(self) -> &'static str {
        match self {
            Subset::All => "all",
            Subset::Gp => "GP",
            Subset::Gmm => "GMM",
            Subset::Field => "field",
        }
    }
}

impl std::fmt::Display for Subset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The paper's robots in its table order, then the lawnmower; other robots follow by name.
const TABLE_FIRST: [PlannerKind; 4] = [
    PlannerKind::Entropy,
    PlannerKind::EntropyMean,
    PlannerKind::Random,
    PlannerKind::Lawnmower,
];

/// Who made a run, as the report groups them.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Group {
    /// People (all participants pooled).
    Human,
    /// Scripted agents following one strategy (never counted as people).
    Agent(String),
    /// A robot, by the name in its runs: a [`Robot`]'s name, or a sweep variant's.
    Robot(String),
    /// The participants (people, or agents standing in) in one part of the study: a
    /// condition, or the answer to a grouping question (see [`Scored::split`]).
    Part(RunKind, String),
}

impl Group {
    /// The label in tables: `human`, `agent:<strategy>` (without the `agent_` prefix of the
    /// planner name), the planner name, or `human [<part>]` / `agents [<part>]`.
    pub fn label(&self) -> String {
        match self {
            Group::Human => "human".into(),
            Group::Agent(s) => format!("agent:{}", s.strip_prefix("agent_").unwrap_or(s)),
            Group::Robot(p) => p.clone(),
            Group::Part(k, name) => format!("{} [{name}]", part_prefix(*k)),
        }
    }

    /// People first, then agents by strategy, then robots in the paper's table order.
    fn rank(&self) -> (usize, usize, String) {
        match self {
            Group::Human => (0, 0, String::new()),
            Group::Agent(s) => (1, 0, s.clone()),
            Group::Part(k, name) => (usize::from(*k != RunKind::Human), 1, name.clone()),
            Group::Robot(p) => (
                2,
                TABLE_FIRST
                    .iter()
                    .position(|k| k.name() == p)
                    .unwrap_or(TABLE_FIRST.len()),
                p.clone(),
            ),
        }
    }
}

impl From<Robot> for Group {
    fn from(r: Robot) -> Group {
        Group::Robot(r.name().to_string())
    }
}

impl From<PlannerKind> for Group {
    fn from(k: PlannerKind) -> Group {
        Robot::Planner(k).into()
    }
}

fn part_prefix(kind: RunKind) -> &'static str {
    match kind {
        RunKind::Human => "human",
        _ => "agents",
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
    /// Groups `runs`: agents by the strategy in their participant record (by their code
    /// when they have none).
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

    /// The same runs with the participant runs regrouped by `part` (their condition, say):
    /// each becomes [`Group::Part`] of its name, so every table and figure that goes by
    /// group shows the parts side by side with the robots.
    pub fn split(&self, part: impl Fn(&RunScores) -> String) -> Scored {
        let groups: Vec<Group> = self
            .runs
            .iter()
            .zip(&self.groups)
            .map(|(r, g)| {
                if r.kind == self.population {
                    Group::Part(self.population, part(r))
                } else {
                    g.clone()
                }
            })
            .collect();
        let mut order = groups.clone();
        order.sort_by_key(Group::rank);
        order.dedup();
        Scored {
            runs: self.runs.clone(),
            groups,
            order,
            participants: self.participants.clone(),
            population: self.population,
        }
    }

    /// The parts of a [`Scored::split`] study in table order, each with its name (none
    /// when the study is not split).
    pub fn parts(&self) -> impl Iterator<Item = (&Group, &str)> {
        self.order.iter().filter_map(|g| match g {
            Group::Part(_, name) => Some((g, name.as_str())),
            _ => None,
        })
    }

    /// The participant populations compared with the robots, each with its runs: the parts
    /// of a [`Scored::split`] study, else all participant runs under one label.
    pub fn populations(&self) -> Vec<(String, Vec<usize>)> {
        let parts: Vec<(String, Vec<usize>)> = self
            .parts()
            .map(|(g, _)| (g.label(), self.runs_of(g).collect()))
            .collect();
        if parts.is_empty() {
            vec![(
                population_label(self.population).to_string(),
                self.population_runs().collect(),
            )]
        } else {
            parts
        }
    }

    /// Style index of a group: its place in the table order (the same colour in every
    /// figure of one study; a split study orders its parts first, so its colours shift).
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

    /// Indices of the runs of group `g`.
    pub fn runs_of<'a>(&'a self, g: &'a Group) -> impl Iterator<Item = usize> + 'a {
        (0..self.runs.len()).filter(move |&i| &self.groups[i] == g)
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

/// The true RMSE of run `r` under reconstruction `rec`, if scored.
pub fn rmse_of(r: &RunScores, rec: Reconstruction) -> Option<f64> {
    r.scores
        .iter()
        .find(|s| s.reconstruction == rec)
        .map(|s| s.rmse)
}

pub(super) fn paper_unit_of(r: &RunScores, rec: Reconstruction) -> Option<f64> {
    r.scores
        .iter()
        .find(|s| s.reconstruction == rec)
        .map(|s| s.paper_unit)
}

/// The reconstructions any run was scored with, in table order.
pub fn reconstructions(s: &Scored) -> Vec<Reconstruction> {
    Reconstruction::ALL
        .into_iter()
        .filter(|rec| s.runs.iter().any(|r| rmse_of(r, *rec).is_some()))
        .collect()
}

/// One run under one reconstruction: the raw numbers behind every table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Field id.
    pub scenario: usize,
    /// `GP` or `GMM`.
    pub family: Subset,
    /// Planner name or participant code.
    pub who: String,
    /// `robot`, `human` or `agent`.
    pub kind: RunKind,
    /// The group the run is averaged in.
    pub group: String,
    /// The run's seed.
    pub seed: u64,
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// Samples collected.
    pub samples: usize,
    /// The run's budget (`190 cells`, `5000 m`; empty when its record does not say).
    pub budget: String,
    /// Track length travelled, metres (empty when its record does not say).
    pub travelled_m: Option<f64>,
    /// True RMSE.
    pub rmse: f64,
    /// The paper's unit, sqrt(SSE)/N.
    pub paper_unit: f64,
}

/// Every run's score under every reconstruction, in run order.
pub fn run_rows(s: &Scored) -> Vec<RunRow> {
    s.runs
        .iter()
        .zip(&s.groups)
        .flat_map(|(r, g)| {
            r.scores.iter().map(move |sc| RunRow {
                scenario: r.scenario,
                family: Subset::of(r.family),
                who: r.who.clone(),
                kind: r.kind,
                group: g.label(),
                seed: r.seed,
                reconstruction: sc.reconstruction,
                samples: r.samples,
                budget: r.budget.clone(),
                travelled_m: r.travelled_m,
                rmse: sc.rmse,
                paper_unit: sc.paper_unit,
            })
        })
        .collect()
}

mod design;
mod learning;
mod seeds;
mod summary;
mod tables;
#[cfg(test)]
mod tests;

pub use design::{
    ACCEPTANCE_DISTANCE_BIN_M, ACCEPTANCE_SAMPLES_BIN, AcceptanceBy, AcceptanceRow, ConditionPair,
    ConditionRow, GroupRow, GroupTest, NO_ANSWER, PlannerAloneRow, acceptance, answer_of,
    by_answer, by_condition, condition_of, condition_pairs, conditions, groups, planner_alone,
};
pub use learning::{LearningPoint, LearningRow, learning, learning_points, orders_vary};
pub use seeds::{SeedRow, per_seed, per_seed_text};
pub use summary::{OverTimeBox, StrategyRow, best_participant, best_robot, over_time, strategies};
pub use tables::{
    FieldRow, MeanRow, PairedRow, VersusRow, paired_tests, per_field, table1, table1_text, versus,
    versus_text,
};
