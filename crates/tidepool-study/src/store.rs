//! The SQLite store: participants, every click with its time and what it revealed, scenario
//! ends and survey answers. Parameterised SQL only; one connection behind a mutex, used by the
//! server's writer thread (which batches clicks into shared commits) and by exports.

use std::path::Path;
use std::sync::{Mutex, MutexGuard};
use std::time::{SystemTime, UNIX_EPOCH};

use rusqlite::{Connection, OptionalExtension, params};
use serde::{Deserialize, Serialize};
use tidepool_core::record::Recruitment;
use tidepool_core::{Cell, Sample};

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
                return Err(StudyError::Config(format!(
                    "the database runs study version {} from {}; {} differs. Give \
                     --new-study-version to start version {} (the export records each \
                     participant's version), restore the old file, or use another --db",
                    last.version,
                    what(last),
                    what(&now),
                    last.version + 1
                )));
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

    /// The schema version of the open database.
    pub fn schema_version(&self) -> Result<i64> {
        Ok(self
            .lock()
            .query_row("SELECT version FROM schema_version", [], |r| r.get(0))?)
    }
}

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

fn migrate(conn: &mut Connection) -> Result<()> {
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

fn order_col(r: &rusqlite::Row<'_>, i: usize) -> rusqlite::Result<crate::config::Order> {
    let text: String = r.get(i)?;
    crate::config::Order::from_name(&text).ok_or_else(|| {
        let e = format!("unknown order rule {text:?} (fixed, random, counterbalanced)");
        rusqlite::Error::FromSqlConversionFailure(i, rusqlite::types::Type::Text, e.into())
    })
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

/// How long a statement waits for another connection's lock before it fails.
pub(crate) const BUSY_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(5);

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

/// Clicks of a participant, of one scenario or all, ordered by scenario and seq.
pub(crate) fn clicks_of(
    conn: &Connection,
    participant: i64,
    scenario: Option<usize>,
) -> Result<Vec<ClickRow>> {
    let mut st = conn.prepare_cached(
        "SELECT scenario, seq, col, row, t_ms, revealed, suggestion FROM clicks \
         WHERE participant_id = ?1 AND (?2 IS NULL OR scenario = ?2) ORDER BY scenario, seq",
    )?;
    let rows = st.query_map(params![participant, scenario.map(|s| s as i64)], |r| {
        Ok(ClickRow {
            scenario: usize_col(r, 0)?,
            seq: usize_col(r, 1)?,
            cell: Cell::new(usize_col(r, 2)?, usize_col(r, 3)?),
            t_ms: r.get(4)?,
            revealed: json_col(r, 5)?,
            suggestion: match r.get::<_, Option<String>>(6)? {
                None => None,
                Some(_) => Some(json_col(r, 6)?),
            },
        })
    })?;
    Ok(rows.collect::<rusqlite::Result<_>>()?)
}

/// Number of stored clicks of a participant on one scenario.
pub(crate) fn click_count(conn: &Connection, participant: i64, scenario: usize) -> Result<usize> {
    let mut st = conn.prepare_cached(
        "SELECT COUNT(*) FROM clicks WHERE participant_id = ?1 AND scenario = ?2",
    )?;
    let n: i64 = st.query_row(params![participant, scenario as i64], |r| r.get(0))?;
    Ok(n as usize)
}

pub(crate) fn insert_click(conn: &Connection, participant: i64, c: &ClickRow) -> Result<()> {
    let revealed =
        serde_json::to_string(&c.revealed).map_err(|e| StudyError::Integrity(e.to_string()))?;
    let suggestion = c
        .suggestion
        .map(|s| serde_json::to_string(&s))
        .transpose()
        .map_err(|e| StudyError::Integrity(e.to_string()))?;
    conn.prepare_cached(
        "INSERT INTO clicks (participant_id, scenario, seq, col, row, t_ms, revealed, suggestion) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
    )?
    .execute(params![
        participant,
        c.scenario as i64,
        c.seq as i64,
        c.cell.col as i64,
        c.cell.row as i64,
        c.t_ms,
        revealed,
        suggestion
    ])?;
    Ok(())
}

pub(crate) fn insert_finish(
    conn: &Connection,
    participant: i64,
    scenario: usize,
    t_ms: i64,
) -> Result<()> {
    conn.execute(
        "INSERT INTO finishes (participant_id, scenario, t_ms) VALUES (?1, ?2, ?3)",
        params![participant, scenario as i64, t_ms],
    )?;
    Ok(())
}

pub(crate) fn finishes_of(conn: &Connection, participant: i64) -> Result<Vec<(usize, i64)>> {
    let mut st = conn.prepare(
        "SELECT scenario, t_ms FROM finishes WHERE participant_id = ?1 ORDER BY t_ms, scenario",
    )?;
    let rows = st.query_map([participant], |r| Ok((usize_col(r, 0)?, r.get(1)?)))?;
    Ok(rows.collect::<rusqlite::Result<_>>()?)
}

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
