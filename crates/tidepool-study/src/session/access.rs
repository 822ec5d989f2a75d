//! Who may act for a participant code: a browser's unexpired session, or the resume key the
//! person was shown. A missing or foreign session gets the same refusal as an unknown code, so
//! a refusal tells nothing about who exists; an admin's reset ends every session at once.

use rusqlite::Connection;

use crate::auth::{self, SecretHash};
use crate::codes::normalise_code;
use crate::error::{Result, StudyError};
use crate::store::{self, ParticipantRow};

/// What a refusal for a missing or foreign session says: the same for unknown codes, so a
/// refusal tells nothing about who exists.
pub const NO_SESSION: &str = "this browser has no session for this participant code. If the \
    code is yours, enter it on the start page together with the resume key you were shown \
    when you began; if you have lost the key, ask the experimenter for a resume link.";

fn no_session() -> StudyError {
    StudyError::Forbidden {
        message: NO_SESSION.into(),
        need_resume_key: true,
    }
}

/// The participant `code` names, if `session` is one of theirs; otherwise the same refusal
/// whether or not the code exists.
pub(super) fn participant(
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
) -> Result<ParticipantRow> {
    let owner = session_owner(conn, session)?;
    let p = find_participant(conn, code)?;
    match (owner, p) {
        (Some(id), Some(p)) if id == p.id => Ok(p),
        _ => Err(no_session()),
    }
}

/// The participant a typed or addressed code means: the code exactly as stored (trimmed;
/// databases from before issue 8 hold codes that are not in normal form, such as `P01`), else
/// its normal form.
pub(super) fn find_participant(conn: &Connection, raw: &str) -> Result<Option<ParticipantRow>> {
    if let Some(p) = store::participant_by_code(conn, raw.trim())? {
        return Ok(Some(p));
    }
    match normalise_code(raw) {
        Ok(code) => store::participant_by_code(conn, &code),
        Err(_) => Ok(None),
    }
}

/// The participant whose unexpired session `session` is (sessions live as long as their
/// cookies), if any.
pub(super) fn session_owner(
    conn: &Connection,
    session: Option<&SecretHash>,
) -> Result<Option<i64>> {
    let Some(h) = session else {
        return Ok(None);
    };
    let cutoff = store::now_ms() - auth::SESSION_MAX_AGE.as_millis() as i64;
    store::session_participant(conn, h, cutoff)
}

/// Opens a new session for participant `id`; its secret.
pub(super) fn open_session(conn: &Connection, id: i64, now: i64) -> Result<String> {
    let secret = auth::new_secret()?;
    store::insert_session(conn, id, &auth::hash(&secret), now)?;
    Ok(secret)
}

/// Gives participant `id` a new resume key (the old one stops working); the key.
pub fn new_resume_key(conn: &Connection, id: i64) -> Result<String> {
    set_new_resume_key(conn, id)
}

/// An admin's reset of participant `id`: a new resume key, and every open session ended, so
/// whoever held the code before (a squatter, a lost device) is out; the new key.
pub fn reset_access(conn: &Connection, id: i64) -> Result<String> {
    store::delete_sessions(conn, id)?;
    set_new_resume_key(conn, id)
}

fn set_new_resume_key(conn: &Connection, id: i64) -> Result<String> {
    let key = auth::new_resume_key()?;
    let h = auth::resume_hash(&key)
        .ok_or_else(|| StudyError::Integrity("a new resume key is malformed".into()))?;
    store::set_resume_hash(conn, id, &h)?;
    Ok(key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::StudyConfig;
    use crate::session::{JoinRequest, get, join};
    use crate::store::Store;
    use tidepool_core::Field;

    fn config() -> StudyConfig {
        let g = tidepool_core::Grid::paper();
        let field = Field::new(g, vec![1.0; g.len()]).unwrap();
        StudyConfig::new(
            vec![crate::StudyScenario { id: 1, field }],
            "session-test-token",
        )
    }

    #[test]
    fn a_session_older_than_its_cookie_or_reset_by_the_admin_opens_nothing() {
        let cfg = config();
        let store = Store::open_in_memory().unwrap();
        let c = store.lock();
        let req = JoinRequest {
            code: "P1".into(),
            ..JoinRequest::default()
        };
        let joined = join(&cfg, &c, &req, None, store::now_ms()).unwrap();
        let h = auth::hash(joined.new_session.as_deref().unwrap());
        assert!(get(&cfg, &c, "p1", Some(&h)).is_ok());
        // 31 days old: expired like its cookie.
        let old = store::now_ms() - 31 * 24 * 3600 * 1000;
        c.execute("UPDATE sessions SET created_ms = ?1", [old])
            .unwrap();
        let e = get(&cfg, &c, "p1", Some(&h)).unwrap_err();
        assert!(
            matches!(
                e,
                StudyError::Forbidden {
                    need_resume_key: true,
                    ..
                }
            ),
            "{e}"
        );
        // A fresh session, then the admin's reset ends it and replaces the key.
        let key = joined.state.resume_key.clone().unwrap();
        let again = JoinRequest {
            code: "p1".into(),
            resume_key: Some(key.clone()),
            ..JoinRequest::default()
        };
        let j2 = join(&cfg, &c, &again, None, store::now_ms()).unwrap();
        let h2 = auth::hash(j2.new_session.as_deref().unwrap());
        assert!(get(&cfg, &c, "p1", Some(&h2)).is_ok());
        let p = store::participant_by_code(&c, "p1").unwrap().unwrap();
        let new_key = reset_access(&c, p.id).unwrap();
        assert!(
            get(&cfg, &c, "p1", Some(&h2)).is_err(),
            "the reset ended the session"
        );
        assert!(
            join(&cfg, &c, &again, None, store::now_ms()).is_err(),
            "the old key is void"
        );
        let with_new = JoinRequest {
            resume_key: Some(new_key),
            ..again
        };
        assert!(join(&cfg, &c, &with_new, None, store::now_ms()).is_ok());
    }
}
