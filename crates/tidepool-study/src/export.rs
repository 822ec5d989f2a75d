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
            order_kind: self.participant.order_kind.clone(),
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

/// A folder name for `code`: the code itself when it is plainly safe, else a cleaned form
/// with the row id appended (so codes such as `../x` or `a/b` cannot leave the export folder).
/// Codes joined since issue 8 are normalised and always plain; older databases may hold any.
fn folder_name(code: &str, id: i64) -> String {
    let plain = !code.is_empty()
        && !code.starts_with('.')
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
        let mut rows = Vec::new();
        // A withdrawn or deleted participant has no data left, and no place in an export.
        let present = store::all_participants(conn)?
            .into_iter()
            .filter(|p| p.withdrawn_ms.is_none());
        for p in present {
            let clicks = store::clicks_of(conn, p.id, None)?;
            let finishes = store::finishes_of(conn, p.id)?;
            let survey = store::survey_of(conn, p.id)?;
            rows.push((p, clicks, finishes, survey));
        }
        Ok(rows)
    })?;
    let participants: Vec<ParticipantRow> = rows.iter().map(|r| r.0.clone()).collect();
    let folders = unique_folders(&participants);
    let mut out: Vec<ParticipantExport> = Vec::new();
    for ((p, clicks, finishes, survey), folder) in rows.into_iter().zip(folders) {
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
    std::fs::write(path, text).map_err(|source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn mkdir(path: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(path).map_err(|source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(path.to_path_buf())
}

/// Writes the export into `out_dir`: `<code>/scenario_NN_samples.csv` and
/// `<code>/scenario_NN_run.json` per run, and `clicks.csv`, `clicks.json`, `survey.csv`,
/// `survey.json` and `participants.json` (a list of [`ParticipantRecord`]) at the top.
pub fn export(store: &Store, scenarios: &[StudyScenario], out_dir: &Path) -> Result<ExportSummary> {
    let all = gather(store, scenarios)?;
    mkdir(out_dir)?;
    let mut runs = 0;
    for p in &all {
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
    write(&out_dir.join("clicks.csv"), &clicks_csv(&all)?)?;
    write(
        &out_dir.join("clicks.json"),
        &json(&click_rows(&all, true))?,
    )?;
    write(
        &out_dir.join("survey.csv"),
        &survey_csv(&all, &question_order(store)?)?,
    )?;
    write(&out_dir.join("survey.json"), &json(&survey_rows(&all))?)?;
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
            order_kind: "fixed".into(),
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
}
