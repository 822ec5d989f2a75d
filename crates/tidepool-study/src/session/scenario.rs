//! A participant's work on a scenario: each click checked against the replayed mission and
//! stored in the transaction that checks it (a retried identical click gets the stored
//! answer), with the suggestion an assisted participant was shown; and finishing the scenario
//! to move on to the next.

use rusqlite::Connection;
use serde::{Deserialize, Serialize};
use tidepool_core::Cell;
use tidepool_core::path::{Mission, Reveal};

use crate::assist::{AssistJob, Board};
use crate::auth::SecretHash;
use crate::config::StudyConfig;
use crate::error::{Result, StudyError, bad, conflict};
use crate::store::{self, CellValue, ClickRow, ParticipantRow, Suggestion};

use super::access::participant;
use super::replay::{Missions, replay_current};
use super::{CellRef, State, assist_due, state};

/// `POST /api/participants/{code}/clicks`.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct ClickRequest {
    /// Scenario id.
    pub scenario: usize,
    /// 1-based click number within the scenario.
    pub seq: usize,
    /// Column (signed, so that an off-grid click gets a clear message).
    pub col: i64,
    /// Row.
    pub row: i64,
}

/// The answer to a click: what it revealed and what is left.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClickAnswer {
    /// The click's seq.
    pub seq: usize,
    /// Newly revealed cells with values, in travel order.
    pub revealed: Vec<CellValue>,
    /// Samples so far.
    pub samples: usize,
    /// Cells that may still be revealed.
    pub budget_left: usize,
    /// Position after the click.
    pub position: CellRef,
    /// True when no further click is accepted.
    pub done: bool,
    /// The suggested next waypoint, in an assisted condition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<CellRef>,
    /// On a field with land, the cells travelled to this waypoint (from the cell before it;
    /// a path round land); absent otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub leg: Vec<CellRef>,
    /// The suggestion still to compute (off the writer thread).
    #[serde(skip)]
    pub assist: Option<AssistJob>,
}

/// `POST /api/participants/{code}/finish`.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct FinishRequest {
    /// The scenario being finished.
    pub scenario: usize,
}

fn answer(seq: usize, revealed: Vec<CellValue>, m: &Mission) -> ClickAnswer {
    let leg = match (m.chart().land(), m.waypoints().len().checked_sub(1)) {
        (Some(_), Some(k)) => m.leg(k).iter().map(|&c| c.into()).collect(),
        _ => Vec::new(),
    };
    ClickAnswer {
        seq,
        revealed,
        samples: m.samples().len(),
        budget_left: m.budget_left(),
        position: m.position().into(),
        done: m.is_done(),
        suggestion: None,
        leg,
        assist: None,
    }
}

/// Why `scenario` is not open for clicks or finishing, given the participant's progress.
fn not_open(p: &ParticipantRow, flow: &[usize], scenario: usize) -> StudyError {
    let at = flow.iter().position(|&s| s == scenario);
    match (at, flow.get(p.step)) {
        (Some(i), _) if i < p.step => conflict(format!("scenario {scenario} is already finished")),
        (_, Some(cur)) => conflict(format!(
            "scenario {scenario} is not open: the current scenario is {cur}"
        )),
        (_, None) => conflict("all scenarios are finished; the survey is next"),
    }
}

/// Applies a click (once: a retried identical click gets the stored answer). Run it in a
/// transaction (the server's writer does); `missions` saves replaying the stored clicks.
#[allow(clippy::too_many_arguments)]
pub fn click(
    cfg: &StudyConfig,
    conn: &Connection,
    missions: &mut Missions,
    board: &Board,
    code: &str,
    session: Option<&SecretHash>,
    req: &ClickRequest,
    now: i64,
) -> Result<ClickAnswer> {
    let p = participant(conn, code, session)?;
    let flow = p.flow();
    if !flow.contains(&req.scenario) {
        return Err(StudyError::NotFound(format!(
            "scenario {} is not one of this participant's scenarios",
            req.scenario
        )));
    }
    let made = store::click_count(conn, p.id, req.scenario)?;
    if req.seq >= 1 && req.seq <= made {
        let clicks = store::clicks_of(conn, p.id, Some(req.scenario))?;
        let stored = &clicks[req.seq - 1];
        let same = i64::try_from(stored.cell.col) == Ok(req.col)
            && i64::try_from(stored.cell.row) == Ok(req.row);
        if !same {
            return Err(conflict(format!(
                "click {} of scenario {} was already made at (col {}, row {}); the next click is {}",
                req.seq,
                req.scenario,
                stored.cell.col,
                stored.cell.row,
                made + 1
            )));
        }
        let m = replay_current(cfg, &p, req.scenario, &clicks[..req.seq])?;
        let mut ans = answer(req.seq, stored.revealed.clone(), &m);
        // A retried last click shows the suggestion for the next one again.
        if req.seq == made {
            ans.assist = assist_due(cfg, &p, req.scenario, &m);
        }
        return Ok(ans);
    }
    if p.done_ms.is_some() || flow.get(p.step) != Some(&req.scenario) {
        return Err(not_open(&p, &flow, req.scenario));
    }
    if req.seq != made + 1 {
        return Err(conflict(format!(
            "click number {} is out of order: the next click of scenario {} is {}",
            req.seq,
            req.scenario,
            made + 1
        )));
    }
    let mut m = match missions.take(p.id, req.scenario, made) {
        Some(m) => m,
        None => {
            let clicks = store::clicks_of(conn, p.id, Some(req.scenario))?;
            replay_current(cfg, &p, req.scenario, &clicks)?
        }
    };
    let (cell, r) = match apply(&mut m, req) {
        Ok(x) => x,
        Err(e) => {
            // A refused click changes nothing, so the mission stays valid.
            missions.put(p.id, req.scenario, m, made);
            return Err(e);
        }
    };
    let revealed: Vec<CellValue> = r.samples.iter().map(|&s| s.into()).collect();
    let planner = cfg.assist_for(&p, req.scenario);
    let suggestion = planner
        .and_then(|_| board.get(p.id, req.scenario, made))
        .map(|s| Suggestion {
            col: s.cell.col,
            row: s.cell.row,
            taken: s.cell == cell,
            decide_ms: (now - s.ready_ms).max(0),
            compute_us: s.compute_us,
        });
    let row = ClickRow {
        scenario: req.scenario,
        seq: req.seq,
        cell,
        t_ms: now,
        revealed,
        suggestion,
    };
    store::insert_click(conn, p.id, &row)?;
    let mut ans = answer(req.seq, row.revealed, &m);
    ans.assist = assist_due(cfg, &p, req.scenario, &m);
    missions.put(p.id, req.scenario, m, made + 1);
    Ok(ans)
}

/// The click `req` applied to `m`, or why not (then `m` is unchanged).
fn apply(m: &mut Mission, req: &ClickRequest) -> Result<(Cell, Reveal)> {
    let grid = *m.grid();
    let cell = grid.checked_cell(req.col, req.row).ok_or_else(|| {
        bad(format!(
            "(col {}, row {}) is off the {} x {} grid",
            req.col,
            req.row,
            grid.cols(),
            grid.rows()
        ))
    })?;
    if m.budget_left() == 0 {
        return Err(conflict("no samples are left in this scenario; finish it"));
    }
    if cell == m.position() {
        // A waypoint on the robot's own cell would reveal nothing (a double-click, say).
        return Err(conflict(
            "already here: the robot is on this square; choose another one",
        ));
    }
    if m.is_done() {
        return Err(conflict(
            "the waypoint limit of this scenario is reached; finish it",
        ));
    }
    let r = m.tell(cell).map_err(|e| conflict(e.to_string()))?;
    Ok((cell, r))
}

/// Ends the current scenario (allowed at any time) and moves on; finishing one already
/// finished answers the current state, so a retried request is harmless.
pub fn finish(
    cfg: &StudyConfig,
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
    req: &FinishRequest,
    now: i64,
) -> Result<State> {
    let mut p = participant(conn, code, session)?;
    let flow = p.flow();
    let Some(at) = flow.iter().position(|&s| s == req.scenario) else {
        return Err(StudyError::NotFound(format!(
            "scenario {} is not one of this participant's scenarios",
            req.scenario
        )));
    };
    if at < p.step {
        return state(cfg, conn, &p);
    }
    if at > p.step {
        return Err(not_open(&p, &flow, req.scenario));
    }
    store::insert_finish(conn, p.id, req.scenario, now)?;
    p.step += 1;
    store::set_step(conn, p.id, p.step)?;
    state(cfg, conn, &p)
}
