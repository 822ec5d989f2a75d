//! The SQLite store: participants, every click with its time and what it revealed, scenario
//! ends and survey answers. Parameterised SQL only; one connection behind a mutex, used by the
//! server's writer thread (which batches clicks into shared commits) and by exports.
//!
//! This file holds the [`Store`] (opening, pragmas, snapshots, backups), the rows it hands
//! out and the column helpers the queries share. The schema and its migrations are in
//! `schema`; the queries are grouped by what they touch: `participants`, `sessions` (sessions
//! and resume keys), `runs` (clicks and scenario ends), `survey`, `versions` (the study files
//! served), `audit`, and `erasure` (a withdrawal's deletion and emptying the write-ahead log).

mod audit;
mod erasure;
mod participants;
mod runs;
mod schema;
mod sessions;
mod survey;
mod versions;

use std::path::Path;
use std::sync::{Mutex, MutexGuard};
use std::time::{SystemTime, UNIX_EPOCH};

use rusqlite::Connection;
use serde::{Deserialize, Serialize};
use tidepool_core::record::Recruitment;
use tidepool_core::{Cell, Sample};

use crate::error::{Result, StudyError};

use schema::migrate;

pub(crate) use audit::{audit, audit_log};
pub(crate) use erasure::{erase_wal, withdraw};
pub(crate) use participants::{
    all_participants, insert_participant, participant_by_code, participant_count, set_step,
};
pub(crate) use runs::{click_count, clicks_of, finishes_of, insert_click, insert_finish};
pub use schema::SCHEMA_VERSION;
pub(crate) use sessions::{
    delete_sessions, insert_session, resume_hash_of, session_participant, set_resume_hash,
};
pub(crate) use survey::{insert_survey, survey_of};
pub(crate) use versions::study_versions;

/// A cell with its value, as sent to the browser and stored with each click.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellValue {
    /// Column, 0 = west.
    pub col: usize,
    /// Row, 0 = south.
    pub row: usize,
    /// The revealed value.
    pub value: f64,
}

impl From<Sample> for CellValue {
    fn from(s: Sample) -> Self {
        CellValue {
            col: s.cell.col,
            row: s.cell.row,
            value: s.value,
        }
    }
}

impl From<CellValue> for Sample {
    fn from(c: CellValue) -> Self {
        Sample {
            cell: Cell::new(c.col, c.row),
            value: c.value,
        }
    }
}

/// One participant as stored, with the order and rules fixed when they joined.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParticipantRow {
    /// Row id; also 1 + the participant's ordinal (counterbalancing).
    pub id: i64,
    /// The code as entered.
    pub code: String,
    /// The optional name as entered.
    pub name: Option<String>,
    /// When they joined, ms since the Unix epoch.
    pub created_ms: i64,
    /// The order rule in force when they joined.
    pub order_kind: crate::config::Order,
    /// Their scenario ids in order (practice excluded).
    pub order: Vec<usize>,
    /// True when their flow begins with the practice field.
    pub practice: bool,
    /// Budget per scenario when they joined.
    pub budget: usize,
    /// Waypoint limit per scenario when they joined.
    pub max_waypoints: usize,
    /// Index into their flow (practice, then the order); the flow's length = at the survey.
    pub step: usize,
    /// When they submitted the survey.
    pub done_ms: Option<i64>,
    /// How they were recruited.
    pub recruitment: Recruitment,
    /// The study version they joined under (`None`: joined before study versions existed).
    pub study_version: Option<i64>,
    /// Their condition on each scenario of their flow (practice included), by scenario id.
    pub conditions: std::collections::BTreeMap<usize, String>,
    /// When they ticked the consent box (`None`: the study had no consent step).
    pub consent_ms: Option<i64>,
    /// When they withdrew or were deleted (their runs and answers are gone then).
    pub withdrawn_ms: Option<i64>,
    /// Who withdrew them: `participant` or `admin`.
    pub withdrawn_by: Option<String>,
}

impl ParticipantRow {
    /// Their condition on `scenario` (`unassisted` for rows from before conditions existed).
    pub fn condition(&self, scenario: usize) -> &str {
        self.conditions
            .get(&scenario)
            .map_or(crate::study_file::UNASSISTED, String::as_str)
    }

    /// The scenario ids they go through, the practice field (id 0) first when they have it.
    pub fn flow(&self) -> Vec<usize> {
        let practice = self.practice.then_some(crate::config::PRACTICE_ID);
        practice
            .into_iter()
            .chain(self.order.iter().copied())
            .collect()
    }
}

/// One stored click.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClickRow {
    /// Scenario id (0 = practice).
    pub scenario: usize,
    /// 1-based click number within the scenario.
    pub seq: usize,
    /// The waypoint.
    pub cell: Cell,
    /// Server time of the click, ms since the Unix epoch.
    pub t_ms: i64,
    /// The cells it revealed, with values, in travel order.
    pub revealed: Vec<CellValue>,
    /// In an assisted condition, the suggestion shown before this click.
    pub suggestion: Option<Suggestion>,
}

/// A planner's suggested next waypoint as an assisted participant saw it, and what they did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Suggestion {
    /// The suggested cell.
    pub col: usize,
    /// Its row.
    pub row: usize,
    /// True when the click went to the suggested cell.
    pub taken: bool,
    /// Time from the suggestion being ready (the previous click's answer) to this click, ms.
    pub decide_ms: i64,
    /// Time the planner took, microseconds.
    pub compute_us: u64,
}

/// A participant's survey answers as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurveyRow {
    /// "What was your strategy?"
    pub strategy: String,
    /// "Did your strategy change over the scenarios, and how?"
    pub changed: String,
    /// Chosen strategies from the fixed list.
    pub strategies: Vec<String>,
    /// Free text for "other".
    pub other: String,
    /// When it was submitted, ms since the Unix epoch.
    pub t_ms: i64,
    /// Every answer by question id (the study file's survey); the fields above repeat the
    /// paper's three questions, for the report's strategy groups.
    pub answers: crate::study_file::Answers,
}

/// One version of the study as the database keeps it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyVersion {
    /// 1, 2, ...
    pub version: i64,
    /// The study file as given on the command line, or `(built-in)`.
    pub source: String,
    /// SHA-256 of the file's bytes, hex (empty for the built-in study).
    pub hash: String,
    /// The file's text (empty for the built-in study).
    pub text: String,
    /// When it was first served.
    pub created_ms: i64,
}

/// One audit log entry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AuditEntry {
    /// When, ms since the Unix epoch.
    pub t_ms: i64,
    /// `withdrawn`, `deleted`, `study_version`.
    pub action: String,
    /// The participant's code, when it concerns one.
    pub code: Option<String>,
    /// What happened, in words.
    pub detail: String,
}

/// The study database.
pub struct Store {
    conn: Mutex<Connection>,
    /// The database file; `None` for an in-memory store.
    path: Option<std::path::PathBuf>,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Store")
    }
}

impl Store {
    /// Opens (creating and migrating) the database at `path`, in WAL mode with
    /// `synchronous = FULL`: a click is answered only after its commit reached the disk, so
    /// neither a killed server nor a power cut loses an acknowledged click.
    pub fn open(path: &Path) -> Result<Store> {
        let conn = Connection::open(path)?;
        let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
        if !mode.eq_ignore_ascii_case("wal") {
            return Err(StudyError::Config(format!(
                "{}: could not switch to WAL mode (got {mode})",
                path.display()
            )));
        }
        Store::setup(conn, Some(path.to_path_buf()))
    }

    /// A private in-memory database (tests, dry runs).
    pub fn open_in_memory() -> Result<Store> {
        Store::setup(Connection::open_in_memory()?, None)
    }

    fn setup(mut conn: Connection, path: Option<std::path::PathBuf>) -> Result<Store> {
        // secure_delete: deleted rows and freed pages are overwritten with zeros, so a
        // withdrawal leaves no readable bytes in the file; temp_store: sorts and statement
        // journals stay in memory, never in a temporary file.
        conn.execute_batch(
            "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON; \
             PRAGMA secure_delete = ON; PRAGMA temp_store = MEMORY;",
        )?;
        conn.busy_timeout(BUSY_TIMEOUT)?;
        let secure: i64 = conn.query_row("PRAGMA secure_delete", [], |r| r.get(0))?;
        if secure != 1 {
            return Err(StudyError::Config(
                "this SQLite build cannot overwrite deleted data (secure_delete)".into(),
            ));
        }
        migrate(&mut conn)?;
        // A WAL left by a killed server may still hold deleted pages: fold it in and empty it.
        // A reader may hold it (a server running while `export` opens the file): then the
        // server's writer empties it (it tries from its start until it succeeds).
        if let Err(e) = erase_wal(&conn, BUSY_TIMEOUT) {
            tracing::warn!("{e}");
        }
        Ok(Store {
            conn: Mutex::new(conn),
            path,
        })
    }

    /// Runs `f` in one read transaction, so everything it reads is one consistent snapshot
    /// (an export taken while people click agrees with itself). A file database is read on a
    /// connection of its own, so the server's writer goes on meanwhile (WAL readers do not
    /// block it); an in-memory one on the shared connection, between the writer's batches.
    pub fn snapshot<T>(&self, f: impl FnOnce(&Connection) -> Result<T>) -> Result<T> {
        match &self.path {
            Some(path) => {
                let mut conn = Connection::open_with_flags(
                    path,
                    rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY
                        | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
                )?;
                conn.busy_timeout(BUSY_TIMEOUT)?;
                let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Deferred)?;
                let out = f(&tx)?;
                tx.commit()?;
                Ok(out)
            }
            None => {
                let mut conn = self.lock();
                let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Deferred)?;
                let out = f(&tx)?;
                tx.commit()?;
                Ok(out)
            }
        }
    }

    /// The connection, for one unit of work; a panic elsewhere does not lock the study out,
    /// because an unfinished transaction is rolled back when it is dropped.
    pub(crate) fn lock(&self) -> MutexGuard<'_, Connection> {
        self.conn.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Every participant, in joining order.
    pub fn participants(&self) -> Result<Vec<ParticipantRow>> {
        all_participants(&self.lock())
    }

    /// Every click of participant `id`, by scenario then sequence number.
    pub fn clicks(&self, participant: i64) -> Result<Vec<ClickRow>> {
        clicks_of(&self.lock(), participant, None)
    }

    /// When participant `id` finished each scenario: (scenario, ms).
    pub fn finishes(&self, participant: i64) -> Result<Vec<(usize, i64)>> {
        finishes_of(&self.lock(), participant)
    }

    /// The survey answers of participant `id`, if submitted.
    pub fn survey(&self, participant: i64) -> Result<Option<SurveyRow>> {
        survey_of(&self.lock(), participant)
    }

    /// Every study version the database has served, oldest first.
    pub fn study_versions(&self) -> Result<Vec<StudyVersion>> {
        study_versions(&self.lock())
    }

    /// The audit log (withdrawals, deletions, new study versions), oldest first.
    pub fn audit_log(&self) -> Result<Vec<AuditEntry>> {
        audit_log(&self.lock())
    }

    /// The schema version of the open database.
    pub fn schema_version(&self) -> Result<i64> {
        Ok(self
            .lock()
            .query_row("SELECT version FROM schema_version", [], |r| r.get(0))?)
    }
}

/// Milliseconds since the Unix epoch, now.
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

fn usize_col(r: &rusqlite::Row<'_>, i: usize) -> rusqlite::Result<usize> {
    let v: i64 = r.get(i)?;
    usize::try_from(v).map_err(|_| rusqlite::Error::IntegralValueOutOfRange(i, v))
}

fn json_col<T: serde::de::DeserializeOwned>(
    r: &rusqlite::Row<'_>,
    i: usize,
) -> rusqlite::Result<T> {
    let text: String = r.get(i)?;
    serde_json::from_str(&text).map_err(|e| {
        rusqlite::Error::FromSqlConversionFailure(i, rusqlite::types::Type::Text, Box::new(e))
    })
}

/// How long a statement waits for another connection's lock before it fails.
pub(crate) const BUSY_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(5);

/// Copies the database at `db` into a new file `out` while it may be in use (`VACUUM INTO`
/// reads one snapshot, so a running server's writer is not stopped and the copy is
/// consistent). `out` must not exist.
pub fn backup(db: &Path, out: &Path) -> Result<()> {
    if out.exists() {
        return Err(StudyError::Config(format!(
            "{}: already exists; a backup never overwrites a file",
            out.display()
        )));
    }
    if !db.exists() {
        return Err(StudyError::Config(format!(
            "{}: no such study database",
            db.display()
        )));
    }
    let conn = Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)?;
    conn.busy_timeout(BUSY_TIMEOUT)?;
    let target = out.to_str().ok_or_else(|| {
        StudyError::Config(format!("{}: the path is not valid UTF-8", out.display()))
    })?;
    conn.execute("VACUUM INTO ?1", [target])?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a snapshot reads is one consistent state: a commit made meanwhile (the writer
    /// going on during an export) is not seen half-way through.
    #[test]
    fn a_snapshot_does_not_see_commits_made_while_it_reads() {
        let dir = std::env::temp_dir().join(format!("tidepool-snap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.sqlite");
        let _ = std::fs::remove_file(&path);
        let store = Store::open(&path).unwrap();
        let add = |code: &str| {
            store
                .lock()
                .execute(
                    "INSERT INTO participants (code, created_ms, order_kind, scenario_order, \
                     practice, budget, max_waypoints) VALUES (?1, 0, 'fixed', '[1]', 0, 190, 1000)",
                    [code],
                )
                .unwrap();
        };
        add("a");
        let (first, second) = store
            .snapshot(|conn| {
                let first = all_participants(conn)?.len();
                add("b"); // committed by the writer's connection meanwhile
                let second = all_participants(conn)?.len();
                Ok((first, second))
            })
            .unwrap();
        assert_eq!((first, second), (1, 1));
        assert_eq!(store.participants().unwrap().len(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn open_creates_migrates_and_reopens_in_wal_mode() {
        let dir = std::env::temp_dir().join(format!("tidepool-store-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.sqlite");
        let _ = std::fs::remove_file(&path);
        {
            let s = Store::open(&path).unwrap();
            assert_eq!(s.schema_version().unwrap(), SCHEMA_VERSION);
            let c = s.lock();
            let mode: String = c
                .query_row("PRAGMA journal_mode", [], |r| r.get(0))
                .unwrap();
            assert_eq!(mode, "wal");
            let sync: i64 = c.query_row("PRAGMA synchronous", [], |r| r.get(0)).unwrap();
            assert_eq!(sync, 2, "FULL");
        }
        let s = Store::open(&path).unwrap();
        assert_eq!(s.schema_version().unwrap(), SCHEMA_VERSION);
        s.lock()
            .execute("UPDATE schema_version SET version = 99", [])
            .unwrap();
        drop(s);
        let e = Store::open(&path).unwrap_err().to_string();
        assert!(e.contains("schema version 99"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
