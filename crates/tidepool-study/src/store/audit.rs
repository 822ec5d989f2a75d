//! The audit log: withdrawals, deletions and new study versions, appended and read back.

use rusqlite::{Connection, params};

use crate::error::Result;

use super::{AuditEntry, now_ms};

/// Appends an entry to the audit log (withdrawals, deletions, new study versions).
pub(crate) fn audit(
    conn: &Connection,
    action: &str,
    participant: Option<(i64, &str)>,
    detail: &str,
) -> Result<()> {
    conn.execute(
        "INSERT INTO audit (t_ms, action, participant_id, code, detail) VALUES (?1, ?2, ?3, ?4, ?5)",
        params![
            now_ms(),
            action,
            participant.map(|p| p.0),
            participant.map(|p| p.1),
            detail
        ],
    )?;
    Ok(())
}

/// The audit log, oldest first.
pub(crate) fn audit_log(conn: &Connection) -> Result<Vec<AuditEntry>> {
    let mut st = conn.prepare("SELECT t_ms, action, code, detail FROM audit ORDER BY rowid")?;
    let rows = st.query_map([], |r| {
        Ok(AuditEntry {
            t_ms: r.get(0)?,
            action: r.get(1)?,
            code: r.get(2)?,
            detail: r.get(3)?,
        })
    })?;
    Ok(rows.collect::<rusqlite::Result<_>>()?)
}
