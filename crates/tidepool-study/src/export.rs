//! Export: per participant and scenario a sample file in the original layout and a
//! [`RunRecord`] (so `tidepool evaluate --runs DIR` scores humans like robots), plus every
//! click with its time and the survey answers, as CSV and JSON.

use std::path::{Path, PathBuf};

use serde::Serialize;
use tidepool_core::io::{spreadsheet_csv, write_samples_csv};
use tidepool_core::record::{
    PARTICIPANTS_FILE, ParticipantRecord, RunKind, RunRecord, StepRecord, SurveyAnswers,
};
use tidepool_core::{Field, Sample};

use crate::config::{PRACTICE_ID, StudyScenario};
use crate::error::{Result, StudyError};
use crate::session::replay;
use crate::store::{self, ClickRow, ParticipantRow, Store, SurveyRow};

/// What an export wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ExportSummary {
    /// Participants exported.
    pub participants: usize,
    /// Runs (participant x scenario with at least one click or a finish) written.
    pub runs: usize,
    /// Clicks written (practice included).
    pub clicks: usize,
    /// Survey answers written.
    pub surveys: usize,
}

/// One participant's data, gathered once for all the export formats.
#[derive(Debug, Clone, Serialize)]
pub struct ParticipantExport {
    /// The participant as stored.
    pub participant: ParticipantRow,
    /// Their folder name in a file export (the code made safe for a file system).
    pub folder: String,
    /// Their clicks, by scenario and seq.
    pub clicks: Vec<ClickRow>,
    /// (scenario, ms) of each finish.
    pub finishes: Vec<(usize, i64)>,
    /// Their survey answers.
    pub survey: Option<SurveyRow>,
    /// One run per scenario they started (practice excluded), in their order.
    pub runs: Vec<RunRecord>,
}

impl ParticipantExport {
    /// The participant as the report reads them: code, folder, order and survey.
    pub fn record(&self) -> ParticipantRecord {
        ParticipantRecord {
            code: self.participant.code.clone(),
            kind: RunKind::Human,
            folder: self.folder.clone(),
            order: self.participant.order.clone(),
            order_kind: self.participant.order_kind,
            strategy: None,
            survey: self.survey.as_ref().map(|s| SurveyAnswers {
                strategy: s.strategy.clone(),
                changed: s.changed.clone(),
                strategies: s.strategies.clone(),
                other: s.other.clone(),
                answers: s.answers.clone(),
            }),
            recruitment: Some(self.participant.recruitment.clone()),
            study_version: self.participant.study_version,
            conditions: self.participant.conditions.clone(),
        }
    }
}

/// A folder name for `code`: the code itself when it is plainly safe on every common file
/// system, else a cleaned form with the row id appended (so codes such as `../x` or `a/b`
/// cannot leave the export folder, and `con`, `aux.txt` or `a.` still make a folder on
/// Windows). Codes joined since issue 8 are normalised; older databases may hold any.
fn folder_name(code: &str, id: i64) -> String {
    let plain = !code.is_empty()
        && !code.starts_with('.')
        && !code.ends_with('.')
        && !windows_reserved(code)
        && code
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if plain {
        return code.to_string();
    }
    let clean: String = code
        .chars()
        .take(32)
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    format!("{clean}-p{id}")
}

/// True when Windows reserves `name` for a device: `con`, `prn`, `aux`, `nul`, `com0`-`com9`,
/// `lpt0`-`lpt9`, in any case and with any extension (`nul.txt`, `aux.tar.gz`).
fn windows_reserved(name: &str) -> bool {
    let stem = name.split('.').next().unwrap_or("").to_ascii_lowercase();
    match stem.as_str() {
        "con" | "prn" | "aux" | "nul" => true,
        s => s
            .strip_prefix("com")
            .or_else(|| s.strip_prefix("lpt"))
            .is_some_and(|n| n.len() == 1 && n.as_bytes()[0].is_ascii_digit()),
    }
}

/// The files [`export`] writes beside the participants' folders.
const TOP_LEVEL_FILES: [&str; 5] = [
    PARTICIPANTS_FILE,
    "clicks.csv",
    "clicks.json",
    "survey.csv",
    "survey.json",
];

/// Folder names for participants in joining order: [`folder_name`], made unique ignoring case
/// (two codes must never share a folder, even on a case-insensitive file system) by appending
/// `-p<id>`, then `-2`, `-3`, ... until the name is free.
fn unique_folders(participants: &[ParticipantRow]) -> Vec<String> {
    // The export's own top-level files: a participant called `participants.json` must not
    // get a folder of that name.
    let mut taken: std::collections::HashSet<String> =
        TOP_LEVEL_FILES.iter().map(|f| f.to_lowercase()).collect();
    participants
        .iter()
        .map(|p| {
            let first = folder_name(&p.code, p.id);
            let mut name = first.clone();
            if taken.contains(&name.to_lowercase()) {
                name = format!("{first}-p{}", p.id);
            }
            let mut k = 2;
            while taken.contains(&name.to_lowercase()) {
                name = format!("{first}-p{}-{k}", p.id);
                k += 1;
            }
            taken.insert(name.to_lowercase());
            name
        })
        .collect()
}

/// Gathers every participant's clicks, finishes, survey and runs, all from one read
/// transaction (a consistent snapshot even while people click). Each run is replayed
/// through a Mission over `scenarios`: a field that differs from the one the participant saw
/// is an error, not a silently different score.
pub fn gather(store: &Store, scenarios: &[StudyScenario]) -> Result<Vec<ParticipantExport>> {
    let rows = store.snapshot(|conn| {
        let everyone = store::all_participants(conn)?;
        // Folder names are given over everyone who ever joined, withdrawn included, so a
        // name stays with its participant in every export and a withdrawal never frees one
        // for another.
        let folders = unique_folders(&everyone);
        let mut rows = Vec::new();
        for (p, folder) in everyone.into_iter().zip(folders) {
            // A withdrawn or deleted participant has no data left, and no place in an export.
            if p.withdrawn_ms.is_some() {
                continue;
            }
            let clicks = store::clicks_of(conn, p.id, None)?;
            let finishes = store::finishes_of(conn, p.id)?;
            let survey = store::survey_of(conn, p.id)?;
            rows.push((p, folder, clicks, finishes, survey));
        }
        Ok(rows)
    })?;
    let mut out: Vec<ParticipantExport> = Vec::new();
    for (p, folder, clicks, finishes, survey) in rows {
        let mut runs = Vec::new();
        for (at, &id) in p.order.iter().enumerate() {
            let mine: Vec<ClickRow> = clicks
                .iter()
                .filter(|c| c.scenario == id)
                .cloned()
                .collect();
            let finished = finishes.iter().any(|f| f.0 == id);
            if mine.is_empty() && !finished {
                continue;
            }
            let field = scenarios
                .iter()
                .find(|s| s.id == id)
                .map(|s| &s.field)
                .ok_or_else(|| {
                    StudyError::Integrity(format!(
                        "participant {:?} ran scenario {id}, which is not among the given scenarios",
                        p.code
                    ))
                })?;
            // The scenario opened when the previous one in the flow was finished (or at joining).
            let flow = p.flow();
            let flow_at = at + usize::from(p.practice);
            let opened = flow_at
                .checked_sub(1)
                .and_then(|i| finishes.iter().find(|f| f.0 == flow[i]))
                .map_or(p.created_ms, |f| f.1);
            runs.push(run_record(&p, id, field, &mine, opened)?);
        }
        out.push(ParticipantExport {
            participant: p,
            folder,
            clicks,
            finishes,
            survey,
            runs,
        });
    }
    Ok(out)
}

fn run_record(
    p: &ParticipantRow,
    id: usize,
    field: &Field,
    clicks: &[ClickRow],
    opened_ms: i64,
) -> Result<RunRecord> {
    let mut steps = Vec::with_capacity(clicks.len());
    let mut last = opened_ms;
    let m = replay(field, p, id, clicks, |c, r| {
        steps.push(StepRecord {
            waypoint: c.cell,
            revealed: r.samples.len(),
            samples_after: steps.last().map_or(0, |s: &StepRecord| s.samples_after)
                + r.samples.len(),
            truncated: r.truncated,
            fit: None,
            note: None,
            // A person's decision time: since the previous click, or since the scenario opened.
            seconds: (c.t_ms - last).max(0) as f64 / 1000.0,
            suggestion: c.suggestion.map(|s| tidepool_core::record::Suggested {
                cell: tidepool_core::Cell::new(s.col, s.row),
                taken: s.taken,
            }),
        });
        last = c.t_ms;
    })?;
    Ok(RunRecord {
        scenario: id,
        who: p.code.clone(),
        kind: RunKind::Human,
        seed: 0,
        start: m.start(),
        waypoints: m.waypoints().to_vec(),
        samples: m.samples().to_vec(),
        steps,
        planner: None,
        measured: false,
        rules: Some(*m.config()),
        travelled_m: Some(m.travelled_m()),
        external: None,
    })
}

#[derive(Serialize)]
struct ClickOut<'a> {
    participant: &'a str,
    scenario: usize,
    practice: bool,
    seq: usize,
    col: usize,
    row: usize,
    t_ms: i64,
    revealed_count: usize,
    /// The condition of this scenario for this participant.
    condition: &'a str,
    /// In an assisted condition: the suggested cell, whether it was taken, the time to
    /// decide (ms) and the planner's time (µs); empty otherwise.
    suggested_col: Option<usize>,
    suggested_row: Option<usize>,
    taken: Option<bool>,
    decide_ms: Option<i64>,
    compute_us: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    revealed: Option<&'a [crate::store::CellValue]>,
}

fn click_rows(all: &[ParticipantExport], with_cells: bool) -> Vec<ClickOut<'_>> {
    all.iter()
        .flat_map(|p| {
            p.clicks.iter().map(move |c| ClickOut {
                participant: &p.participant.code,
                scenario: c.scenario,
                practice: c.scenario == PRACTICE_ID,
                seq: c.seq,
                col: c.cell.col,
                row: c.cell.row,
                t_ms: c.t_ms,
                revealed_count: c.revealed.len(),
                condition: p.participant.condition(c.scenario),
                suggested_col: c.suggestion.map(|s| s.col),
                suggested_row: c.suggestion.map(|s| s.row),
                taken: c.suggestion.map(|s| s.taken),
                decide_ms: c.suggestion.map(|s| s.decide_ms),
                compute_us: c.suggestion.map(|s| s.compute_us),
                revealed: with_cells.then_some(c.revealed.as_slice()),
            })
        })
        .collect()
}

/// One survey as exported: who, when, under which study version, then every answer by
/// question id.
fn survey_rows(all: &[ParticipantExport]) -> Vec<serde_json::Value> {
    all.iter()
        .filter_map(|p| {
            p.survey.as_ref().map(|s| {
                let mut row = serde_json::json!({
                    "participant": p.participant.code,
                    "name": p.participant.name.as_deref().unwrap_or(""),
                    "study_version": p.participant.study_version,
                    "t_ms": s.t_ms,
                });
                row["answers"] = serde_json::Value::Object(s.answers.clone());
                row
            })
        })
        .collect()
}

/// The question ids of every study version the store has served, in the order the surveys
/// asked them (oldest version first): the survey export's column order.
pub fn question_order(store: &Store) -> Result<Vec<String>> {
    let mut ids: Vec<String> = Vec::new();
    for v in store.study_versions()? {
        let design = if v.text.is_empty() {
            Some(crate::study_file::Design::paper())
        } else {
            crate::study_file::parse_study_file(&v.source, &v.text)
                .ok()
                .map(|f| f.design)
        };
        for q in design.map(|d| d.survey).unwrap_or_default() {
            if !ids.contains(&q.id) {
                ids.push(q.id);
            }
        }
    }
    Ok(ids)
}

/// The survey's columns: the answered question ids in `order` (then any others), a
/// strategies question in two (`<id>` for the ticks, `<id>_other`).
fn survey_columns(all: &[ParticipantExport], order: &[String]) -> Vec<String> {
    let mut answered: Vec<(&String, &serde_json::Value)> = all
        .iter()
        .filter_map(|p| p.survey.as_ref())
        .flat_map(|s| s.answers.iter())
        .collect();
    answered.sort_by_key(|(id, _)| order.iter().position(|o| o == *id).unwrap_or(usize::MAX));
    let mut cols: Vec<String> = Vec::new();
    {
        for (id, v) in answered {
            let mut names = vec![id.clone()];
            if v.get("chosen").is_some() {
                names.push(format!("{id}_other"));
            }
            for n in names {
                if !cols.contains(&n) {
                    cols.push(n);
                }
            }
        }
    }
    cols
}

/// An answer as one spreadsheet cell: text as it is, lists joined with `;`, numbers plain.
fn answer_cell(v: Option<&serde_json::Value>) -> String {
    use serde_json::Value;
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Array(a)) => a
            .iter()
            .map(|x| x.as_str().map_or_else(|| x.to_string(), str::to_string))
            .collect::<Vec<_>>()
            .join(";"),
        Some(other) => other.to_string(),
    }
}

/// CSV with every cell safe to open in a spreadsheet (no cell starts a formula).
fn to_csv<T: Serialize>(rows: &[T], header: &[&str]) -> Result<String> {
    spreadsheet_csv(rows, header).map_err(|e| StudyError::Integrity(format!("writing CSV: {e}")))
}

const CLICK_HEADER: [&str; 14] = [
    "participant",
    "scenario",
    "practice",
    "seq",
    "col",
    "row",
    "t_ms",
    "revealed_count",
    "condition",
    "suggested_col",
    "suggested_row",
    "taken",
    "decide_ms",
    "compute_us",
];
/// Every click as CSV (one row per click, times in ms since the Unix epoch).
pub fn clicks_csv(all: &[ParticipantExport]) -> Result<String> {
    to_csv(&click_rows(all, false), &CLICK_HEADER)
}

/// Every survey as CSV: participant, name, study version, time, then one column per
/// question id (choices joined with `;`; a strategies question as its ticks and `<id>_other`).
pub fn survey_csv(all: &[ParticipantExport], order: &[String]) -> Result<String> {
    let cols = survey_columns(all, order);
    let mut rows: Vec<Vec<String>> = vec![
        ["participant", "name", "study_version", "t_ms"]
            .iter()
            .map(|s| s.to_string())
            .chain(cols.iter().cloned())
            .collect(),
    ];
    for p in all {
        let Some(s) = &p.survey else { continue };
        let mut row = vec![
            p.participant.code.clone(),
            p.participant.name.clone().unwrap_or_default(),
            p.participant
                .study_version
                .map_or(String::new(), |v| v.to_string()),
            s.t_ms.to_string(),
        ];
        for c in &cols {
            let cell = match c.strip_suffix("_other") {
                Some(id) if s.answers.get(id).is_some_and(|v| v.get("chosen").is_some()) => {
                    answer_cell(s.answers.get(id).and_then(|v| v.get("other")))
                }
                _ => match s.answers.get(c) {
                    Some(v) if v.get("chosen").is_some() => answer_cell(v.get("chosen")),
                    v => answer_cell(v),
                },
            };
            row.push(cell);
        }
        rows.push(row);
    }
    to_csv(&rows, &[])
}

fn json<T: Serialize + ?Sized>(v: &T) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| StudyError::Integrity(e.to_string()))
}

/// Everything as one JSON document (the admin download).
pub fn export_json(all: &[ParticipantExport]) -> Result<String> {
    json(&serde_json::json!({
        "participants": all.iter().map(|p| &p.participant).collect::<Vec<_>>(),
        "clicks": click_rows(all, true),
        "surveys": survey_rows(all),
        "runs": all.iter().flat_map(|p| &p.runs).collect::<Vec<_>>(),
    }))
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(io_err(path))
}

fn mkdir(path: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(path).map_err(io_err(path))?;
    Ok(path.to_path_buf())
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes the export into `out_dir`, which afterwards holds exactly this export:
/// `<folder>/scenario_NN_samples.csv` and `<folder>/scenario_NN_run.json` per run, and
/// `clicks.csv`, `clicks.json`, `survey.csv`, `survey.json` and `participants.json` (a list of
/// [`ParticipantRecord`]) at the top. The export is written into a new folder beside
/// `out_dir` and then put in its place, so nothing of an earlier export (a participant who
/// has withdrawn since) survives. `out_dir` must be absent, empty, or an earlier export (a
/// real folder, not a link); anything else in it is an error, never deleted. Two exports
/// into one folder at the same time are not supported.
pub fn export(store: &Store, scenarios: &[StudyScenario], out_dir: &Path) -> Result<ExportSummary> {
    let all = gather(store, scenarios)?;
    check_replaceable(out_dir)?;
    let (parent, name) = parent_and_name(out_dir)?;
    // Folders an interrupted export left beside this one hold participants' data: remove.
    for stale in siblings(&parent, &name)? {
        std::fs::remove_dir_all(&stale).map_err(io_err(&stale))?;
    }
    let staging = free_sibling(&parent, &name, "new")?;
    mkdir(&staging)?;
    let done = write_export(store, scenarios, &all, &staging)
        .and_then(|summary| replace_dir(out_dir, &staging, &parent, &name).map(|()| summary));
    if done.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    done
}

/// The folder `dir` is in, and its name; an error for a path that ends in no name (`.`,
/// `..`, `/`).
fn parent_and_name(dir: &Path) -> Result<(PathBuf, String)> {
    let name = dir
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|n| !matches!(*n, "." | ".."))
        .ok_or_else(|| {
            StudyError::Config(format!(
                "{}: an export needs a folder of its own (a path that ends in a name)",
                dir.display()
            ))
        })?;
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    mkdir(&parent)?;
    Ok((parent, name.to_string()))
}

/// The hidden prefix of the folders an export of `name` works in beside it.
fn sibling_prefix(name: &str) -> String {
    format!(".{name}.tidepool-export-")
}

/// The work folders an earlier export of `name` left in `parent` (interrupted).
fn siblings(parent: &Path, name: &str) -> Result<Vec<PathBuf>> {
    let prefix = sibling_prefix(name);
    let mut out = Vec::new();
    for e in std::fs::read_dir(parent).map_err(io_err(parent))? {
        let e = e.map_err(io_err(parent))?;
        let is_dir = e.file_type().map_err(io_err(&e.path()))?.is_dir();
        if is_dir
            && e.file_name()
                .to_str()
                .is_some_and(|n| n.starts_with(&prefix))
        {
            out.push(e.path());
        }
    }
    Ok(out)
}

/// A path beside `name` in `parent` that does not exist yet, for `what` (`new`, `old`).
fn free_sibling(parent: &Path, name: &str, what: &str) -> Result<PathBuf> {
    let prefix = sibling_prefix(name);
    (0..)
        .map(|k| parent.join(format!("{prefix}{what}-{}-{k}", std::process::id())))
        .find(|p| std::fs::symlink_metadata(p).is_err())
        .ok_or_else(|| StudyError::Integrity("no free folder name".into()))
}

/// True for the file names an export writes inside a participant's folder.
fn run_file_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix("scenario_") else {
        return false;
    };
    let Some(digits) = rest
        .strip_suffix("_samples.csv")
        .or_else(|| rest.strip_suffix("_run.json"))
    else {
        return false;
    };
    !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
}

/// Files a desktop's file browser leaves in any folder it shows; replacing the export may
/// drop them.
const DESKTOP_FILES: [&str; 3] = [".DS_Store", "Thumbs.db", "desktop.ini"];

/// Checks that `dir` is absent, empty, or holds only what an export writes (so replacing it
/// loses nothing else), and is a real folder, not a link; the error names the first thing
/// that does not belong.
fn check_replaceable(dir: &Path) -> Result<()> {
    match std::fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io_err(dir)(e)),
        Ok(m) if m.file_type().is_symlink() => {
            return Err(StudyError::Config(format!(
                "{}: is a link; give the folder it points to, or a new folder",
                dir.display()
            )));
        }
        Ok(_) => {}
    }
    let foreign = |path: &Path| {
        Err(StudyError::Config(format!(
            "{}: the export folder holds {}, which no export writes; export into a new or \
             empty folder, or into an earlier export (which is replaced whole)",
            dir.display(),
            path.display()
        )))
    };
    let desktop = |name: &str| DESKTOP_FILES.contains(&name);
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let entry = entry.map_err(io_err(dir))?;
        let path = entry.path();
        let name = entry.file_name();
        let name = name.to_str().unwrap_or("");
        let kind = entry.file_type().map_err(io_err(&path))?;
        if kind.is_file() && (TOP_LEVEL_FILES.contains(&name) || desktop(name)) {
            continue;
        }
        if !kind.is_dir() {
            return foreign(&path);
        }
        for inner in std::fs::read_dir(&path).map_err(io_err(&path))? {
            let inner = inner.map_err(io_err(&path))?;
            let is_file = inner.file_type().map_err(io_err(&inner.path()))?.is_file();
            let inner_name = inner.file_name();
            let inner_name = inner_name.to_str().unwrap_or("");
            if !is_file || !(run_file_name(inner_name) || desktop(inner_name)) {
                return foreign(&inner.path());
            }
        }
    }
    Ok(())
}

/// Puts the complete folder `new` where `dir` (named `name` in `parent`) is: the old one, if
/// any, is moved aside, the new one renamed into place, and the old one removed after it is
/// checked again (nothing but an export may be deleted, even if something was added
/// meanwhile).
fn replace_dir(dir: &Path, new: &Path, parent: &Path, name: &str) -> Result<()> {
    if std::fs::symlink_metadata(dir).is_err() {
        return std::fs::rename(new, dir).map_err(io_err(dir));
    }
    let old = free_sibling(parent, name, "old")?;
    std::fs::rename(dir, &old).map_err(io_err(dir))?;
    if let Err(e) = std::fs::rename(new, dir) {
        // Put the earlier export back rather than leave no export at all.
        let _ = std::fs::rename(&old, dir);
        return Err(io_err(dir)(e));
    }
    check_replaceable(&old).map_err(|e| {
        StudyError::Config(format!(
            "the new export is in place, but the earlier one, kept at {}, changed meanwhile: \
             {e}",
            old.display()
        ))
    })?;
    std::fs::remove_dir_all(&old).map_err(io_err(&old))
}

/// Writes the files of an export of `all` into the empty folder `out_dir`.
fn write_export(
    store: &Store,
    scenarios: &[StudyScenario],
    all: &[ParticipantExport],
    out_dir: &Path,
) -> Result<ExportSummary> {
    let mut runs = 0;
    for p in all {
        if p.runs.is_empty() {
            continue;
        }
        let dir = mkdir(&out_dir.join(&p.folder))?;
        for r in &p.runs {
            let grid = scenarios
                .iter()
                .find(|s| s.id == r.scenario)
                .map(|s| s.field.grid())
                .ok_or_else(|| {
                    StudyError::Integrity(format!("scenario {} vanished", r.scenario))
                })?;
            let stem = format!("scenario_{:02}", r.scenario);
            let samples: &[Sample] = &r.samples;
            write_samples_csv(&dir.join(format!("{stem}_samples.csv")), grid, samples)?;
            write(&dir.join(format!("{stem}_run.json")), &json(r)?)?;
            runs += 1;
        }
    }
    write(&out_dir.join("clicks.csv"), &clicks_csv(all)?)?;
    write(&out_dir.join("clicks.json"), &json(&click_rows(all, true))?)?;
    write(
        &out_dir.join("survey.csv"),
        &survey_csv(all, &question_order(store)?)?,
    )?;
    write(&out_dir.join("survey.json"), &json(&survey_rows(all))?)?;
    let participants: Vec<ParticipantRecord> = all.iter().map(ParticipantExport::record).collect();
    write(&out_dir.join(PARTICIPANTS_FILE), &json(&participants)?)?;
    Ok(ExportSummary {
        participants: all.len(),
        runs,
        clicks: all.iter().map(|p| p.clicks.len()).sum(),
        surveys: all.iter().filter(|p| p.survey.is_some()).count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{self, ClickRequest, FinishRequest, SurveyRequest};
    use tidepool_core::io::samples_csv;
    use tidepool_core::path::{Mission, MissionConfig};
    use tidepool_core::{Cell, Grid};

    fn scenarios() -> Vec<StudyScenario> {
        let g = Grid::paper();
        (1..=2)
            .map(|id| StudyScenario {
                id,
                field: Field::new(
                    g,
                    (0..g.len())
                        .map(|i| (id * 1000 + i) as f64 / 64.0)
                        .collect(),
                )
                .unwrap(),
            })
            .collect()
    }

    #[test]
    fn export_writes_runs_clicks_and_survey_of_a_known_session() {
        let cfg = crate::StudyConfig::new(scenarios(), "export-test-token");
        let store = Store::open_in_memory().unwrap();
        // The built-in study's questions give the survey columns their order.
        assert_eq!(store.register_study(None, false).unwrap(), 1);
        {
            let c = store.lock();
            let mut missions = session::Missions::default();
            // A code from before issue 8, which normalisation would now refuse: its folder
            // must still stay inside the export.
            let p = legacy_participant(&cfg, &c, "../P7", 1_000);
            let s = crate::auth::hash("session-of-p7");
            store::insert_session(&c, p.id, &s, store::now_ms()).unwrap();
            let s = Some(&s);
            let mut click = |c: &rusqlite::Connection, scenario, seq, col, row, t| {
                let r = ClickRequest {
                    scenario,
                    seq,
                    col,
                    row,
                };
                session::click(
                    &cfg,
                    c,
                    &mut missions,
                    &Default::default(),
                    "../P7",
                    s,
                    &r,
                    t,
                )
                .unwrap();
            };
            click(&c, 1, 1, 0, 10, 2_500);
            click(&c, 1, 2, 5, 10, 6_000);
            session::finish(&cfg, &c, "../P7", s, &FinishRequest { scenario: 1 }, 7_000).unwrap();
            click(&c, 2, 1, 40, 20, 7_250);
            session::finish(&cfg, &c, "../P7", s, &FinishRequest { scenario: 2 }, 8_000).unwrap();
            let sv = SurveyRequest {
                answers: serde_json::json!({
                    "strategy": "a, \"quoted\" line",
                    "changed": "=HYPERLINK(\"http://x.test\")",
                    "strategies": {"chosen": ["maxima", "coverage", "maxima"], "other": "@cmd"},
                })
                .as_object()
                .unwrap()
                .clone(),
            };
            session::survey(&cfg, &c, "../P7", s, &sv, 9_000).unwrap();
        }
        let out = std::env::temp_dir().join(format!("tidepool-export-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let sum = export(&store, &cfg.scenarios, &out).unwrap();
        assert_eq!(
            sum,
            ExportSummary {
                participants: 1,
                runs: 2,
                clicks: 3,
                surveys: 1
            }
        );
        let dir = out.join("___P7-p1");
        let grid = Grid::paper();
        let mut m = Mission::new(cfg.scenarios[0].field.clone(), cfg.mission()).unwrap();
        let r1 = m.tell(Cell::new(0, 10)).unwrap();
        let r2 = m.tell(Cell::new(5, 10)).unwrap();
        assert_eq!((r1.samples.len(), r2.samples.len()), (11, 5));
        let text = std::fs::read_to_string(dir.join("scenario_01_samples.csv")).unwrap();
        assert_eq!(text, samples_csv(&grid, m.samples()));
        let run: RunRecord = serde_json::from_str(
            &std::fs::read_to_string(dir.join("scenario_01_run.json")).unwrap(),
        )
        .unwrap();
        let step = |cell, revealed, samples_after, seconds| StepRecord {
            waypoint: cell,
            revealed,
            samples_after,
            truncated: false,
            fit: None,
            note: None,
            seconds,
            suggestion: None,
        };
        let want = RunRecord {
            scenario: 1,
            who: "../P7".into(),
            kind: RunKind::Human,
            seed: 0,
            start: Cell::new(0, 20),
            waypoints: vec![Cell::new(0, 10), Cell::new(5, 10)],
            samples: m.samples().to_vec(),
            steps: vec![
                step(Cell::new(0, 10), 11, 11, 1.5),
                step(Cell::new(5, 10), 5, 16, 3.5),
            ],
            planner: None,
            measured: false,
            rules: Some(*m.config()),
            travelled_m: Some(m.travelled_m()),
            external: None,
        };
        assert_eq!(run, want);
        let run2: RunRecord = serde_json::from_str(
            &std::fs::read_to_string(dir.join("scenario_02_run.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(run2.samples.len(), 41);
        assert_eq!(
            run2.steps[0].seconds, 0.25,
            "timed from the finish of scenario 1"
        );
        let mut m2 =
            Mission::new(cfg.scenarios[1].field.clone(), MissionConfig::default()).unwrap();
        m2.tell(Cell::new(40, 20)).unwrap();
        assert_eq!(run2.samples, m2.samples());
        let clicks = std::fs::read_to_string(out.join("clicks.csv")).unwrap();
        assert_eq!(
            clicks,
            "participant,scenario,practice,seq,col,row,t_ms,revealed_count,condition,\
             suggested_col,suggested_row,taken,decide_ms,compute_us\n\
             ../P7,1,false,1,0,10,2500,11,unassisted,,,,,\n\
             ../P7,1,false,2,5,10,6000,5,unassisted,,,,,\n\
             ../P7,2,false,1,40,20,7250,41,unassisted,,,,,\n"
        );
        let survey = std::fs::read_to_string(out.join("survey.csv")).unwrap();
        assert_eq!(
            survey,
            "participant,name,study_version,t_ms,strategy,changed,strategies,strategies_other\n\
             ../P7,Eve,,9000,\"a, \"\"quoted\"\" line\",\"'=HYPERLINK(\"\"http://x.test\"\")\",maxima;coverage,'@cmd\n"
        );
        let cj: Vec<serde_json::Value> =
            serde_json::from_str(&std::fs::read_to_string(out.join("clicks.json")).unwrap())
                .unwrap();
        assert_eq!(cj.len(), 3);
        assert_eq!(cj[2]["revealed"].as_array().unwrap().len(), 41);
        let sj: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("survey.json")).unwrap())
                .unwrap();
        assert_eq!(
            sj[0]["answers"]["strategies"]["chosen"],
            serde_json::json!(["maxima", "coverage"])
        );
        let roster: Vec<ParticipantRecord> =
            serde_json::from_str(&std::fs::read_to_string(out.join(PARTICIPANTS_FILE)).unwrap())
                .unwrap();
        assert_eq!(roster.len(), 1);
        assert_eq!(
            (
                roster[0].code.as_str(),
                roster[0].folder.as_str(),
                roster[0].kind
            ),
            ("../P7", "___P7-p1", RunKind::Human)
        );
        assert_eq!(roster[0].order, [1, 2]);
        let survey = roster[0].survey.as_ref().unwrap();
        assert_eq!(survey.strategies, ["maxima", "coverage"]);
        // Fields other than those the participant saw are refused, not silently re-scored.
        let mut other = cfg.scenarios.clone();
        other.swap(0, 1);
        (other[0].id, other[1].id) = (1, 2);
        let e = export(&store, &other, &out).unwrap_err().to_string();
        assert!(e.contains("revealed other cells than stored"), "{e}");
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// A participant row as a database from before issue 8 could hold it (any code).
    fn legacy_participant(
        cfg: &crate::StudyConfig,
        c: &rusqlite::Connection,
        code: &str,
        now: i64,
    ) -> ParticipantRow {
        let row = ParticipantRow {
            id: 0,
            code: code.into(),
            name: Some("Eve".into()),
            created_ms: now,
            order_kind: crate::config::Order::Fixed,
            order: cfg.order_for(0),
            practice: false,
            budget: cfg.budget,
            max_waypoints: cfg.max_waypoints,
            step: 0,
            done_ms: None,
            recruitment: tidepool_core::record::Recruitment {
                via: "form".into(),
                ..Default::default()
            },
            study_version: None,
            conditions: Default::default(),
            consent_ms: None,
            withdrawn_ms: None,
            withdrawn_by: None,
        };
        store::insert_participant(c, &row).unwrap()
    }

    /// Exports a store of three participants with a run each into a fresh folder `name`:
    /// the folder and the participants file.
    fn export_three(
        store: &Store,
        cfg: &crate::StudyConfig,
        name: &str,
    ) -> (PathBuf, Vec<ParticipantRecord>) {
        let out = std::env::temp_dir().join(format!("tidepool-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let sum = export(store, &cfg.scenarios, &out).unwrap();
        assert_eq!((sum.participants, sum.runs), (3, 3));
        let text = std::fs::read_to_string(out.join(PARTICIPANTS_FILE)).unwrap();
        (out, serde_json::from_str(&text).unwrap())
    }

    /// The case: `Case`, `case-p3`, `case` (a database from before codes were
    /// normalised) each export their own run to a folder of their own.
    #[test]
    fn colliding_codes_export_every_run_to_its_own_participant() {
        let cfg = crate::StudyConfig::new(scenarios(), "export-test-token");
        let store = Store::open_in_memory().unwrap();
        let codes = ["Case", "case-p3", "case"];
        let cells = [Cell::new(3, 20), Cell::new(0, 5), Cell::new(9, 9)];
        {
            let c = store.lock();
            let mut missions = session::Missions::default();
            for (i, code) in codes.iter().enumerate() {
                let p = legacy_participant(&cfg, &c, code, 1_000);
                let s = crate::auth::hash(code);
                store::insert_session(&c, p.id, &s, store::now_ms()).unwrap();
                let r = ClickRequest {
                    scenario: 1,
                    seq: 1,
                    col: cells[i].col as i64,
                    row: cells[i].row as i64,
                };
                session::click(
                    &cfg,
                    &c,
                    &mut missions,
                    &Default::default(),
                    code,
                    Some(&s),
                    &r,
                    2_000,
                )
                .unwrap();
            }
        }
        let (out, roster) = export_three(&store, &cfg, "collide");
        let folders: Vec<String> = roster.iter().map(|r| r.folder.to_lowercase()).collect();
        let distinct: std::collections::HashSet<&String> = folders.iter().collect();
        assert_eq!(distinct.len(), 3, "{folders:?}");
        for (i, r) in roster.iter().enumerate() {
            assert_eq!(r.code, codes[i]);
            let run: RunRecord = serde_json::from_str(
                &std::fs::read_to_string(out.join(&r.folder).join("scenario_01_run.json")).unwrap(),
            )
            .unwrap();
            assert_eq!(run.who, codes[i]);
            assert_eq!(run.waypoints, [cells[i]], "{}", r.code);
        }
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn folder_names_stay_inside_the_export() {
        assert_eq!(folder_name("P01", 3), "P01");
        assert_eq!(folder_name("a.b-c_d", 3), "a.b-c_d");
        assert_eq!(folder_name("..", 4), "__-p4");
        assert_eq!(folder_name("a/b", 5), "a_b-p5");
        assert_eq!(folder_name(".hidden", 6), "_hidden-p6");
    }

    #[test]
    fn a_code_named_like_an_export_file_gets_another_folder() {
        let cfg = crate::StudyConfig::new(scenarios(), "export-test-token");
        let store = Store::open_in_memory().unwrap();
        {
            let c = store.lock();
            for (i, code) in ["participants.json", "Clicks.CSV", "p1"].iter().enumerate() {
                let p = legacy_participant(&cfg, &c, code, 1_000 + i as i64);
                store::insert_finish(&c, p.id, 1, 2_000).unwrap();
            }
        }
        let (out, roster) = export_three(&store, &cfg, "reserved");
        let folders: Vec<&str> = roster.iter().map(|r| r.folder.as_str()).collect();
        assert_eq!(folders, ["participants.json-p1", "Clicks.CSV-p2", "p1"]);
        assert!(out.join("clicks.csv").is_file());
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// Joins `code` as an old database could hold it, with one click at `cell` on scenario 1.
    fn legacy_with_click(
        cfg: &crate::StudyConfig,
        c: &rusqlite::Connection,
        missions: &mut session::Missions,
        code: &str,
        cell: Cell,
    ) -> ParticipantRow {
        let p = legacy_participant(cfg, c, code, 1_000);
        let s = crate::auth::hash(code);
        store::insert_session(c, p.id, &s, store::now_ms()).unwrap();
        let r = ClickRequest {
            scenario: 1,
            seq: 1,
            col: cell.col as i64,
            row: cell.row as i64,
        };
        session::click(
            cfg,
            c,
            missions,
            &Default::default(),
            code,
            Some(&s),
            &r,
            2_000,
        )
        .unwrap();
        p
    }

    /// Every file under `dir`, as paths relative to it, sorted.
    fn files_under(dir: &Path) -> Vec<String> {
        let mut out = Vec::new();
        for e in std::fs::read_dir(dir).unwrap() {
            let e = e.unwrap();
            let name = e.file_name().into_string().unwrap();
            if e.file_type().unwrap().is_dir() {
                out.extend(
                    files_under(&e.path())
                        .into_iter()
                        .map(|f| format!("{name}/{f}")),
                );
            } else {
                out.push(name);
            }
        }
        out.sort();
        out
    }

    /// The case: `Case` and `case` (an old database) export to `Case` and `case-p2`;
    /// `Case` withdraws; the same export again holds only `case-p2`, and `CASE`, joining
    /// after, gets a name of its own rather than the withdrawn person's.
    #[test]
    fn a_re_export_after_a_withdrawal_is_exactly_the_export_and_reuses_no_folder() {
        let cfg = crate::StudyConfig::new(scenarios(), "export-test-token");
        let store = Store::open_in_memory().unwrap();
        let mut missions = session::Missions::default();
        let first = {
            let c = store.lock();
            let p = legacy_with_click(&cfg, &c, &mut missions, "Case", Cell::new(3, 20));
            legacy_with_click(&cfg, &c, &mut missions, "case", Cell::new(0, 5));
            p
        };
        let out = std::env::temp_dir().join(format!("tidepool-reexport-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        export(&store, &cfg.scenarios, &out).unwrap();
        assert_eq!(
            files_under(&out),
            [
                "Case/scenario_01_run.json",
                "Case/scenario_01_samples.csv",
                "case-p2/scenario_01_run.json",
                "case-p2/scenario_01_samples.csv",
                "clicks.csv",
                "clicks.json",
                "participants.json",
                "survey.csv",
                "survey.json",
            ]
        );
        {
            let c = store.lock();
            session::remove(&c, &first, "participant", 3_000).unwrap();
            legacy_with_click(&cfg, &c, &mut missions, "CASE", Cell::new(9, 9));
        }
        let sum = export(&store, &cfg.scenarios, &out).unwrap();
        assert_eq!((sum.participants, sum.runs), (2, 2));
        assert_eq!(
            files_under(&out),
            [
                "CASE-p3/scenario_01_run.json",
                "CASE-p3/scenario_01_samples.csv",
                "case-p2/scenario_01_run.json",
                "case-p2/scenario_01_samples.csv",
                "clicks.csv",
                "clicks.json",
                "participants.json",
                "survey.csv",
                "survey.json",
            ]
        );
        let roster: Vec<ParticipantRecord> =
            serde_json::from_str(&std::fs::read_to_string(out.join(PARTICIPANTS_FILE)).unwrap())
                .unwrap();
        let pairs: Vec<(&str, &str)> = roster
            .iter()
            .map(|r| (r.code.as_str(), r.folder.as_str()))
            .collect();
        assert_eq!(pairs, [("case", "case-p2"), ("CASE", "CASE-p3")]);
        for r in &roster {
            let run: RunRecord = serde_json::from_str(
                &std::fs::read_to_string(out.join(&r.folder).join("scenario_01_run.json")).unwrap(),
            )
            .unwrap();
            assert_eq!(run.who, r.code);
        }
        let clicks = std::fs::read_to_string(out.join("clicks.csv")).unwrap();
        assert!(!clicks.contains("Case,"), "{clicks}");
        // Nothing is left beside the export either (no staging or old folder).
        let parent = out.parent().unwrap();
        let stem = out.file_name().unwrap().to_str().unwrap();
        let leftovers: Vec<String> = std::fs::read_dir(parent)
            .unwrap()
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.starts_with(&format!(".{stem}.")))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn an_export_folder_holding_other_files_is_refused_and_left_as_it_was() {
        let cfg = crate::StudyConfig::new(scenarios(), "export-test-token");
        let store = Store::open_in_memory().unwrap();
        {
            let c = store.lock();
            let mut missions = session::Missions::default();
            legacy_with_click(&cfg, &c, &mut missions, "p1", Cell::new(3, 20));
        }
        let out = std::env::temp_dir().join(format!("tidepool-foreign-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(out.join("p1")).unwrap();
        std::fs::write(out.join("p1").join("notes.txt"), "mine").unwrap();
        let e = export(&store, &cfg.scenarios, &out)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("notes.txt") && e.contains("no export writes"),
            "{e}"
        );
        assert_eq!(files_under(&out), ["p1/notes.txt"]);
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn codes_windows_reserves_get_folders_windows_can_make() {
        assert_eq!(folder_name("con", 1), "con-p1");
        assert_eq!(folder_name("Nul", 2), "Nul-p2");
        assert_eq!(folder_name("aux.txt", 3), "aux_txt-p3");
        assert_eq!(folder_name("com1", 4), "com1-p4");
        assert_eq!(folder_name("lpt9.tar.gz", 5), "lpt9_tar_gz-p5");
        assert_eq!(folder_name("a.", 6), "a_-p6");
        for plain in ["console", "com10", "comx", "nullx", "prn1", "a.b"] {
            assert_eq!(folder_name(plain, 7), plain);
        }
    }
}
