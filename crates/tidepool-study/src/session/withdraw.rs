//! Withdrawal and deletion: everything a participant gave is removed, at their own request or
//! an admin's, and the removal is logged; the code stays, so it cannot be used again.

use rusqlite::Connection;
use serde::Deserialize;

use crate::auth::SecretHash;
use crate::config::StudyConfig;
use crate::error::{Result, StudyError, bad};
use crate::store::{self, ParticipantRow};

use super::access::participant;
use super::{State, state};

/// `POST /api/participants/{code}/withdraw`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WithdrawRequest {
    /// Must be true: withdrawing deletes everything and cannot be undone.
    pub confirm: bool,
}

/// Withdraws participant `code` at their own request (a session of theirs): deletes their
/// clicks, finishes, survey, name, sessions and resume key, and logs it. Explicit only.
pub fn withdraw(
    cfg: &StudyConfig,
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
    req: &WithdrawRequest,
    now: i64,
) -> Result<State> {
    if !req.confirm {
        return Err(bad(
            "withdrawing needs confirm: true (it deletes your data)",
        ));
    }
    let p = participant(conn, code, session)?;
    remove(conn, &p, "participant", now)?;
    let p = store::participant_by_code(conn, &p.code)?
        .ok_or_else(|| StudyError::Integrity("a withdrawn participant vanished".into()))?;
    state(cfg, conn, &p)
}

/// Removes participant `p`'s data on behalf of `by` (`participant` or `admin`), logged in the
/// audit table and the server log.
pub fn remove(conn: &Connection, p: &ParticipantRow, by: &str, now: i64) -> Result<()> {
    if p.withdrawn_ms.is_some() {
        return Ok(());
    }
    store::withdraw(conn, p.id, by, now)?;
    let action = if by == "admin" {
        "deleted"
    } else {
        "withdrawn"
    };
    store::audit(
        conn,
        action,
        Some((p.id, &p.code)),
        &format!("{action} by {by}: clicks, finishes, survey and sessions removed"),
    )?;
    tracing::info!(participant = %p.code, by, "{action}: the participant's data were removed");
    Ok(())
}
