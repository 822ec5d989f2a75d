//! Plain, serialisable records of runs: what every later stage (evaluation, report)
//! reads, whoever made the run (planner, person or scripted agent).

use serde::{Deserialize, Serialize};

use crate::gp::FitReport;
use crate::{Cell, Sample};

/// Who chose the waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunKind {
    /// A robot planner.
    Robot,
    /// A human participant.
    Human,
    /// A scripted agent imitating a human strategy.
    Agent,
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
    /// Seed of the run's random stream (robots), 0 otherwise.
    pub seed: u64,
    /// Start cell.
    pub start: Cell,
    /// Waypoints in order.
    pub waypoints: Vec<Cell>,
    /// Samples in collection order.
    pub samples: Vec<Sample>,
    /// One record per waypoint.
    pub steps: Vec<StepRecord>,
}
