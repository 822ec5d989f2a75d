//! The mission's state on disk: one SQLite database (WAL, `synchronous = FULL`) with the
//! setup, the area and every batch with the answer sent for it. A batch is committed before
//! its answer leaves, so whatever a vehicle was told survives a kill; the planner's state is
//! rebuilt by feeding the batches again (the pilot is deterministic).

use std::path::Path;

use rusqlite::{Connection, OptionalExtension, params};
use tidepool_core::path::Fix;
use tidepool_core::pilot::PilotSetup;

use crate::{PilotError, Result};

/// The schema's version, kept in `PRAGMA user_version`.
const VERSION: i64 = 1;

const SCHEMA: &str = "
CREATE TABLE mission (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    setup TEXT NOT NULL,
    area_name TEXT NOT NULL,
    area_csv TEXT NOT NULL,
    token_sha256 TEXT NOT NULL,
    created_unix INTEGER NOT NULL
);
CREATE TABLE batches (
    seq INTEGER PRIMARY KEY,
    rows TEXT NOT NULL,
    answer TEXT NOT NULL,
    received_unix INTEGER NOT NULL
);
";

/// The mission row: what the pilot was started with.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionRow {
    /// The planner, its settings, the rules.
    pub setup: PilotSetup,
    /// Where the area came from (a file name, for messages).
    pub area_name: String,
    /// The area as a field file (its grid and land).
    pub area_csv: String,
    /// SHA-256 of the access token, hex.
    pub token_sha256: String,
}

/// One batch as received and answered.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchRow {
    /// Its number, 1, 2, ...
    pub seq: u64,
    /// The rows, as logged.
    pub rows: Vec<Fix>,
    /// The answer sent (JSON).
    pub answer: String,
}

/// The open database.
pub struct Store {
    conn: Connection,
}

fn now_unix() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

fn pragmas(conn: &Connection) -> Result<()> {
    let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("wal") {
        return Err(PilotError::Internal(format!(
            "the database would not use WAL (journal mode {mode})"
        )));
    }
    conn.execute_batch("PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;")?;
    Ok(())
}

impl Store {
    /// Creates the database at `path` for a new mission; refuses an existing file.
    pub fn create(path: &Path, mission: &MissionRow) -> Result<Store> {
        if path.exists() {
            return Err(PilotError::Internal(format!(
                "{} exists already",
                path.display()
            )));
        }
        let mut conn = Connection::open(path)?;
        pragmas(&conn)?;
        let tx = conn.transaction()?;
        tx.execute_batch(SCHEMA)?;
        tx.execute_batch(&format!("PRAGMA user_version = {VERSION}"))?;
        let setup = serde_json::to_string(&mission.setup)
            .map_err(|e| PilotError::Internal(e.to_string()))?;
        tx.execute(
            "INSERT INTO mission (id, setup, area_name, area_csv, token_sha256, created_unix) \
             VALUES (1, ?1, ?2, ?3, ?4, ?5)",
            params![
                setup,
                mission.area_name,
                mission.area_csv,
                mission.token_sha256,
                now_unix()
            ],
        )?;
        tx.commit()?;
        Ok(Store { conn })
    }

    /// Opens the database of a mission under way: its mission row and its batches in order.
    pub fn open(path: &Path) -> Result<(Store, MissionRow, Vec<BatchRow>)> {
        let conn = Connection::open(path)?;
        pragmas(&conn)?;
        let version: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
        if version != VERSION {
            return Err(PilotError::Internal(format!(
                "{}: schema version {version}, this tidepool reads {VERSION}",
                path.display()
            )));
        }
        let row = conn
            .query_row(
                "SELECT setup, area_name, area_csv, token_sha256 FROM mission WHERE id = 1",
                [],
                |r| Ok((r.get::<_, String>(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
            )
            .optional()?;
        let Some((setup, area_name, area_csv, token_sha256)) = row else {
            return Err(PilotError::Internal(format!(
                "{}: no mission in it",
                path.display()
            )));
        };
        let setup: PilotSetup = serde_json::from_str(&setup)
            .map_err(|e| PilotError::Internal(format!("{}: setup: {e}", path.display())))?;
        let mut batches = Vec::new();
        {
            let mut stmt = conn.prepare("SELECT seq, rows, answer FROM batches ORDER BY seq")?;
            let mut q = stmt.query([])?;
            while let Some(r) = q.next()? {
                let seq: i64 = r.get(0)?;
                let rows: String = r.get(1)?;
                let rows: Vec<Fix> = serde_json::from_str(&rows).map_err(|e| {
                    PilotError::Internal(format!("{}: batch {seq}: {e}", path.display()))
                })?;
                batches.push(BatchRow {
                    seq: seq as u64,
                    rows,
                    answer: r.get(2)?,
                });
            }
        }
        for (k, b) in batches.iter().enumerate() {
            if b.seq != k as u64 + 1 {
                return Err(PilotError::Internal(format!(
                    "{}: batch {} follows batch {k}",
                    path.display(),
                    b.seq
                )));
            }
        }
        let mission = MissionRow {
            setup,
            area_name,
            area_csv,
            token_sha256,
        };
        Ok((Store { conn }, mission, batches))
    }

    /// Stores batch `seq` with its answer, durably, before the answer is sent.
    pub fn append(&mut self, seq: u64, rows: &[Fix], answer: &str) -> Result<()> {
        let rows = serde_json::to_string(rows).map_err(|e| PilotError::Internal(e.to_string()))?;
        self.conn.execute(
            "INSERT INTO batches (seq, rows, answer, received_unix) VALUES (?1, ?2, ?3, ?4)",
            params![seq as i64, rows, answer, now_unix()],
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tidepool_core::path::MissionConfig;
    use tidepool_core::planner::{PlannerKind, PlannerOpts};

    #[test]
    fn batches_survive_a_reopen_in_order_with_their_answers() {
        let dir = std::env::temp_dir().join(format!("tidepool-pilot-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("pilot.sqlite");
        let mission = MissionRow {
            setup: PilotSetup {
                scenario: 2,
                planner: PlannerKind::Mi.into(),
                opts: PlannerOpts::default(),
                mission: MissionConfig::default(),
                seed: 9,
                max_speed_m_s: 3.0,
            },
            area_name: "area.csv".into(),
            area_csv: "cols,rows\n".into(),
            token_sha256: "ab".into(),
        };
        let fix = Fix {
            t: 1.5,
            lon: -4.1234567890123,
            lat: 48.1,
            value: 0.1 + 0.2,
        };
        {
            let mut s = Store::create(&path, &mission).unwrap();
            s.append(1, &[], "{\"seq\":1}").unwrap();
            s.append(2, &[fix, fix], "{\"seq\":2}").unwrap();
            assert!(s.append(2, &[fix], "x").is_err(), "a batch is stored once");
        }
        assert!(Store::create(&path, &mission).is_err());
        let (_, m, b) = Store::open(&path).unwrap();
        assert_eq!(m, mission);
        assert_eq!(b.len(), 2);
        assert_eq!(b[1].rows, vec![fix, fix], "floats round-trip exactly");
        assert_eq!(b[1].answer, "{\"seq\":2}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
