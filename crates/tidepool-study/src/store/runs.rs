//! Queries on a participant's runs: every click with its time, what it revealed and the
//! suggestion shown, and when each scenario was finished.

use rusqlite::{Connection, params};
use tidepool_core::Cell;

use crate::error::{Result, StudyError};

use super::{ClickRow, json_col, usize_col};

/// Clicks of a participant, of one scenario or all, ordered by scenario and seq.
pub(crate) fn clicks_of(
    conn: &Connection,
    participant: i64,
    scenario: Option<usize>,
) -> Result<Vec<ClickRow>> {
    let mut st = conn.prepare_cached(
        "SELECT scenario, seq, col, row, t_ms, revealed, suggestion FROM clicks \
         WHERE participant_id = ?1 AND (?2 IS NULL OR scenario = ?2) ORDER BY scenario, seq",
    )?;
    let rows = st.query_map(params![participant, scenario.map(|s| s as i64)], |r| {
        Ok(ClickRow {
            scenario: usize_col(r, 0)?,
            seq: usize_col(r, 1)?,
            cell: Cell::new(usize_col(r, 2)?, usize_col(r, 3)?),
            t_ms: r.get(4)?,
            revealed: json_col(r, 5)?,
            suggestion: match r.get::<_, Option<String>>(6)? {
                None => None,
                Some(_) => Some(json_col(r, 6)?),
            },
        })
    })?;
    Ok(rows.collect::<rusqlite::Result<_>>()?)
}

/// Number of stored clicks of a participant on one scenario.
pub(crate) fn click_count(conn: &Connection, participant: i64, scenario: usize) -> Result<usize> {
    let mut st = conn.prepare_cached(
        "SELECT COUNT(*) FROM clicks WHERE participant_id = ?1 AND scenario = ?2",
    )?;
    let n: i64 = st.query_row(params![participant, scenario as i64], |r| r.get(0))?;
    Ok(n as usize)
}

pub(crate) fn insert_click(conn: &Connection, participant: i64, c: &ClickRow) -> Result<()> {
    let revealed =
        serde_json::to_string(&c.revealed).map_err(|e| StudyError::Integrity(e.to_string()))?;
    let suggestion = c
        .suggestion
        .map(|s| serde_json::to_string(&s))
        .transpose()
        .map_err(|e| StudyError::Integrity(e.to_string()))?;
    conn.prepare_cached(
        "INSERT INTO clicks (participant_id, scenario, seq, col, row, t_ms, revealed, suggestion) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
    )?
    .execute(params![
        participant,
        c.scenario as i64,
        c.seq as i64,
        c.cell.col as i64,
        c.cell.row as i64,
        c.t_ms,
        revealed,
        suggestion
    ])?;
    Ok(())
}

pub(crate) fn insert_finish(
    conn: &Connection,
    participant: i64,
    scenario: usize,
    t_ms: i64,
) -> Result<()> {
    conn.execute(
        "INSERT INTO finishes (participant_id, scenario, t_ms) VALUES (?1, ?2, ?3)",
        params![participant, scenario as i64, t_ms],
    )?;
    Ok(())
}

pub(crate) fn finishes_of(conn: &Connection, participant: i64) -> Result<Vec<(usize, i64)>> {
    let mut st = conn.prepare(
        "SELECT scenario, t_ms FROM finishes WHERE participant_id = ?1 ORDER BY t_ms, scenario",
    )?;
    let rows = st.query_map([participant], |r| Ok((usize_col(r, 0)?, r.get(1)?)))?;
    Ok(rows.collect::<rusqlite::Result<_>>()?)
}
