//! What makes a withdrawal a deletion: everything the participant gave is removed, and the
//! write-ahead log is emptied so that the deleted bytes are in no file.

use rusqlite::{Connection, params};

use crate::error::{Result, StudyError};

use super::BUSY_TIMEOUT;

/// Removes everything participant `id` gave (clicks, finishes, survey, name, sessions,
/// resume key, recruitment ids) and marks them withdrawn by `by`; the code stays, so it cannot be reused and
/// the audit log can name it.
pub(crate) fn withdraw(conn: &Connection, id: i64, by: &str, now: i64) -> Result<()> {
    for sql in [
        "DELETE FROM clicks WHERE participant_id = ?1",
        "DELETE FROM finishes WHERE participant_id = ?1",
        "DELETE FROM surveys WHERE participant_id = ?1",
        "DELETE FROM sessions WHERE participant_id = ?1",
    ] {
        conn.execute(sql, [id])?;
    }
    conn.execute(
        "UPDATE participants SET withdrawn_ms = ?2, withdrawn_by = ?3, name = NULL, \
         resume_hash = NULL, study_id = NULL, session_id = NULL WHERE id = ?1",
        params![id, now, by],
    )?;
    Ok(())
}

/// Moves everything in the write-ahead log into the database file and truncates the log to
/// zero bytes (`wal_checkpoint(TRUNCATE)`): the log's older frames hold page images from
/// before a deletion, which the database file, written with `secure_delete`, no longer has.
/// Waits up to `wait` for readers still using the log; an error when one still does.
pub(crate) fn erase_wal(conn: &Connection, wait: std::time::Duration) -> Result<()> {
    conn.busy_timeout(wait)?;
    let r = conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |r| {
        Ok((
            r.get::<_, i64>(0)?,
            r.get::<_, i64>(1)?,
            r.get::<_, i64>(2)?,
        ))
    });
    conn.busy_timeout(BUSY_TIMEOUT)?;
    let (busy, log, done) = r?;
    if busy != 0 || log != done {
        return Err(StudyError::Task(format!(
            "the write-ahead log could not be emptied: a reader held it ({done} of {log} \
             frames copied)"
        )));
    }
    Ok(())
}
