//! One vehicle mission under way: the [`Pilot`] and its [`Store`], the answers as the API
//! sends them, and the files a field team reads (the run record, the mission in the ground
//! stations' formats, the log). The HTTP layer and the one-shot command both call this.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use sha2::{Digest, Sha256};
use tidepool_core::io::{
    MissionFormat, MissionOut, MissionSettings, field_csv, parse_field_csv, write_run_files,
};
use tidepool_core::path::{Fix, within};
use tidepool_core::pilot::{Answer, Pilot, PilotSetup};
use tidepool_core::planner::Robot;
use tidepool_core::record::RunRecord;
use tidepool_core::{Cell, Error, Field, Grid};

use tidepool_external::build_planner;

use crate::store::{BatchRow, MissionRow, Store};
use crate::{PilotError, Result};

/// The database's file name inside the mission's folder.
pub const DATABASE: &str = "pilot.sqlite";
/// The access token's file name inside the mission's folder (owner-only).
pub const TOKEN_FILE: &str = "token";

/// The answer to a batch as sent, and whether it was a repeat of one applied before.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// The JSON body.
    pub body: String,
    /// True when the batch had been applied already (the stored answer, nothing changed).
    pub repeated: bool,
}

/// The lock file's name inside the mission's folder: one pilot per folder at a time.
pub const LOCK_FILE: &str = "lock";

/// Takes the folder's lock for the life of the returned file; an error naming the folder
/// when another pilot holds it.
fn lock(dir: &Path) -> Result<fs::File> {
    let path = dir.join(LOCK_FILE);
    let f = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| PilotError::io(&path, e))?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(fs::TryLockError::WouldBlock) => Err(PilotError::Bad(Error::invalid(
            "state",
            format!(
                "another pilot is running on {} (it holds {LOCK_FILE})",
                dir.display()
            ),
        ))),
        Err(fs::TryLockError::Error(e)) => Err(PilotError::io(&path, e)),
    }
}

/// Writes `text` to `path` readable by its owner only, through a temporary file renamed
/// over it.
fn write_private(path: &Path, text: &str) -> Result<()> {
    use std::os::unix::fs::OpenOptionsExt as _;
    let tmp = path.with_extension("tmp");
    let _ = fs::remove_file(&tmp);
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(&tmp)
        .map_err(|e| PilotError::io(&tmp, e))?;
    f.write_all(text.as_bytes())
        .and_then(|()| f.sync_all())
        .map_err(|e| PilotError::io(&tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| PilotError::io(path, e))
}

/// A mission under way.
pub struct Service {
    /// Held for the service's life: no second pilot on the folder.
    _lock: fs::File,
    dir: PathBuf,
    store: Store,
    row: MissionRow,
    area: Field,
    pilot: Pilot,
    batches: Vec<BatchRow>,
    settings: MissionSettings,
}

fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .fold(String::new(), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

fn cell_json(grid: &Grid, c: Cell) -> Value {
    let [lon, lat] = grid.lonlat(c);
    json!({"col": c.col, "row": c.row, "lon": lon, "lat": lat})
}

impl Service {
    /// Starts a new mission in `dir` (created if missing; refused if it holds one) over
    /// `area` planned as `setup`; returns the service and the access token, which is also
    /// written to `dir/token`, readable by its owner only.
    pub fn create(
        dir: &Path,
        area: Field,
        area_name: &str,
        setup: PilotSetup,
    ) -> Result<(Service, String)> {
        let pilot = new_pilot(&area, &setup).map_err(PilotError::Bad)?;
        fs::create_dir_all(dir).map_err(|e| PilotError::io(dir, e))?;
        let held = lock(dir)?;
        let db = dir.join(DATABASE);
        if db.exists() {
            return Err(PilotError::Bad(Error::invalid(
                "state",
                format!("{} holds a mission already", dir.display()),
            )));
        }
        let mut bytes = [0u8; 24];
        getrandom::fill(&mut bytes).map_err(|e| PilotError::Internal(e.to_string()))?;
        let token = bytes.iter().fold(String::new(), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        });
        let row = MissionRow {
            setup,
            area_name: area_name.to_string(),
            area_csv: field_csv(&area),
            token_sha256: sha256_hex(&token),
        };
        // The token first: a database is never without the token that opens it.
        write_private(&dir.join(TOKEN_FILE), &format!("{token}\n"))?;
        let store = Store::create(&db, &row).inspect_err(|_| {
            let _ = fs::remove_file(&db);
        })?;
        let s = Service::with(held, dir, store, row, area, pilot, Vec::new());
        Ok((s, token))
    }

    /// True when `dir` holds a mission.
    pub fn exists(dir: &Path) -> bool {
        dir.join(DATABASE).exists()
    }

    /// The service over a mission's parts, its files flown at the area's defaults
    /// ([`MissionSettings::default_for`]).
    fn with(
        lock: fs::File,
        dir: &Path,
        store: Store,
        row: MissionRow,
        area: Field,
        pilot: Pilot,
        batches: Vec<BatchRow>,
    ) -> Service {
        let settings = MissionSettings::default_for(area.grid());
        Service {
            _lock: lock,
            dir: dir.to_path_buf(),
            store,
            row,
            area,
            pilot,
            batches,
            settings,
        }
    }

    /// Resumes the mission in `dir`: feeds its batches to a fresh pilot and checks that
    /// every answer is the one sent then (an error if not: the planner has changed). A
    /// mission planned by a command (`exec:CMD`) resumes only when `asked` names that
    /// planner: a folder from elsewhere never starts a command its user did not give.
    pub fn open(dir: &Path, asked: Option<&Robot>) -> Result<Service> {
        let held = lock(dir)?;
        let db = dir.join(DATABASE);
        let (store, row, batches) = Store::open(&db)?;
        let stored = &row.setup.planner;
        if matches!(stored, Robot::External(_)) && asked != Some(stored) {
            return Err(PilotError::Bad(Error::invalid(
                "planner",
                format!(
                    "{} holds a mission planned by the command {:?}, which runs as you; \
                     to resume it give --planner {:?}",
                    dir.display(),
                    stored.name(),
                    stored.name()
                ),
            )));
        }
        let area = parse_field_csv(&row.area_csv, &row.area_name)
            .map_err(|e| PilotError::Internal(format!("{}: the area: {e}", db.display())))?;
        let pilot = replay(&area, &row.setup, &batches).map_err(|e| match e {
            PilotError::Internal(m) => PilotError::Internal(format!("{}: {m}", db.display())),
            e => e,
        })?;
        Ok(Service::with(held, dir, store, row, area, pilot, batches))
    }

    /// How the mission files are flown (altitude, speed, acceptance, home; at first
    /// [`MissionSettings::default_for`] the area), and writes the mission's files with them.
    pub fn set_settings(&mut self, settings: MissionSettings) -> Result<()> {
        self.settings = settings;
        self.write_files(true)
    }

    /// The setup the mission was started with.
    pub fn setup(&self) -> &PilotSetup {
        &self.row.setup
    }

    /// The area's name (where it was read from).
    pub fn area_name(&self) -> &str {
        &self.row.area_name
    }

    /// The area.
    pub fn area(&self) -> &Field {
        &self.area
    }

    /// The mission's folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Batches applied.
    pub fn batches(&self) -> usize {
        self.batches.len()
    }

    /// The SHA-256 of the mission's access token, hex (see [`token_matches`]).
    pub fn token_sha256(&self) -> &str {
        &self.row.token_sha256
    }

    /// Applies batch `seq` (1, 2, ... in order) of `rows`; `error` names a refused row. A
    /// batch applied before gets its stored answer again (`repeated`) when its rows are the
    /// same, and a conflict when they differ; a batch out of order is a conflict; a refused
    /// batch changes nothing. The answer is sent only after the batch is committed.
    pub fn apply(
        &mut self,
        seq: u64,
        rows: Vec<Fix>,
        error: &dyn Fn(usize, String) -> Error,
    ) -> Result<Reply> {
        let next = self.batches.len() as u64 + 1;
        if seq == 0 {
            return Err(PilotError::Conflict(format!(
                "seq 0: batches are numbered from 1; the next is {next}"
            )));
        }
        if seq < next {
            let stored = &self.batches[seq as usize - 1];
            if stored.rows == rows {
                return Ok(Reply {
                    body: stored.answer.clone(),
                    repeated: true,
                });
            }
            return Err(PilotError::Conflict(format!(
                "batch {seq} was applied already, with other rows; the next is {next}"
            )));
        }
        if seq > next {
            return Err(PilotError::Conflict(format!(
                "batch {seq} sent before batch {next}: batches are applied once, in order"
            )));
        }
        self.pilot
            .check_with(&rows, error)
            .map_err(PilotError::Bad)?;
        let answer = match self.pilot.step(&rows) {
            Ok(a) => a,
            Err(e) => {
                self.rebuild()?;
                return Err(PilotError::Internal(format!("the planner failed: {e}")));
            }
        };
        let body = answer_json(&self.pilot, &answer);
        if let Err(e) = self.store.append(seq, &rows, &body) {
            self.rebuild()?;
            return Err(e);
        }
        self.batches.push(BatchRow {
            seq,
            rows,
            answer: body.clone(),
        });
        if let Err(e) = self.append_log().and_then(|()| self.write_files(false)) {
            // The batch is committed and answered; the files are made again next time.
            tracing::warn!(error = %e, "writing the mission's files");
        }
        Ok(Reply {
            body,
            repeated: false,
        })
    }

    /// A fresh pilot fed the stored batches (after a failure left the live one ahead).
    fn rebuild(&mut self) -> Result<()> {
        self.pilot = replay(&self.area, &self.row.setup, &self.batches)?;
        Ok(())
    }

    /// The mission's state: setup, grid, progress and the waypoints sent.
    pub fn status(&self) -> Value {
        let m = self.pilot.mission();
        let g = m.grid();
        let s = &self.row.setup;
        let waypoints: Vec<Value> = m
            .waypoints()
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                let mut v = cell_json(g, c);
                v["step"] = json!(k + 1);
                v
            })
            .collect();
        json!({
            "planner": s.planner.name(),
            "scenario": s.scenario,
            "seed": s.seed,
            "area": self.row.area_name,
            "budget": m.config().budget,
            "budget_m": m.config().budget_m,
            "travelled_m": m.travelled_m(),
            "metres_left": m.view().metres_left,
            "max_waypoints": s.mission.max_waypoints,
            "max_speed_m_s": s.max_speed_m_s,
            "grid": {"cols": g.cols(), "rows": g.rows(), "dx_m": g.dx_m(), "dy_m": g.dy_m(),
                "lon0": g.lon0(), "lat0": g.lat0(), "land_cells": self.area.land_count()},
            "start": cell_json(g, m.start()),
            "batches": self.batches.len(),
            "next_seq": self.batches.len() + 1,
            "samples": m.samples().len(),
            "budget_left": m.budget_left(),
            "position": cell_json(g, m.position()),
            "waypoints": waypoints,
            "done": m.is_done(),
        })
    }

    /// The run so far as a run record (what `evaluate` and `report` read).
    pub fn run_record(&self) -> RunRecord {
        self.pilot.run_record()
    }

    /// The waypoints sent so far in `format`; an error before the first.
    pub fn mission_file(&self, format: MissionFormat) -> Result<String> {
        Ok(self.mission_out()?.render(format, &self.area))
    }

    fn mission_out(&self) -> Result<MissionOut> {
        MissionOut::from_run(&self.run_record(), &self.area, self.settings).map_err(PilotError::Bad)
    }

    /// The next waypoint alone, the leg from where the vehicle is (its corners round land,
    /// then the waypoint; home the mission's start unless set), in `format`: what a ground
    /// station uploads as the vehicle's next mission. An error when no waypoint is waiting.
    pub fn next_file(&self, format: MissionFormat) -> Result<String> {
        Ok(self.next_out()?.render(format, &self.area))
    }

    fn next_out(&self) -> Result<MissionOut> {
        let m = self.pilot.mission();
        let waiting = self.pilot.waiting();
        let Some(w) = waiting else {
            return Err(PilotError::Bad(Error::invalid(
                "next",
                "no waypoint is waiting: none sent yet, or the mission is finished",
            )));
        };
        let mut run = self.run_record();
        run.start = m.position();
        run.waypoints = vec![w];
        let settings = MissionSettings {
            home: Some(
                self.settings
                    .home
                    .unwrap_or_else(|| m.grid().lonlat(m.start())),
            ),
            ..self.settings
        };
        MissionOut::from_run(&run, &self.area, settings).map_err(PilotError::Bad)
    }

    /// Every row received, `seq,time,lon,lat,value`: what `tidepool pilot replay` reads.
    pub fn log_csv(&self) -> String {
        let mut out = String::from(LOG_HEADER);
        for b in &self.batches {
            log_rows(&mut out, b);
        }
        out
    }

    /// Writes the run record (`run/<planner>/scenario_NN_*`), the mission in every format
    /// (`mission.*`, once a waypoint is set) and the next leg (`next.*`, while one waits)
    /// into the mission's folder; with `whole_log`, `log.csv` from every batch (else the
    /// caller appends the last batch's rows).
    fn write_files(&self, whole_log: bool) -> Result<()> {
        let run = self.run_record();
        let dir = self
            .dir
            .join("run")
            .join(tidepool_core::io::who_file_name(&run.who));
        write_run_files(&dir, &run, self.area.grid()).map_err(PilotError::Bad)?;
        let mission = if run.waypoints.is_empty() {
            None
        } else {
            Some(self.mission_out()?)
        };
        // Nothing waiting: no stale next leg left behind.
        let next = self.next_out().ok();
        for (stem, out) in [("mission", mission), ("next", next)] {
            for format in MissionFormat::ALL {
                let path = self.dir.join(format!("{stem}.{}", format.extension()));
                match &out {
                    Some(m) => write_atomic(&path, &m.render(format, &self.area))?,
                    None => {
                        let _ = fs::remove_file(&path);
                    }
                }
            }
        }
        if whole_log {
            write_atomic(&self.dir.join("log.csv"), &self.log_csv())?;
        }
        Ok(())
    }

    /// Appends the last batch's rows to `log.csv` (written whole when the service opened).
    fn append_log(&self) -> Result<()> {
        let Some(b) = self.batches.last() else {
            return Ok(());
        };
        let path = self.dir.join("log.csv");
        if !path.exists() {
            return write_atomic(&path, &self.log_csv());
        }
        let mut text = String::new();
        log_rows(&mut text, b);
        fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .and_then(|mut f| f.write_all(text.as_bytes()))
            .map_err(|e| PilotError::io(&path, e))
    }
}

/// A fresh pilot over `area` with the planner `setup` names, one in another process
/// (`exec:CMD`) too: what `tidepool pilot` and its replay start from.
pub fn new_pilot(area: &Field, setup: &PilotSetup) -> tidepool_core::Result<Pilot> {
    let planner = build_planner(&setup.planner, &setup.opts)?;
    Pilot::with_planner(area, setup.clone(), planner)
}

/// A fresh pilot over `area` fed `batches`, each answer checked against the one sent then
/// (an error if one differs: a planner that changed since the mission ran).
fn replay(area: &Field, setup: &PilotSetup, batches: &[BatchRow]) -> Result<Pilot> {
    let mut pilot = new_pilot(area, setup).map_err(PilotError::Bad)?;
    for b in batches {
        let a = pilot
            .step(&b.rows)
            .map_err(|e| PilotError::Internal(format!("replaying batch {}: {e}", b.seq)))?;
        let again = answer_json(&pilot, &a);
        if again != b.answer {
            return Err(PilotError::Internal(format!(
                "replaying batch {} gave another answer than the one sent (this tidepool \
                 plans differently from the one that ran the mission):\nsent  {}\nnow   {again}",
                b.seq, b.answer
            )));
        }
    }
    Ok(pilot)
}

/// True when `presented` is the token whose SHA-256 is `sha256_hex` (compared as digests,
/// in time independent of where they differ).
pub fn token_matches(sha256_hex_of_token: &str, presented: &str) -> bool {
    let a = sha256_hex(presented);
    let b = sha256_hex_of_token;
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// The header of `log.csv`.
const LOG_HEADER: &str = "seq,time,lon,lat,value\n";

/// A batch's rows as lines of `log.csv`.
fn log_rows(out: &mut String, b: &BatchRow) {
    for f in &b.rows {
        let _ = writeln!(out, "{},{},{},{},{}", b.seq, f.t, f.lon, f.lat, f.value);
    }
}

/// Writes `text` to a temporary file beside `path`, then renames it over `path`: a reader
/// (or a kill) never sees half a file.
fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, text).map_err(|e| PilotError::io(&tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| PilotError::io(path, e))
}

/// The answer to a batch as the API sends it (no timings: replaying a mission gives the
/// same bytes).
fn answer_json(pilot: &Pilot, a: &Answer) -> String {
    let m = pilot.mission();
    let g = m.grid();
    let waypoint = a.next.map(|(step, c)| {
        let view = m.view();
        let steer: Vec<[f64; 2]> = view
            .routes
            .steer(&view.chart, c)
            .unwrap_or_else(|| vec![c])
            .into_iter()
            .map(|p| g.lonlat(p))
            .collect();
        // The planned cells, up to where the vehicle is to stop under a budget in metres.
        let route = view.route(c).unwrap_or_else(|| vec![c]);
        let (reached, _) = within(g, &route, a.stop_after_m);
        let cells: Vec<[usize; 2]> = route[..reached.min(route.len())]
            .iter()
            .map(|p| [p.col, p.row])
            .collect();
        let mut v = cell_json(g, c);
        v["step"] = json!(step);
        v["steer"] = json!(steer);
        v["cells"] = json!(cells);
        v["stop_after_m"] = json!(a.stop_after_m);
        v
    });
    json!({
        "seq": a.batch,
        "rows": a.logged.rows,
        "new_cells": a.logged.new_cells.len(),
        "over_budget": a.logged.over_budget,
        "farthest_cells": a.logged.farthest_cells,
        "samples": a.samples,
        "budget_left": a.budget_left,
        "position": cell_json(g, m.position()),
        "waypoint": waypoint,
        "done": a.done,
    })
    .to_string()
}
