//! The study versions the database has served: each study file kept with its hash, and the
//! rule that decides which version a server's study file runs as.

use rusqlite::{Connection, params};

use crate::error::{Result, StudyError};

use super::audit::audit;
use super::{Store, StudyVersion, now_ms};

impl Store {
    /// The study version `source` (a name and the file's text; `None` for the built-in study)
    /// runs as: the latest version when it holds the same file, a new version when the
    /// database has none yet or when `new_version` allows it; otherwise an error that says
    /// what differs and how to go on.
    pub fn register_study(&self, source: Option<(&str, &str)>, new_version: bool) -> Result<i64> {
        use sha2::{Digest, Sha256};
        let (name, text, hash) = match source {
            Some((name, text)) => {
                let h = Sha256::digest(text.as_bytes());
                let hex: String = h.iter().map(|b| format!("{b:02x}")).collect();
                (name.to_string(), text.to_string(), hex)
            }
            None => ("(built-in)".to_string(), String::new(), String::new()),
        };
        let mut conn = self.lock();
        let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
        let versions = study_versions(&tx)?;
        if let Some(last) = versions.last() {
            if last.hash == hash {
                return Ok(last.version);
            }
            if !new_version {
                let what = |v: &StudyVersion| {
                    if v.hash.is_empty() {
                        "the built-in study".to_string()
                    } else {
                        format!("{} (SHA-256 {})", v.source, &v.hash[..12])
                    }
                };
                let now = StudyVersion {
                    version: 0,
                    source: name,
                    hash,
                    text: String::new(),
                    created_ms: 0,
                };
                return Err(StudyError::StudyChanged {
                    version: last.version,
                    was: what(last),
                    now: what(&now),
                });
            }
        }
        let version = versions.last().map_or(1, |v| v.version + 1);
        tx.execute(
            "INSERT INTO study_versions (version, source, hash, text, created_ms) \
             VALUES (?1, ?2, ?3, ?4, ?5)",
            params![version, name, hash, text, now_ms()],
        )?;
        audit(
            &tx,
            "study_version",
            None,
            &format!("version {version} from {name}"),
        )?;
        tx.commit()?;
        Ok(version)
    }
}

/// Every study version, oldest first.
pub(crate) fn study_versions(conn: &Connection) -> Result<Vec<StudyVersion>> {
    let mut st = conn.prepare(
        "SELECT version, source, hash, text, created_ms FROM study_versions ORDER BY version",
    )?;
    let rows = st.query_map([], |r| {
        Ok(StudyVersion {
            version: r.get(0)?,
            source: r.get(1)?,
            hash: r.get(2)?,
            text: r.get(3)?,
            created_ms: r.get(4)?,
        })
    })?;
    Ok(rows.collect::<rusqlite::Result<_>>()?)
}
