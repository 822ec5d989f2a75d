//! A participant's way through the study: join or resume, click, finish, survey. The server
//! is the authority: each scenario's state is rebuilt by replaying the stored clicks through
//! the same [`Mission`] the robots use, and a click is stored in the transaction that checks it.
//! Every function that changes the store expects to run inside a transaction, as the server's
//! writer runs them; a cache of open missions spares replaying every click on every click.
//!
//! One file a concern: `access` (who may act for a code: sessions and resume keys), `replay`
//! (missions rebuilt from the stored clicks, and the cache of open ones), `join`, `scenario`
//! (clicks and finishing a scenario), `survey` and `withdraw`. This file holds what they
//! share: the [`State`] a participant is answered with, [`state`] that builds it from the store
//! (and [`get`] that answers it), and when an assisted participant's suggestion is due.

mod access;
mod join;
mod replay;
mod scenario;
mod survey;
mod withdraw;

use rusqlite::Connection;
use serde::{Deserialize, Serialize};
use tidepool_core::Cell;
use tidepool_core::path::{Mission, MissionConfig};

use crate::assist::AssistJob;
use crate::auth::SecretHash;
use crate::config::{PRACTICE_ID, StudyConfig};
use crate::error::Result;
use crate::store::{self, CellValue, ParticipantRow};

use access::participant;
use replay::replay_current;

pub use crate::codes::{MAX_CODE_CHARS, MAX_NAME_CHARS, MAX_TEXT_CHARS};
pub use access::{NO_SESSION, new_resume_key, reset_access};
pub use join::{JoinRequest, Joined, join};
pub use replay::{Missions, replay};
pub use scenario::{ClickAnswer, ClickRequest, FinishRequest, click, finish};
pub use survey::{STRATEGIES, SurveyRequest, survey};
pub use withdraw::{WithdrawRequest, remove, withdraw};

/// A cell on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CellRef {
    /// Column, 0 = west.
    pub col: usize,
    /// Row, 0 = south.
    pub row: usize,
}

impl From<Cell> for CellRef {
    fn from(c: Cell) -> Self {
        CellRef {
            col: c.col,
            row: c.row,
        }
    }
}

/// Where a participant is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// On a scenario (or the practice field).
    Scenario,
    /// All scenarios finished; the survey is next.
    Survey,
    /// Survey submitted.
    Done,
    /// Withdrawn: everything they gave is deleted.
    Withdrawn,
}

/// What a participant sees of their current scenario: only what they revealed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioState {
    /// Scenario id (0 = practice).
    pub id: usize,
    /// Grid columns.
    pub cols: usize,
    /// Grid rows.
    pub rows: usize,
    /// Cell width east-west, metres (the page's scale bar).
    pub spacing_m: f64,
    /// Cells that may be revealed in total.
    pub budget: usize,
    /// Start cell.
    pub start: CellRef,
    /// Revealed cells in collection order.
    pub samples: Vec<CellValue>,
    /// Waypoints in order.
    pub waypoints: Vec<CellRef>,
    /// Cells that may still be revealed.
    pub budget_left: usize,
    /// The seq the next click must carry.
    pub next_seq: usize,
    /// True when no further click is accepted (budget or waypoint limit used up).
    pub done: bool,
    /// True in an assisted condition: a planner suggests each next waypoint (absent when
    /// false, so unassisted answers are the paper's).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub assisted: bool,
    /// The suggested next waypoint, in an assisted condition (a cell, never a value).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<CellRef>,
    /// Land cells (known to the participant, as to a robot), in flat order; absent on a
    /// field without land, so the paper's answers are unchanged.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub land: Vec<CellRef>,
    /// On a field with land, every cell travelled from the start (paths go round land, so
    /// the waypoints alone do not show the way); absent otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub track: Vec<CellRef>,
    /// The colour scale's ends when the field's values leave the study's 0..20 (an imported
    /// depth, say); absent on the study's own fields.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_range: Option<[f64; 2]>,
}

/// A participant's state: the answer to joining, resuming, finishing and the survey.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The participant code as entered.
    pub code: String,
    /// Where they are.
    pub stage: Stage,
    /// Which of their scenarios (1-based); 0 on the practice field, `count` after the last.
    pub position: usize,
    /// How many scenarios they have (practice excluded).
    pub count: usize,
    /// True while on the practice field.
    pub practice: bool,
    /// The current scenario, when on one.
    pub scenario: Option<ScenarioState>,
    /// The resume key, in an answer to a join that created the participant or resumed them
    /// with it (shown to the person; stored only as a hash).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resume_key: Option<String>,
    /// Where to go after the survey (a recruitment site's completion link), once done.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub completion_url: Option<String>,
    /// The suggestion still to compute for the current scenario (off the writer thread).
    #[serde(skip)]
    pub assist: Option<AssistJob>,
}

/// The participant's current state.
pub fn state(cfg: &StudyConfig, conn: &Connection, p: &ParticipantRow) -> Result<State> {
    let flow = p.flow();
    let count = p.order.len();
    let base = State {
        code: p.code.clone(),
        stage: Stage::Done,
        position: count,
        count,
        practice: false,
        scenario: None,
        resume_key: None,
        completion_url: None,
        assist: None,
    };
    if p.withdrawn_ms.is_some() {
        return Ok(State {
            stage: Stage::Withdrawn,
            ..base
        });
    }
    if p.done_ms.is_some() {
        return Ok(State {
            completion_url: cfg.access.completion_url.clone(),
            ..base
        });
    }
    let Some(&id) = flow.get(p.step) else {
        return Ok(State {
            stage: Stage::Survey,
            ..base
        });
    };
    let clicks = store::clicks_of(conn, p.id, Some(id))?;
    let m = replay_current(cfg, p, id, &clicks)?;
    let grid = m.grid();
    let practice = id == PRACTICE_ID;
    let planner = cfg.assist_for(p, id);
    let assist = assist_due(cfg, p, id, &m);
    Ok(State {
        stage: Stage::Scenario,
        position: if practice {
            0
        } else {
            p.step + 1 - usize::from(p.practice)
        },
        practice,
        scenario: Some(ScenarioState {
            id,
            cols: grid.cols(),
            rows: grid.rows(),
            spacing_m: grid.dx_m(),
            budget: p.budget,
            start: m.start().into(),
            samples: m.samples().iter().map(|&s| s.into()).collect(),
            waypoints: m.waypoints().iter().map(|&c| c.into()).collect(),
            budget_left: m.budget_left(),
            next_seq: clicks.len() + 1,
            done: m.is_done(),
            assisted: planner.is_some(),
            suggestion: None,
            land: land_of(m.chart().land(), grid),
            track: if m.chart().land().is_some() {
                m.track().iter().map(|&c| c.into()).collect()
            } else {
                Vec::new()
            },
            value_range: value_range(cfg, id),
        }),
        assist,
        ..base
    })
}

/// The land cells of a mask, as the page takes them.
fn land_of(land: Option<&[bool]>, grid: &tidepool_core::Grid) -> Vec<CellRef> {
    land.map(|l| {
        (0..l.len())
            .filter(|&i| l[i])
            .map(|i| grid.cell(i).into())
            .collect()
    })
    .unwrap_or_default()
}

/// The colour scale of scenario `id` when its values leave the study's 0..20: the field's
/// range widened to whole steps of a power of ten (or half of one), so that no cell's
/// value travels in it (-415.4..-0.1 is drawn on -450..0).
fn value_range(cfg: &StudyConfig, id: usize) -> Option<[f64; 2]> {
    use tidepool_core::scenario::{VALUE_MAX, VALUE_MIN};
    let field = cfg.field(id)?;
    let (lo, hi) = field.range();
    if lo >= VALUE_MIN && hi <= VALUE_MAX {
        return None;
    }
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let mut step = 10f64.powf(span.log10().floor());
    if span / step < 5.0 {
        step /= 2.0;
    }
    let (a, b) = ((lo / step).floor() * step, (hi / step).ceil() * step);
    // A value on a step would be its own bound: widen by a step.
    let a = if a == lo { a - step } else { a };
    let b = if b == hi { b + step } else { b };
    Some([a, b])
}

/// The state of participant `code`, for a session of theirs.
pub fn get(
    cfg: &StudyConfig,
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
) -> Result<State> {
    let p = participant(conn, code, session)?;
    state(cfg, conn, &p)
}

/// The suggestion to compute for `p` on `scenario` in mission state `m`: in an assisted
/// condition, while the mission still takes clicks.
fn assist_due(
    cfg: &StudyConfig,
    p: &ParticipantRow,
    scenario: usize,
    m: &Mission,
) -> Option<AssistJob> {
    let planner = cfg.assist_for(p, scenario)?.clone();
    if m.is_done() || m.budget_left() == 0 {
        return None;
    }
    Some(AssistJob {
        planner,
        participant: p.id,
        scenario,
        rules: MissionConfig {
            budget: p.budget,
            max_waypoints: p.max_waypoints,
            start: None,
            budget_m: None,
        },
        waypoints: m.waypoints().to_vec(),
    })
}
