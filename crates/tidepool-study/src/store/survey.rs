//! Queries on the survey answers: storing a participant's answers (which marks them done) and
//! reading them back.

use rusqlite::{Connection, OptionalExtension, params};

use crate::error::{Result, StudyError};

use super::{SurveyRow, json_col};

pub(crate) fn insert_survey(conn: &Connection, participant: i64, s: &SurveyRow) -> Result<()> {
    let strategies =
        serde_json::to_string(&s.strategies).map_err(|e| StudyError::Integrity(e.to_string()))?;
    let answers =
        serde_json::to_string(&s.answers).map_err(|e| StudyError::Integrity(e.to_string()))?;
    conn.execute(
        "INSERT INTO surveys (participant_id, strategy, changed, strategies, other, t_ms, answers) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        params![
            participant,
            s.strategy,
            s.changed,
            strategies,
            s.other,
            s.t_ms,
            answers
        ],
    )?;
    conn.execute(
        "UPDATE participants SET done_ms = ?2 WHERE id = ?1",
        params![participant, s.t_ms],
    )?;
    Ok(())
}

pub(crate) fn survey_of(conn: &Connection, participant: i64) -> Result<Option<SurveyRow>> {
    Ok(conn
        .query_row(
            "SELECT strategy, changed, strategies, other, t_ms, answers FROM surveys \
             WHERE participant_id = ?1",
            [participant],
            |r| {
                Ok(SurveyRow {
                    strategy: r.get(0)?,
                    changed: r.get(1)?,
                    strategies: json_col(r, 2)?,
                    other: r.get(3)?,
                    t_ms: r.get(4)?,
                    answers: json_col(r, 5)?,
                })
            },
        )
        .optional()?)
}
