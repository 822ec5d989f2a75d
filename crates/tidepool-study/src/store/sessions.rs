//! Queries on what lets a browser act for a participant: their sessions (stored by the hash
//! of each secret) and the hash of their resume key.

use rusqlite::{Connection, OptionalExtension, params};

use crate::error::Result;

/// The participant row id whose session secret hashes to `h`, if that session was opened
/// after `since_ms` (older sessions have expired, as their cookies have).
pub(crate) fn session_participant(
    conn: &Connection,
    h: &[u8; 32],
    since_ms: i64,
) -> Result<Option<i64>> {
    Ok(conn
        .prepare_cached(
            "SELECT participant_id FROM sessions WHERE secret_hash = ?1 AND created_ms > ?2",
        )?
        .query_row(params![&h[..], since_ms], |r| r.get(0))
        .optional()?)
}

/// Ends every session of participant `id` (their browsers must resume with the key).
pub(crate) fn delete_sessions(conn: &Connection, id: i64) -> Result<usize> {
    Ok(conn.execute("DELETE FROM sessions WHERE participant_id = ?1", [id])?)
}

/// Stores a new session (by the hash of its secret) for participant `id`.
pub(crate) fn insert_session(conn: &Connection, id: i64, h: &[u8; 32], now: i64) -> Result<()> {
    conn.execute(
        "INSERT INTO sessions (secret_hash, participant_id, created_ms) VALUES (?1, ?2, ?3)",
        params![&h[..], id, now],
    )?;
    Ok(())
}

/// The hash of participant `id`'s resume key, if they have one.
pub(crate) fn resume_hash_of(conn: &Connection, id: i64) -> Result<Option<Vec<u8>>> {
    Ok(conn.query_row(
        "SELECT resume_hash FROM participants WHERE id = ?1",
        [id],
        |r| r.get(0),
    )?)
}

/// Sets participant `id`'s resume key hash (a new key replaces the old one).
pub(crate) fn set_resume_hash(conn: &Connection, id: i64, h: &[u8; 32]) -> Result<()> {
    conn.execute(
        "UPDATE participants SET resume_hash = ?2 WHERE id = ?1",
        params![id, &h[..]],
    )?;
    Ok(())
}
