//! The schema, one text a version, and the migrations that bring an older database up to
//! [`SCHEMA_VERSION`] on open (a database newer than this program is refused).

use rusqlite::{Connection, OptionalExtension};

use crate::error::{Result, StudyError};

/// The schema version this code writes; older databases are migrated on open.
pub const SCHEMA_VERSION: i64 = 4;

const SCHEMA_V1: &str = "
CREATE TABLE participants (
    id            INTEGER PRIMARY KEY,
    code          TEXT NOT NULL UNIQUE,
    name          TEXT,
    created_ms    INTEGER NOT NULL,
    order_kind    TEXT NOT NULL,
    scenario_order TEXT NOT NULL,
    practice      INTEGER NOT NULL,
    budget        INTEGER NOT NULL,
    max_waypoints INTEGER NOT NULL,
    step          INTEGER NOT NULL DEFAULT 0,
    done_ms       INTEGER
);
CREATE TABLE clicks (
    participant_id INTEGER NOT NULL REFERENCES participants(id),
    scenario      INTEGER NOT NULL,
    seq           INTEGER NOT NULL,
    col           INTEGER NOT NULL,
    row           INTEGER NOT NULL,
    t_ms          INTEGER NOT NULL,
    revealed      TEXT NOT NULL,
    PRIMARY KEY (participant_id, scenario, seq)
) WITHOUT ROWID;
CREATE TABLE finishes (
    participant_id INTEGER NOT NULL REFERENCES participants(id),
    scenario      INTEGER NOT NULL,
    t_ms          INTEGER NOT NULL,
    PRIMARY KEY (participant_id, scenario)
) WITHOUT ROWID;
CREATE TABLE surveys (
    participant_id INTEGER PRIMARY KEY REFERENCES participants(id),
    strategy      TEXT NOT NULL,
    changed       TEXT NOT NULL,
    strategies    TEXT NOT NULL,
    other         TEXT NOT NULL,
    t_ms          INTEGER NOT NULL
);
";

/// Version 2 (issue 8): sessions are keyed by the hash of a random secret, each participant
/// has the hash of a resume key, and how they were recruited is kept with them.
const SCHEMA_V2: &str = "
ALTER TABLE participants ADD COLUMN resume_hash BLOB;
ALTER TABLE participants ADD COLUMN recruited_via TEXT NOT NULL DEFAULT 'form';
ALTER TABLE participants ADD COLUMN study_id TEXT;
ALTER TABLE participants ADD COLUMN session_id TEXT;
CREATE TABLE sessions (
    secret_hash    BLOB PRIMARY KEY,
    participant_id INTEGER NOT NULL REFERENCES participants(id),
    created_ms     INTEGER NOT NULL
) WITHOUT ROWID;
CREATE INDEX sessions_by_participant ON sessions(participant_id);
";

/// Version 3 (issue 12): the study file of each study version, kept with its hash; per
/// participant their version, conditions, consent and withdrawal; survey answers by question
/// id; per click the suggestion an assisted participant was shown; an audit log.
const SCHEMA_V3: &str = "
CREATE TABLE study_versions (
    version    INTEGER PRIMARY KEY,
    source     TEXT NOT NULL,
    hash       TEXT NOT NULL,
    text       TEXT NOT NULL,
    created_ms INTEGER NOT NULL
);
ALTER TABLE participants ADD COLUMN study_version INTEGER;
ALTER TABLE participants ADD COLUMN conditions TEXT NOT NULL DEFAULT '{}';
ALTER TABLE participants ADD COLUMN consent_ms INTEGER;
ALTER TABLE participants ADD COLUMN withdrawn_ms INTEGER;
ALTER TABLE participants ADD COLUMN withdrawn_by TEXT;
ALTER TABLE surveys ADD COLUMN answers TEXT NOT NULL DEFAULT '{}';
ALTER TABLE clicks ADD COLUMN suggestion TEXT;
CREATE TABLE audit (
    t_ms           INTEGER NOT NULL,
    action         TEXT NOT NULL,
    participant_id INTEGER,
    code           TEXT,
    detail         TEXT NOT NULL
);
";

/// Version 4 (issue 24): no tables change; deleted bytes are overwritten from now on
/// (`secure_delete`), and the file is rebuilt once on migration ([`migrate`] runs `VACUUM`)
/// so that what earlier withdrawals deleted is gone from its free space too.
const SCHEMA_V4: &str = "";

/// The schema version the database records, `None` for a new database.
fn stored_version(conn: &Connection) -> Result<Option<i64>> {
    let has_table: bool = conn.query_row(
        "SELECT count(*) > 0 FROM sqlite_master WHERE name = 'schema_version'",
        [],
        |r| r.get(0),
    )?;
    if !has_table {
        return Ok(None);
    }
    Ok(conn
        .query_row("SELECT version FROM schema_version", [], |r| r.get(0))
        .optional()?)
}

pub(super) fn migrate(conn: &mut Connection) -> Result<()> {
    // Bytes deleted before secure_delete was on (schema 3 and older) may sit in free pages
    // and in the free space of live pages: rebuild the file first, and record the new
    // version only once that has worked (a failed rebuild is tried again at the next open).
    if stored_version(conn)?.is_some_and(|v| (1..=3).contains(&v)) {
        conn.execute_batch("VACUUM")?;
    }
    let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
    let version = stored_version(&tx)?;
    match version {
        None => {
            tx.execute_batch(
                "CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)",
            )?;
            for sql in [SCHEMA_V1, SCHEMA_V2, SCHEMA_V3, SCHEMA_V4] {
                tx.execute_batch(sql)?;
            }
            tx.execute(
                "INSERT INTO schema_version (version) VALUES (?1)",
                [SCHEMA_VERSION],
            )?;
        }
        Some(v @ 1..=3) => {
            let steps = [SCHEMA_V2, SCHEMA_V3, SCHEMA_V4];
            for sql in &steps[(v - 1) as usize..] {
                tx.execute_batch(sql)?;
            }
            tx.execute("UPDATE schema_version SET version = ?1", [SCHEMA_VERSION])?;
        }
        Some(v) if v == SCHEMA_VERSION => {}
        Some(v) => {
            return Err(StudyError::Config(format!(
                "the database has schema version {v}; this program knows 1..={SCHEMA_VERSION}"
            )));
        }
    }
    tx.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::Store;

    /// A database of schema 3 kept what earlier withdrawals deleted in its free space (no
    /// secure_delete then): opening it with this version rebuilds the file, and the bytes go.
    #[test]
    fn migrating_from_schema_3_removes_bytes_deleted_before() {
        let dir = std::env::temp_dir().join(format!("tidepool-scrub-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.sqlite");
        let _ = std::fs::remove_file(&path);
        let needle = "Bartholomew Fennimore-Quayle";
        drop(Store::open(&path).unwrap());
        {
            // As version 3 did it: a name stored, then deleted without overwriting.
            let c = Connection::open(&path).unwrap();
            c.execute_batch("PRAGMA secure_delete = OFF; UPDATE schema_version SET version = 3")
                .unwrap();
            for (code, name) in [("p1", "Kept"), ("p2", needle)] {
                c.execute(
                    "INSERT INTO participants (code, name, created_ms, order_kind, \
                     scenario_order, practice, budget, max_waypoints) \
                     VALUES (?1, ?2, 0, 'fixed', '[1]', 0, 190, 40)",
                    [code, name],
                )
                .unwrap();
            }
            c.execute("DELETE FROM participants WHERE code = 'p2'", [])
                .unwrap();
            let _: (i64, i64, i64) = c
                .query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?))
                })
                .unwrap();
        }
        let raw = || std::fs::read(&path).unwrap();
        let holds = |b: &[u8]| b.windows(needle.len()).any(|w| w == needle.as_bytes());
        assert!(holds(&raw()), "version 3 left the deleted name in the file");
        let s = Store::open(&path).unwrap();
        assert_eq!(s.schema_version().unwrap(), SCHEMA_VERSION);
        assert_eq!(s.participants().unwrap().len(), 1);
        drop(s);
        assert!(!holds(&raw()), "the deleted name survived the migration");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
