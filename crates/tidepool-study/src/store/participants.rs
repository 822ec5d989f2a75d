//! Queries on the participants table: a participant by code or all of them, a new one, how
//! many have joined (the next one's ordinal), and how far one has come.

use rusqlite::{Connection, OptionalExtension, params};
use tidepool_core::record::Recruitment;

use crate::error::{Result, StudyError};

use super::{ParticipantRow, json_col, usize_col};

fn order_col(r: &rusqlite::Row<'_>, i: usize) -> rusqlite::Result<crate::config::Order> {
    let text: String = r.get(i)?;
    crate::config::Order::from_name(&text).ok_or_else(|| {
        let e = format!("unknown order rule {text:?} (fixed, random, counterbalanced)");
        rusqlite::Error::FromSqlConversionFailure(i, rusqlite::types::Type::Text, e.into())
    })
}

const PARTICIPANT_COLUMNS: &str = "id, code, name, created_ms, order_kind, scenario_order, \
     practice, budget, max_waypoints, step, done_ms, recruited_via, study_id, session_id, \
     study_version, conditions, consent_ms, withdrawn_ms, withdrawn_by";

fn participant_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<ParticipantRow> {
    Ok(ParticipantRow {
        id: r.get(0)?,
        code: r.get(1)?,
        name: r.get(2)?,
        created_ms: r.get(3)?,
        order_kind: order_col(r, 4)?,
        order: json_col(r, 5)?,
        practice: r.get(6)?,
        budget: usize_col(r, 7)?,
        max_waypoints: usize_col(r, 8)?,
        step: usize_col(r, 9)?,
        done_ms: r.get(10)?,
        recruitment: Recruitment {
            via: r.get(11)?,
            study_id: r.get(12)?,
            session_id: r.get(13)?,
        },
        study_version: r.get(14)?,
        conditions: json_col(r, 15)?,
        consent_ms: r.get(16)?,
        withdrawn_ms: r.get(17)?,
        withdrawn_by: r.get(18)?,
    })
}

/// The participant with `code`, if any.
pub(crate) fn participant_by_code(conn: &Connection, code: &str) -> Result<Option<ParticipantRow>> {
    let sql = format!("SELECT {PARTICIPANT_COLUMNS} FROM participants WHERE code = ?1");
    Ok(conn
        .prepare_cached(&sql)?
        .query_row([code], participant_row)
        .optional()?)
}

pub(crate) fn all_participants(conn: &Connection) -> Result<Vec<ParticipantRow>> {
    let sql = format!("SELECT {PARTICIPANT_COLUMNS} FROM participants ORDER BY id");
    let mut st = conn.prepare(&sql)?;
    let rows = st.query_map([], participant_row)?;
    Ok(rows.collect::<rusqlite::Result<_>>()?)
}

/// Inserts a new participant and returns it as stored.
pub(crate) fn insert_participant(conn: &Connection, p: &ParticipantRow) -> Result<ParticipantRow> {
    let order =
        serde_json::to_string(&p.order).map_err(|e| StudyError::Integrity(e.to_string()))?;
    let conditions =
        serde_json::to_string(&p.conditions).map_err(|e| StudyError::Integrity(e.to_string()))?;
    conn.execute(
        "INSERT INTO participants (code, name, created_ms, order_kind, scenario_order, practice, \
         budget, max_waypoints, step, recruited_via, study_id, session_id, study_version, \
         conditions, consent_ms) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, 0, ?9, ?10, ?11, ?12, ?13, ?14)",
        params![
            p.code,
            p.name,
            p.created_ms,
            p.order_kind.name(),
            order,
            p.practice,
            p.budget as i64,
            p.max_waypoints as i64,
            p.recruitment.via,
            p.recruitment.study_id,
            p.recruitment.session_id,
            p.study_version,
            conditions,
            p.consent_ms,
        ],
    )?;
    participant_by_code(conn, &p.code)?
        .ok_or_else(|| StudyError::Integrity("a participant vanished after insert".into()))
}

/// Number of participants so far (the next one's ordinal).
pub(crate) fn participant_count(conn: &Connection) -> Result<u64> {
    let n: i64 = conn.query_row("SELECT COUNT(*) FROM participants", [], |r| r.get(0))?;
    Ok(n as u64)
}

pub(crate) fn set_step(conn: &Connection, participant: i64, step: usize) -> Result<()> {
    conn.execute(
        "UPDATE participants SET step = ?2 WHERE id = ?1",
        params![participant, step as i64],
    )?;
    Ok(())
}
