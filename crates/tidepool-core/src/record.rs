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
    pub note: Option<crate::planner::StepNote>,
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
    /// True when the samples are measurements (a vehicle's log, `tidepool pilot`), not
    /// the field's own values: scored against a truth without requiring them to equal it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub measured: bool,
    /// The mission's rules (budget of cells or metres, waypoints, start), when the run
    /// came through a Mission; absent in older records and for bare sample files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rules: Option<crate::path::MissionConfig>,
    /// Track length travelled, metres (each leg as driven, see `path::along_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travelled_m: Option<f64>,
    /// What a planner outside Tidepool said it was; absent for every other run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<ExternalPlanner>,
}

/// A planner from outside Tidepool as its run records it: what started it (the command line
/// of an `exec:` planner, `py:module:Class` for a Python class) and the name, version and
/// options it gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExternalPlanner {
    /// The shell command line, or `py:module:Class`.
    pub command: String,
    /// The name it gave.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The version it gave.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version: Option<String>,
    /// The options it ran with, as it gave them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub options: Option<serde_json::Value>,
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
            measured: false,
            rules: None,
            travelled_m: None,
            external: None,
        };
        assert_eq!(run.sampled_path(), [c(0, 20), c(10, 20), c(10, 18)]);
        run.steps[1].truncated = false;
        assert_eq!(run.sampled_path(), [c(0, 20), c(10, 20), c(10, 0)]);
    }

    /// A run record (steps with a failed fit, no finite score, a jitter rescue and zero
    /// targets) and two fit reports (the optimiser's starts; the noise floor), as written
    /// before notes were data (e5bca16, notes as free text).
    const OLD_RUN: &str = r#"{"scenario":1,"who":"entropy","kind":"robot","seed":1,"start":{"col":0,"row":7},"waypoints":[{"col":5,"row":5}],"samples":[{"cell":{"col":0,"row":7},"value":1.0577776593313417},{"cell":{"col":1,"row":7},"value":1.622420132726377},{"cell":{"col":2,"row":6},"value":2.1946453704259805},{"cell":{"col":3,"row":6},"value":2.2364539153369494},{"cell":{"col":4,"row":5},"value":2.2593163440040085},{"cell":{"col":5,"row":5},"value":1.7249731715127248}],"steps":[{"waypoint":{"col":5,"row":5},"revealed":6,"samples_after":6,"truncated":false,"fit":null,"note":"GP fit failed (invalid noise_floor: must lie in (0, 1), got 0); random waypoint instead","seconds":0.0},{"waypoint":{"col":5,"row":5},"revealed":6,"samples_after":6,"truncated":false,"fit":{"hyper":{"ell":41.87421569454902,"sf2":2.546642900023313,"sn2":0.0015600797059704798},"lml":-2.563903373679551,"evaluations":4,"converged":true,"jitter":0.0,"restarts":0,"notes":[]},"note":"no candidate reveals a new cell with a finite score; random waypoint","seconds":0.0},{"waypoint":{"col":5,"row":5},"revealed":6,"samples_after":6,"truncated":false,"fit":{"hyper":{"ell":30.0,"sf2":2.0,"sn2":1e-300},"lml":-312499967.6155653,"evaluations":0,"converged":true,"jitter":2e-10,"restarts":0,"notes":["GP correlation matrix R + r I (3x3) is not positive definite: Cholesky pivot 2 not positive with relative jitter 0e0","used jitter 2.000e-10 on the diagonal of K"]},"note":null,"seconds":0.0},{"waypoint":{"col":5,"row":5},"revealed":6,"samples_after":6,"truncated":false,"fit":{"hyper":{"ell":55.0,"sf2":2.718281828459045,"sn2":7.524391382167263},"lml":-4.1291530798620615,"evaluations":0,"converged":true,"jitter":0.0,"restarts":0,"notes":["all targets are zero: hyperparameters left at init"]},"note":null,"seconds":0.0}]}"#;
    const OLD_FITS: &str = r#"[
  {
    "hyper": {
      "ell": 31.2363873979884,
      "sf2": 34.80362649793262,
      "sn2": 0.0015443588634141664
    },
    "lml": -90.99168976757227,
    "evaluations": 48,
    "converged": true,
    "jitter": 0.0,
    "restarts": 3,
    "notes": [
      "start: not converged (evaluation budget exhausted); gradient norm 2.95e-1 after 12 evaluations",
      "restart 1: not converged (evaluation budget exhausted); gradient norm 1.59e-3 after 12 evaluations",
      "restart 1 improved the LML from -92.935396 to -90.995700",
      "restart 2: stopped (evaluation budget exhausted); accepted, gradient norm 4.84e-5",
      "restart 2 improved the LML from -90.995700 to -90.991690",
      "restart 3: not converged (evaluation budget exhausted); gradient norm 1.44e-3 after 12 evaluations"
    ]
  },
  {
    "hyper": {
      "ell": 44.66493922735475,
      "sf2": 1.8260345293503264,
      "sn2": 3.470938991189303e-6
    },
    "lml": -4.8820434128428145,
    "evaluations": 4,
    "converged": true,
    "jitter": 0.0,
    "restarts": 0,
    "notes": [
      "initial noise ratio 3.679e-10 at or below the floor 1.0e-6; started at twice the floor",
      "noise floor active: sn2/sf2 = 1.901e-6 (floor 1.0e-6)"
    ]
  }
]"#;

    #[test]
    fn records_written_before_notes_were_data_read_back_equal_and_write_the_same_bytes() {
        use crate::gp::{FitNote, Gp, GpConfig, Hyper, StopReason};
        use crate::planner::StepNote;
        let run: RunRecord = serde_json::from_str(OLD_RUN).unwrap();
        assert_eq!(serde_json::to_string(&run).unwrap(), OLD_RUN);
        let again: RunRecord = serde_json::from_str(OLD_RUN).unwrap();
        assert_eq!(again, run);
        match &run.steps[0].note {
            Some(StepNote::FitFailed { error }) => {
                assert_eq!(error, "invalid noise_floor: must lie in (0, 1), got 0");
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            run.steps[1].note,
            Some(StepNote::NoFiniteCandidate)
        ));
        assert!(run.steps[2..].iter().all(|s| s.note.is_none()));
        // The fits read back equal to the same fits made now.
        let h = Hyper {
            ell: 30.0,
            sf2: 2.0,
            sn2: 1e-300,
        };
        let x = [[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]];
        let jit = Gp::fit(&x, &[1.0, 2.0, 1.5], &GpConfig::fixed(h)).unwrap();
        assert_eq!(run.steps[2].fit.as_ref(), Some(jit.report()));
        assert!(matches!(
            run.steps[2].fit.as_ref().unwrap().notes[..],
            [
                FitNote::NotPositiveDefinite {
                    size: 3,
                    pivot: Some(2),
                    ..
                },
                FitNote::Jitter { jitter }
            ] if jitter == 2e-10
        ));
        let zero = Gp::fit(&x[..2], &[0.0, 0.0], &GpConfig::planner()).unwrap();
        assert_eq!(run.steps[3].fit.as_ref(), Some(zero.report()));
        assert!(matches!(zero.report().notes[..], [FitNote::AllTargetsZero]));

        let fits: Vec<FitReport> = serde_json::from_str(OLD_FITS).unwrap();
        assert_eq!(serde_json::to_string_pretty(&fits).unwrap(), OLD_FITS);
        let budget = StopReason::Budget;
        assert!(
            matches!(
                fits[0].notes[..],
                [
                    FitNote::NotConverged { start: 0, reason: r0, evaluations: 12, .. },
                    FitNote::NotConverged { start: 1, .. },
                    FitNote::Improved { start: 1, .. },
                    FitNote::Stopped { start: 2, reason: r2, .. },
                    FitNote::Improved { start: 2, from, to },
                    FitNote::NotConverged { start: 3, .. },
                ] if r0 == budget && r2 == budget && (from, to) == (-90.9957, -90.99169)
            ),
            "{:?}",
            fits[0].notes
        );
        assert!(
            matches!(
                fits[1].notes[..],
                [
                    FitNote::InitialRatioAtFloor { floor: 1e-6, .. },
                    FitNote::NoiseFloor { ratio, floor: 1e-6 },
                ] if ratio == 1.901e-6
            ),
            "{:?}",
            fits[1].notes
        );
    }
}
