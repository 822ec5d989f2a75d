//! Plain, serialisable records of runs: what every later stage (evaluation, report)
//! reads, whoever made the run (planner, person or scripted agent).

use serde::{Deserialize, Serialize};

use crate::gp::FitReport;
use crate::{Cell, Sample};

/// Who chose the waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum RunKind {
    /// A robot planner.
    Robot,
    /// A human participant.
    Human,
    /// A scripted agent imitating a human strategy.
    Agent,
}

impl RunKind {
    /// The lowercase name used in files and tables (as serialised): `robot`, `human`, `agent`.
    pub fn name(self) -> &'static str {
        match self {
            RunKind::Robot => "robot",
            RunKind::Human => "human",
            RunKind::Agent => "agent",
        }
    }
}

/// One waypoint of a run and what it cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// The waypoint set.
    pub waypoint: Cell,
    /// Cells newly revealed by this segment.
    pub revealed: usize,
    /// Total samples after this step.
    pub samples_after: usize,
    /// True when the budget ran out mid-segment.
    pub truncated: bool,
    /// The planner's GP fit behind this waypoint (hyperparameters, LML, evaluations).
    pub fit: Option<FitReport>,
    /// A fallback or anything unusual.
    pub note: Option<String>,
    /// Wall time of the decision, seconds (not reproducible; excluded from comparisons).
    pub seconds: f64,
    /// In an assisted condition, the suggestion shown before this waypoint and whether it
    /// was taken (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<Suggested>,
}

/// A planner's suggested next waypoint in an assisted condition, and whether it was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Suggested {
    /// The suggested cell.
    pub cell: Cell,
    /// True when the waypoint set was the suggested cell.
    pub taken: bool,
}

/// A complete run over one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Scenario number (1-based).
    pub scenario: usize,
    /// Who chose: planner name or participant code.
    pub who: String,
    /// Robot, human or agent.
    pub kind: RunKind,
    /// Master seed of the run's random stream (robots and agents), 0 for people.
    pub seed: u64,
    /// Start cell.
    pub start: Cell,
    /// Waypoints in order.
    pub waypoints: Vec<Cell>,
    /// Samples in collection order.
    pub samples: Vec<Sample>,
    /// One record per waypoint.
    pub steps: Vec<StepRecord>,
    /// The options a robot's planner ran with (its GP's kernel, warp and start included),
    /// so that a run folder says what made it; absent for people and agents.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<crate::planner::PlannerOpts>,
}

impl RunRecord {
    /// The path as it sampled, for drawing: the start and every waypoint, except that a last
    /// segment cut short by the budget ends at its last revealed cell, where sampling
    /// stopped (the planned waypoint beyond it was never sampled on the way).
    pub fn sampled_path(&self) -> Vec<Cell> {
        let mut path = Vec::with_capacity(self.waypoints.len() + 1);
        path.push(self.start);
        path.extend_from_slice(&self.waypoints);
        if let Some(last) = self.steps.last()
            && last.truncated
            && self.steps.len() == self.waypoints.len()
        {
            path.pop();
            if last.revealed > 0
                && let Some(s) = self.samples.last()
            {
                path.push(s.cell);
            }
        }
        path
    }
}

/// A participant's survey answers: the paper's two questions and the strategies ticked.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SurveyAnswers {
    /// "What was your strategy?"
    pub strategy: String,
    /// "Did your strategy change over the scenarios, and how?"
    pub changed: String,
    /// Ticked strategies from the fixed list (`coverage`, `maxima`, `boundaries`, `other`).
    pub strategies: Vec<String>,
    /// Free text for "other".
    pub other: String,
    /// Every answer by question id, as the study file's survey asked them (absent in
    /// exports made before study files and for agents).
    #[serde(default, skip_serializing_if = "serde_json::Map::is_empty")]
    pub answers: serde_json::Map<String, serde_json::Value>,
}

/// How a person came to the study: typed their code, followed a recruitment link, or came
/// from Prolific (whose study and session ids are kept beside their participant id, the code).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Recruitment {
    /// `form` (typed the code), `link` (`?code=`) or `prolific` (`?PROLIFIC_PID=`).
    pub via: String,
    /// Prolific's `STUDY_ID`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_id: Option<String>,
    /// Prolific's `SESSION_ID`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub session_id: Option<String>,
}

/// How the scenarios are ordered for each participant (the order is stored per participant).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Order {
    /// The configured order for everyone (the paper).
    #[default]
    Fixed,
    /// A shuffle per participant, seeded by the study seed and the participant's ordinal.
    Random,
    /// Rows of a Williams Latin square by participant ordinal: every scenario appears in every
    /// position, and (for an even count) follows every other scenario, equally often.
    Counterbalanced,
}

impl Order {
    /// The name stored in the database and shown to the admin.
    pub fn name(self) -> &'static str {
        match self {
            Order::Fixed => "fixed",
            Order::Random => "random",
            Order::Counterbalanced => "counterbalanced",
        }
    }

    /// The rule called `name` (see [`Order::name`]).
    pub fn from_name(name: &str) -> Option<Order> {
        [Order::Fixed, Order::Random, Order::Counterbalanced]
            .into_iter()
            .find(|o| o.name() == name)
    }
}

/// One participant of a study, a person or a scripted agent: the facts the report needs
/// beside their runs (the order they met the scenarios in, and their survey).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParticipantRecord {
    /// Participant code; equals `who` in their run records.
    pub code: String,
    /// Human or agent.
    pub kind: RunKind,
    /// Their folder in an export (run records `<folder>/scenario_NN_run.json`).
    pub folder: String,
    /// Scenario ids in the order they played them (practice excluded).
    pub order: Vec<usize>,
    /// How the order was chosen.
    pub order_kind: Order,
    /// For an agent, the strategy it follows (its planner name); `None` for people.
    pub strategy: Option<String>,
    /// Survey answers, when given (agents answer with their own strategy).
    pub survey: Option<SurveyAnswers>,
    /// How a person was recruited (absent for agents and for exports made before issue 8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recruitment: Option<Recruitment>,
    /// The study version they took part under (a study file's version in its database).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_version: Option<i64>,
    /// Their condition per scenario id (absent: the one unassisted condition of the paper).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub conditions: std::collections::BTreeMap<usize, String>,
}

/// The condition of a run in a study without conditions (the paper's), and the default
/// condition of a study file that names none.
pub const UNASSISTED: &str = "unassisted";

/// The participants file of an export or an agent study.
pub const PARTICIPANTS_FILE: &str = "participants.json";

#[cfg(test)]
mod tests {
    use super::*;

    fn step(waypoint: Cell, revealed: usize, truncated: bool) -> StepRecord {
        StepRecord {
            waypoint,
            revealed,
            samples_after: 0,
            truncated,
            fit: None,
            note: None,
            seconds: 0.0,
            suggestion: None,
        }
    }

    #[test]
    fn a_path_cut_short_by_the_budget_is_drawn_to_its_last_sample() {
        let c = Cell::new;
        let sample = |cell| Sample { cell, value: 1.0 };
        let mut run = RunRecord {
            scenario: 1,
            who: "x".into(),
            kind: RunKind::Robot,
            seed: 0,
            start: c(0, 20),
            waypoints: vec![c(10, 20), c(10, 0)],
            samples: [c(0, 20), c(5, 20), c(10, 20), c(10, 19), c(10, 18)]
                .into_iter()
                .map(sample)
                .collect(),
            steps: vec![step(c(10, 20), 10, false), step(c(10, 0), 2, true)],
            planner: None,
        };
        assert_eq!(run.sampled_path(), [c(0, 20), c(10, 20), c(10, 18)]);
        run.steps[1].truncated = false;
        assert_eq!(run.sampled_path(), [c(0, 20), c(10, 20), c(10, 0)]);
    }
}
