//! A participant's way through the study: join or resume, click, finish, survey. The server
//! is the authority: each scenario's state is rebuilt by replaying the stored clicks through
//! the same [`Mission`] the robots use, and a click is stored in the transaction that checks it.
//! Every function that changes the store expects to run inside a transaction, as the server's
//! writer runs them; a cache of open missions spares replaying every click on every click.

use std::collections::HashMap;

use rusqlite::Connection;
use serde::{Deserialize, Serialize};
use tidepool_core::path::{Mission, MissionConfig, Reveal};
use tidepool_core::{Cell, Field};

use tidepool_core::record::Recruitment;

use crate::assist::{AssistJob, Board};
use crate::auth::{self, SecretHash};
use crate::codes::{normalise_code, normalise_name};
use crate::config::{PRACTICE_ID, StudyConfig};
use crate::error::{Result, StudyError, bad, conflict, forbidden};
use crate::store::{self, CellValue, ClickRow, ParticipantRow, Suggestion, SurveyRow};

pub use crate::codes::{MAX_CODE_CHARS, MAX_NAME_CHARS, MAX_TEXT_CHARS};

/// Missions of open scenarios as the last committed clicks left them, keyed by
/// (participant id, scenario), with their click count; saves replaying every stored click on
/// every click. An entry is taken out while a click uses it and put back only when that click
/// succeeded, and the whole cache is dropped whenever a commit fails, so it never holds a
/// state the database does not.
#[derive(Debug, Default)]
pub struct Missions {
    map: HashMap<(i64, usize), (Mission, usize)>,
}

impl Missions {
    /// Takes the mission of (participant, scenario) if it holds exactly `clicks` clicks.
    pub(crate) fn take(
        &mut self,
        participant: i64,
        scenario: usize,
        clicks: usize,
    ) -> Option<Mission> {
        match self.map.remove(&(participant, scenario)) {
            Some((m, n)) if n == clicks => Some(m),
            _ => None,
        }
    }

    /// Keeps `mission`, which holds `clicks` committed (or about to be committed) clicks.
    pub(crate) fn put(
        &mut self,
        participant: i64,
        scenario: usize,
        mission: Mission,
        clicks: usize,
    ) {
        // Bound memory on a long study: a mission is ~8 KB; 4096 open scenarios ~ 32 MB.
        if self.map.len() >= 4096 {
            self.map.clear();
        }
        self.map.insert((participant, scenario), (mission, clicks));
    }

    pub(crate) fn clear(&mut self) {
        self.map.clear();
    }
}

/// The strategies a participant may tick in the survey.
pub const STRATEGIES: [&str; 4] = ["coverage", "maxima", "boundaries", "other"];

/// A cell on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CellRef {
    /// Column, 0 = west.
    pub col: usize,
    /// Row, 0 = south.
    pub row: usize,
}

impl From<Cell> for CellRef {
    fn from(c: Cell) -> Self {
        CellRef {
            col: c.col,
            row: c.row,
        }
    }
}

/// Where a participant is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// On a scenario (or the practice field).
    Scenario,
    /// All scenarios finished; the survey is next.
    Survey,
    /// Survey submitted.
    Done,
    /// Withdrawn: everything they gave is deleted.
    Withdrawn,
}

/// What a participant sees of their current scenario: only what they revealed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioState {
    /// Scenario id (0 = practice).
    pub id: usize,
    /// Grid columns.
    pub cols: usize,
    /// Grid rows.
    pub rows: usize,
    /// Cell spacing, metres.
    pub spacing_m: f64,
    /// Cells that may be revealed in total.
    pub budget: usize,
    /// Start cell.
    pub start: CellRef,
    /// Revealed cells in collection order.
    pub samples: Vec<CellValue>,
    /// Waypoints in order.
    pub waypoints: Vec<CellRef>,
    /// Cells that may still be revealed.
    pub budget_left: usize,
    /// The seq the next click must carry.
    pub next_seq: usize,
    /// True when no further click is accepted (budget or waypoint limit used up).
    pub done: bool,
    /// True in an assisted condition: a planner suggests each next waypoint (absent when
    /// false, so unassisted answers are the paper's).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub assisted: bool,
    /// The suggested next waypoint, in an assisted condition (a cell, never a value).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<CellRef>,
}

/// A participant's state: the answer to joining, resuming, finishing and the survey.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The participant code as entered.
    pub code: String,
    /// Where they are.
    pub stage: Stage,
    /// Which of their scenarios (1-based); 0 on the practice field, `count` after the last.
    pub position: usize,
    /// How many scenarios they have (practice excluded).
    pub count: usize,
    /// True while on the practice field.
    pub practice: bool,
    /// The current scenario, when on one.
    pub scenario: Option<ScenarioState>,
    /// The resume key, in an answer to a join that created the participant or resumed them
    /// with it (shown to the person; stored only as a hash).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resume_key: Option<String>,
    /// Where to go after the survey (a recruitment site's completion link), once done.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub completion_url: Option<String>,
    /// The suggestion still to compute for the current scenario (off the writer thread).
    #[serde(skip)]
    pub assist: Option<AssistJob>,
}

/// `POST /api/participants`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JoinRequest {
    /// Participant code, 1..=64 characters (normalised, see [`normalise_code`]).
    pub code: String,
    /// Optional name.
    #[serde(default)]
    pub name: Option<String>,
    /// The resume key, to continue on another device or browser.
    #[serde(default)]
    pub resume_key: Option<String>,
    /// How the person came (a recruitment link's parameters).
    #[serde(default)]
    pub recruitment: Option<Recruitment>,
    /// True when the person ticked the consent box (needed to join a study with a consent
    /// text; nothing is stored without it).
    #[serde(default)]
    pub consent: bool,
}

/// The answer to a join: the state, and a new session secret for the cookie when one was
/// opened.
#[derive(Debug, Clone)]
pub struct Joined {
    /// The participant's state.
    pub state: State,
    /// The secret of a newly opened session (set it as the session cookie).
    pub new_session: Option<String>,
}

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

/// `POST /api/participants/{code}/clicks`.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct ClickRequest {
    /// Scenario id.
    pub scenario: usize,
    /// 1-based click number within the scenario.
    pub seq: usize,
    /// Column (signed, so that an off-grid click gets a clear message).
    pub col: i64,
    /// Row.
    pub row: i64,
}

/// The answer to a click: what it revealed and what is left.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClickAnswer {
    /// The click's seq.
    pub seq: usize,
    /// Newly revealed cells with values, in travel order.
    pub revealed: Vec<CellValue>,
    /// Samples so far.
    pub samples: usize,
    /// Cells that may still be revealed.
    pub budget_left: usize,
    /// Position after the click.
    pub position: CellRef,
    /// True when no further click is accepted.
    pub done: bool,
    /// The suggested next waypoint, in an assisted condition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<CellRef>,
    /// The suggestion still to compute (off the writer thread).
    #[serde(skip)]
    pub assist: Option<AssistJob>,
}

/// `POST /api/participants/{code}/finish`.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct FinishRequest {
    /// The scenario being finished.
    pub scenario: usize,
}

/// `POST /api/participants/{code}/survey`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurveyRequest {
    /// Answers by question id (see [`crate::study_file::Answers`]); none given: every
    /// question left unanswered.
    #[serde(default)]
    pub answers: crate::study_file::Answers,
}

/// `POST /api/participants/{code}/withdraw`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WithdrawRequest {
    /// Must be true: withdrawing deletes everything and cannot be undone.
    pub confirm: bool,
}

/// The participant `code` names, if `session` is one of theirs; otherwise the same refusal
/// whether or not the code exists.
fn participant(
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
fn find_participant(conn: &Connection, raw: &str) -> Result<Option<ParticipantRow>> {
    if let Some(p) = store::participant_by_code(conn, raw.trim())? {
        return Ok(Some(p));
    }
    match normalise_code(raw) {
        Ok(code) => store::participant_by_code(conn, &code),
        Err(_) => Ok(None),
    }
}

/// Checks the recruitment parameters a link brought: a known kind and short, plain ids.
fn check_recruitment(r: Option<&Recruitment>) -> Result<Recruitment> {
    let Some(r) = r else {
        return Ok(Recruitment {
            via: "form".into(),
            ..Recruitment::default()
        });
    };
    if !matches!(r.via.as_str(), "form" | "link" | "prolific") {
        return Err(bad(format!(
            "recruitment.via {:?}: expected form, link or prolific",
            r.via
        )));
    }
    for (what, v) in [("study_id", &r.study_id), ("session_id", &r.session_id)] {
        if let Some(v) = v {
            let plain = !v.is_empty()
                && v.len() <= 64
                && v.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !plain {
                return Err(bad(format!(
                    "recruitment.{what}: 1..=64 letters, digits, '_' or '-' expected"
                )));
            }
        }
    }
    if r.via != "prolific" && (r.study_id.is_some() || r.session_id.is_some()) {
        return Err(bad(
            "recruitment: study and session ids come only with via = prolific",
        ));
    }
    Ok(r.clone())
}

/// The participant whose unexpired session `session` is (sessions live as long as their
/// cookies), if any.
fn session_owner(conn: &Connection, session: Option<&SecretHash>) -> Result<Option<i64>> {
    let Some(h) = session else {
        return Ok(None);
    };
    let cutoff = store::now_ms() - auth::SESSION_MAX_AGE.as_millis() as i64;
    store::session_participant(conn, h, cutoff)
}

/// Opens a new session for participant `id`; its secret.
fn open_session(conn: &Connection, id: i64, now: i64) -> Result<String> {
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

/// The field of `scenario`, which the participant's row says they run.
fn field_of<'a>(cfg: &'a StudyConfig, p: &ParticipantRow, scenario: usize) -> Result<&'a Field> {
    cfg.field(scenario).ok_or_else(|| {
        StudyError::Integrity(format!(
            "scenario {scenario} of {:?} is not configured",
            p.code
        ))
    })
}

/// The mission of `scenario` over `field` for `p`, rebuilt from `clicks` (`each` sees every
/// replayed reveal); each replayed reveal must equal the stored one, so a changed field or a
/// damaged row is caught instead of silently re-scored.
pub fn replay(
    field: &Field,
    p: &ParticipantRow,
    scenario: usize,
    clicks: &[ClickRow],
    mut each: impl FnMut(&ClickRow, &Reveal),
) -> Result<Mission> {
    let rules = MissionConfig {
        budget: p.budget,
        max_waypoints: p.max_waypoints,
        start: None,
    };
    let mut m = Mission::new(field.clone(), rules)?;
    for c in clicks {
        let r = m.tell(c.cell).map_err(|e| {
            StudyError::Integrity(format!(
                "replaying click {} of scenario {scenario}: {e}",
                c.seq
            ))
        })?;
        let same = r.samples.len() == c.revealed.len()
            && r.samples.iter().zip(&c.revealed).all(|(s, v)| {
                s.cell == Cell::new(v.col, v.row) && s.value.to_bits() == v.value.to_bits()
            });
        if !same {
            return Err(StudyError::Integrity(format!(
                "click {} of scenario {scenario} of {:?} revealed other cells than stored \
                 (were the scenario fields changed?)",
                c.seq, p.code
            )));
        }
        each(c, &r);
    }
    Ok(m)
}

fn replay_current(
    cfg: &StudyConfig,
    p: &ParticipantRow,
    scenario: usize,
    clicks: &[ClickRow],
) -> Result<Mission> {
    replay(field_of(cfg, p, scenario)?, p, scenario, clicks, |_, _| {})
}

/// The participant's current state.
pub fn state(cfg: &StudyConfig, conn: &Connection, p: &ParticipantRow) -> Result<State> {
    let flow = p.flow();
    let count = p.order.len();
    let base = State {
        code: p.code.clone(),
        stage: Stage::Done,
        position: count,
        count,
        practice: false,
        scenario: None,
        resume_key: None,
        completion_url: None,
        assist: None,
    };
    if p.withdrawn_ms.is_some() {
        return Ok(State {
            stage: Stage::Withdrawn,
            ..base
        });
    }
    if p.done_ms.is_some() {
        return Ok(State {
            completion_url: cfg.access.completion_url.clone(),
            ..base
        });
    }
    let Some(&id) = flow.get(p.step) else {
        return Ok(State {
            stage: Stage::Survey,
            ..base
        });
    };
    let clicks = store::clicks_of(conn, p.id, Some(id))?;
    let m = replay_current(cfg, p, id, &clicks)?;
    let grid = m.grid();
    let practice = id == PRACTICE_ID;
    let planner = cfg.assist_for(p, id);
    let assist = assist_due(cfg, p, id, &m);
    Ok(State {
        stage: Stage::Scenario,
        position: if practice {
            0
        } else {
            p.step + 1 - usize::from(p.practice)
        },
        practice,
        scenario: Some(ScenarioState {
            id,
            cols: grid.cols(),
            rows: grid.rows(),
            spacing_m: grid.spacing_m(),
            budget: p.budget,
            start: m.start().into(),
            samples: m.samples().iter().map(|&s| s.into()).collect(),
            waypoints: m.waypoints().iter().map(|&c| c.into()).collect(),
            budget_left: m.budget_left(),
            next_seq: clicks.len() + 1,
            done: m.is_done(),
            assisted: planner.is_some(),
            suggestion: None,
        }),
        assist,
        ..base
    })
}

/// Creates the participant `req.code` with a session and a resume key, or resumes them: with
/// a session of theirs (`session`, from the cookie) or with their resume key (then a new
/// session is opened for this browser). Anyone else is refused without learning anything.
pub fn join(
    cfg: &StudyConfig,
    conn: &Connection,
    req: &JoinRequest,
    session: Option<&SecretHash>,
    now: i64,
) -> Result<Joined> {
    let Some(p) = find_participant(conn, &req.code)? else {
        let code = normalise_code(&req.code)?;
        let consent = cfg.design.texts.consent.is_some();
        if consent && !req.consent {
            return Err(bad(
                "please read the consent text and tick the box to agree before you start",
            ));
        }
        if let Some(roster) = &cfg.access.roster
            && !roster.contains(&code)
        {
            return Err(forbidden(format!(
                "the code {code:?} is not on the study's list. Check it (it was given to you \
                 by the experimenter or in your invitation), or ask the experimenter."
            )));
        }
        let name = normalise_name(req.name.as_deref())?;
        let recruitment = check_recruitment(req.recruitment.as_ref())?;
        let ordinal = store::participant_count(conn)?;
        let row = ParticipantRow {
            id: 0,
            code,
            name,
            created_ms: now,
            order_kind: cfg.order,
            order: cfg.order_for(ordinal),
            practice: cfg.practice.is_some(),
            budget: cfg.budget,
            max_waypoints: cfg.max_waypoints,
            step: 0,
            done_ms: None,
            recruitment,
            study_version: (cfg.study_version > 0).then_some(cfg.study_version),
            conditions: cfg.conditions_for(ordinal),
            consent_ms: consent.then_some(now),
            withdrawn_ms: None,
            withdrawn_by: None,
        };
        let p = store::insert_participant(conn, &row)?;
        let key = new_resume_key(conn, p.id)?;
        let secret = open_session(conn, p.id, now)?;
        return Ok(Joined {
            state: State {
                resume_key: Some(key),
                ..state(cfg, conn, &p)?
            },
            new_session: Some(secret),
        });
    };
    if p.withdrawn_ms.is_some() {
        return Err(forbidden(format!(
            "the code {:?} has withdrawn from the study and its data are deleted; it cannot \
             be used again. Ask the experimenter if this is a mistake.",
            p.code
        )));
    }
    if session_owner(conn, session)? == Some(p.id) {
        return Ok(Joined {
            state: state(cfg, conn, &p)?,
            new_session: None,
        });
    }
    let Some(typed) = req.resume_key.as_deref().filter(|k| !k.trim().is_empty()) else {
        return Err(StudyError::Forbidden {
            message: format!(
                "the code {:?} is already in use. If it is yours and you began on another \
                 device or browser, enter the resume key you were shown when you began; \
                 otherwise check your code, or ask the experimenter.",
                p.code
            ),
            need_resume_key: true,
        });
    };
    let stored = store::resume_hash_of(conn, p.id)?;
    let given = auth::canonical_resume_key(typed);
    let matches = match (&stored, &given) {
        (Some(stored), Some(given)) => auth::same_secret(stored, &auth::hash(given)),
        _ => false,
    };
    if !matches {
        return Err(StudyError::Forbidden {
            message: "this resume key does not match the code. Check both (a key looks like \
                      ABCD-EFGH-JKMN-PQRS), or ask the experimenter for a resume link."
                .into(),
            need_resume_key: true,
        });
    }
    let secret = open_session(conn, p.id, now)?;
    Ok(Joined {
        state: State {
            resume_key: given.as_deref().map(auth::pretty_key),
            ..state(cfg, conn, &p)?
        },
        new_session: Some(secret),
    })
}

/// The state of participant `code`, for a session of theirs.
pub fn get(
    cfg: &StudyConfig,
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
) -> Result<State> {
    let p = participant(conn, code, session)?;
    state(cfg, conn, &p)
}

fn answer(seq: usize, revealed: Vec<CellValue>, m: &Mission) -> ClickAnswer {
    ClickAnswer {
        seq,
        revealed,
        samples: m.samples().len(),
        budget_left: m.budget_left(),
        position: m.position().into(),
        done: m.is_done(),
        suggestion: None,
        assist: None,
    }
}

/// The suggestion to compute for `p` on `scenario` in mission state `m`: in an assisted
/// condition, while the mission still takes clicks.
fn assist_due(
    cfg: &StudyConfig,
    p: &ParticipantRow,
    scenario: usize,
    m: &Mission,
) -> Option<AssistJob> {
    let planner = cfg.assist_for(p, scenario)?;
    if m.is_done() || m.budget_left() == 0 {
        return None;
    }
    Some(AssistJob {
        planner,
        participant: p.id,
        scenario,
        rules: MissionConfig {
            budget: p.budget,
            max_waypoints: p.max_waypoints,
            start: None,
        },
        waypoints: m.waypoints().to_vec(),
    })
}

/// Why `scenario` is not open for clicks or finishing, given the participant's progress.
fn not_open(p: &ParticipantRow, flow: &[usize], scenario: usize) -> StudyError {
    let at = flow.iter().position(|&s| s == scenario);
    match (at, flow.get(p.step)) {
        (Some(i), _) if i < p.step => conflict(format!("scenario {scenario} is already finished")),
        (_, Some(cur)) => conflict(format!(
            "scenario {scenario} is not open: the current scenario is {cur}"
        )),
        (_, None) => conflict("all scenarios are finished; the survey is next"),
    }
}

/// Applies a click (once: a retried identical click gets the stored answer). Run it in a
/// transaction (the server's writer does); `missions` saves replaying the stored clicks.
#[allow(clippy::too_many_arguments)]
pub fn click(
    cfg: &StudyConfig,
    conn: &Connection,
    missions: &mut Missions,
    board: &Board,
    code: &str,
    session: Option<&SecretHash>,
    req: &ClickRequest,
    now: i64,
) -> Result<ClickAnswer> {
    let p = participant(conn, code, session)?;
    let flow = p.flow();
    if !flow.contains(&req.scenario) {
        return Err(StudyError::NotFound(format!(
            "scenario {} is not one of this participant's scenarios",
            req.scenario
        )));
    }
    let made = store::click_count(conn, p.id, req.scenario)?;
    if req.seq >= 1 && req.seq <= made {
        let clicks = store::clicks_of(conn, p.id, Some(req.scenario))?;
        let stored = &clicks[req.seq - 1];
        let same = i64::try_from(stored.cell.col) == Ok(req.col)
            && i64::try_from(stored.cell.row) == Ok(req.row);
        if !same {
            return Err(conflict(format!(
                "click {} of scenario {} was already made at (col {}, row {}); the next click is {}",
                req.seq,
                req.scenario,
                stored.cell.col,
                stored.cell.row,
                made + 1
            )));
        }
        let m = replay_current(cfg, &p, req.scenario, &clicks[..req.seq])?;
        let mut ans = answer(req.seq, stored.revealed.clone(), &m);
        // A retried last click shows the suggestion for the next one again.
        if req.seq == made {
            ans.assist = assist_due(cfg, &p, req.scenario, &m);
        }
        return Ok(ans);
    }
    if p.done_ms.is_some() || flow.get(p.step) != Some(&req.scenario) {
        return Err(not_open(&p, &flow, req.scenario));
    }
    if req.seq != made + 1 {
        return Err(conflict(format!(
            "click number {} is out of order: the next click of scenario {} is {}",
            req.seq,
            req.scenario,
            made + 1
        )));
    }
    let mut m = match missions.take(p.id, req.scenario, made) {
        Some(m) => m,
        None => {
            let clicks = store::clicks_of(conn, p.id, Some(req.scenario))?;
            replay_current(cfg, &p, req.scenario, &clicks)?
        }
    };
    let (cell, r) = match apply(&mut m, req) {
        Ok(x) => x,
        Err(e) => {
            // A refused click changes nothing, so the mission stays valid.
            missions.put(p.id, req.scenario, m, made);
            return Err(e);
        }
    };
    let revealed: Vec<CellValue> = r.samples.iter().map(|&s| s.into()).collect();
    let planner = cfg.assist_for(&p, req.scenario);
    let suggestion = planner
        .and_then(|_| board.get(p.id, req.scenario, made))
        .map(|s| Suggestion {
            col: s.cell.col,
            row: s.cell.row,
            taken: s.cell == cell,
            decide_ms: (now - s.ready_ms).max(0),
            compute_us: s.compute_us,
        });
    let row = ClickRow {
        scenario: req.scenario,
        seq: req.seq,
        cell,
        t_ms: now,
        revealed,
        suggestion,
    };
    store::insert_click(conn, p.id, &row)?;
    let mut ans = answer(req.seq, row.revealed, &m);
    ans.assist = assist_due(cfg, &p, req.scenario, &m);
    missions.put(p.id, req.scenario, m, made + 1);
    Ok(ans)
}

/// The click `req` applied to `m`, or why not (then `m` is unchanged).
fn apply(m: &mut Mission, req: &ClickRequest) -> Result<(Cell, Reveal)> {
    let grid = *m.grid();
    let cell = grid.checked_cell(req.col, req.row).ok_or_else(|| {
        bad(format!(
            "(col {}, row {}) is off the {} x {} grid",
            req.col,
            req.row,
            grid.cols(),
            grid.rows()
        ))
    })?;
    if m.budget_left() == 0 {
        return Err(conflict("no samples are left in this scenario; finish it"));
    }
    if cell == m.position() {
        // A waypoint on the robot's own cell would reveal nothing (a double-click, say).
        return Err(conflict(
            "already here: the robot is on this square; choose another one",
        ));
    }
    if m.is_done() {
        return Err(conflict(
            "the waypoint limit of this scenario is reached; finish it",
        ));
    }
    let r = m.tell(cell).map_err(|e| conflict(e.to_string()))?;
    Ok((cell, r))
}

/// Ends the current scenario (allowed at any time) and moves on; finishing one already
/// finished answers the current state, so a retried request is harmless.
pub fn finish(
    cfg: &StudyConfig,
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
    req: &FinishRequest,
    now: i64,
) -> Result<State> {
    let mut p = participant(conn, code, session)?;
    let flow = p.flow();
    let Some(at) = flow.iter().position(|&s| s == req.scenario) else {
        return Err(StudyError::NotFound(format!(
            "scenario {} is not one of this participant's scenarios",
            req.scenario
        )));
    };
    if at < p.step {
        return state(cfg, conn, &p);
    }
    if at > p.step {
        return Err(not_open(&p, &flow, req.scenario));
    }
    store::insert_finish(conn, p.id, req.scenario, now)?;
    p.step += 1;
    store::set_step(conn, p.id, p.step)?;
    state(cfg, conn, &p)
}

/// Stores the survey answers (once; the same answers again answer the final state), checked
/// against the study's questions.
pub fn survey(
    cfg: &StudyConfig,
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
    req: &SurveyRequest,
    now: i64,
) -> Result<State> {
    let answers = cfg.design.check_answers(&req.answers)?;
    let p = participant(conn, code, session)?;
    if let Some(old) = store::survey_of(conn, p.id)? {
        if old.answers == answers {
            return state(cfg, conn, &p);
        }
        return Err(conflict("the survey was already submitted"));
    }
    if p.step < p.flow().len() {
        return Err(conflict("the survey comes after the last scenario"));
    }
    store::insert_survey(conn, p.id, &survey_row(&cfg.design, answers, now))?;
    let p = participant(conn, code, session)?;
    state(cfg, conn, &p)
}

/// The stored survey: the answers, with the paper's three questions also in their own
/// fields (the free texts with ids `strategy` and `changed`, and the strategies question).
fn survey_row(
    design: &crate::study_file::Design,
    answers: crate::study_file::Answers,
    now: i64,
) -> SurveyRow {
    use crate::study_file::QuestionKind;
    let text = |id: &str| {
        answers
            .get(id)
            .and_then(|v| v.as_str())
            .unwrap_or("")
            .to_string()
    };
    let strategies = design
        .survey
        .iter()
        .find(|q| q.kind == QuestionKind::Strategies)
        .and_then(|q| answers.get(&q.id));
    let chosen = strategies
        .and_then(|v| v["chosen"].as_array())
        .map(|a| {
            a.iter()
                .filter_map(|c| c.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let other = strategies
        .and_then(|v| v["other"].as_str())
        .unwrap_or("")
        .to_string();
    SurveyRow {
        strategy: text("strategy"),
        changed: text("changed"),
        strategies: chosen,
        other,
        t_ms: now,
        answers,
    }
}

/// Withdraws participant `code` at their own request (a session of theirs): deletes their
/// clicks, finishes, survey, name, sessions and resume key, and logs it. Explicit only.
pub fn withdraw(
    cfg: &StudyConfig,
    conn: &Connection,
    code: &str,
    session: Option<&SecretHash>,
    req: &WithdrawRequest,
    now: i64,
) -> Result<State> {
    if !req.confirm {
        return Err(bad(
            "withdrawing needs confirm: true (it deletes your data)",
        ));
    }
    let p = participant(conn, code, session)?;
    remove(conn, &p, "participant", now)?;
    let p = store::participant_by_code(conn, &p.code)?
        .ok_or_else(|| StudyError::Integrity("a withdrawn participant vanished".into()))?;
    state(cfg, conn, &p)
}

/// Removes participant `p`'s data on behalf of `by` (`participant` or `admin`), logged in the
/// audit table and the server log.
pub fn remove(conn: &Connection, p: &ParticipantRow, by: &str, now: i64) -> Result<()> {
    if p.withdrawn_ms.is_some() {
        return Ok(());
    }
    store::withdraw(conn, p.id, by, now)?;
    let action = if by == "admin" {
        "deleted"
    } else {
        "withdrawn"
    };
    store::audit(
        conn,
        action,
        Some((p.id, &p.code)),
        &format!("{action} by {by}: clicks, finishes, survey and sessions removed"),
    )?;
    tracing::info!(participant = %p.code, by, "{action}: the participant's data were removed");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::Store;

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
