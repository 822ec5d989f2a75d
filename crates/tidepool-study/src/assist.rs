//! Suggestions of the assisted conditions: the condition's planner (the same planner code the
//! robots use, by [`suggest`]'s one rule) run on the participant's own revealed samples,
//! through the same Mission, on a bounded pool of blocking threads, never on the database
//! writer. A state always gets the same suggestion (also after a restart). A suggestion is a
//! cell, never a value.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tidepool_core::Cell;
use tidepool_core::path::{Mission, MissionConfig};
use tidepool_core::planner::assisted::Assistant as Suggester;
use tidepool_external::build_planner;

use crate::StudyConfig;
use crate::error::{Result, StudyError};

/// What a suggestion is computed from: the planner, whose scenario, and the waypoints so far.
#[derive(Debug, Clone, PartialEq)]
pub struct AssistJob {
    /// The planner of the participant's condition.
    pub planner: tidepool_core::planner::Robot,
    /// The participant's row id.
    pub participant: i64,
    /// The scenario.
    pub scenario: usize,
    /// The participant's mission rules.
    pub rules: MissionConfig,
    /// Their waypoints so far (the suggestion is for the next one).
    pub waypoints: Vec<Cell>,
}

/// A suggestion as it was shown: after how many clicks, the cell, when it was ready, and what
/// it cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shown {
    /// Clicks made when it was computed (it is for click `after + 1`).
    pub after: usize,
    /// The suggested cell.
    pub cell: Cell,
    /// When it was ready, ms since the Unix epoch.
    pub ready_ms: i64,
    /// Planner time, microseconds.
    pub compute_us: u64,
}

/// The last suggestion shown per (participant, scenario), read by the writer when the next
/// click is stored (what was suggested, whether it was taken, the time to decide).
#[derive(Debug, Default)]
pub struct Board {
    map: Mutex<HashMap<(i64, usize), Shown>>,
}

impl Board {
    /// Records that `shown` was sent to `participant` on `scenario`.
    pub fn show(&self, participant: i64, scenario: usize, shown: Shown) {
        let mut map = self.map.lock().unwrap_or_else(|e| e.into_inner());
        // Bounded: a lab study has far fewer open scenarios than this.
        if map.len() >= 65_536 {
            map.clear();
        }
        map.insert((participant, scenario), shown);
    }

    /// The suggestion shown to `participant` on `scenario` after `after` clicks, if any.
    pub fn get(&self, participant: i64, scenario: usize, after: usize) -> Option<Shown> {
        let map = self.map.lock().unwrap_or_else(|e| e.into_inner());
        map.get(&(participant, scenario))
            .copied()
            .filter(|s| s.after == after)
    }
}

/// The pool that computes suggestions: at most `workers` planners run at once, on tokio's
/// blocking threads, so a burst of assisted clicks queues here and never holds up the
/// database writer or the unassisted participants' requests.
#[derive(Debug)]
pub struct Assistant {
    permits: tokio::sync::Semaphore,
    board: Arc<Board>,
}

impl Assistant {
    /// A pool of `workers` planner threads (at least 1) over `board`.
    pub fn new(workers: usize, board: Arc<Board>) -> Assistant {
        Assistant {
            permits: tokio::sync::Semaphore::new(workers.max(1)),
            board,
        }
    }

    /// The suggestion for `job` (`None` when the mission is over), recorded on the board.
    pub async fn suggest(&self, config: Arc<StudyConfig>, job: AssistJob) -> Result<Option<Cell>> {
        let _permit = self
            .permits
            .acquire()
            .await
            .map_err(|_| StudyError::Task("the suggestion pool is closed".into()))?;
        let (participant, scenario, after) = (job.participant, job.scenario, job.waypoints.len());
        let out = tokio::task::spawn_blocking(move || {
            let t = Instant::now();
            let cell = suggestion(&config, &job)?;
            Ok::<_, StudyError>((cell, t.elapsed().as_micros() as u64))
        })
        .await
        .map_err(|e| StudyError::Task(format!("a suggestion failed: {e}")))??;
        let (cell, compute_us) = out;
        if let Some(cell) = cell {
            self.board.show(
                participant,
                scenario,
                Shown {
                    after,
                    cell,
                    ready_ms: crate::store::now_ms(),
                    compute_us,
                },
            );
        }
        Ok(cell)
    }
}

/// The planner's next waypoint for `job`'s state, replayed through a Mission over the
/// scenario's field; `None` when no further click is accepted.
pub fn suggestion(config: &StudyConfig, job: &AssistJob) -> Result<Option<Cell>> {
    let field = config.field(job.scenario).ok_or_else(|| {
        StudyError::Integrity(format!("scenario {} is not configured", job.scenario))
    })?;
    let mut m = Mission::new(field.clone(), job.rules)?;
    for &w in &job.waypoints {
        m.tell(w)
            .map_err(|e| StudyError::Integrity(format!("replaying for a suggestion: {e}")))?;
    }
    if m.is_done() || m.budget_left() == 0 {
        return Ok(None);
    }
    let assistant = Suggester {
        robot: job.planner.clone(),
        build: build_planner,
    };
    let cell = assistant.suggest(&m.view(), job.participant as u64, job.scenario)?;
    Ok(Some(cell))
}
