//! Joining the study: a new code becomes a participant with their scenario order, conditions,
//! resume key and a session (after consent and the roster's check, when the study has them);
//! a known code is resumed with a session of theirs or with their resume key.

use rusqlite::Connection;
use serde::Deserialize;
use tidepool_core::record::Recruitment;

use crate::auth::{self, SecretHash};
use crate::codes::{normalise_code, normalise_name};
use crate::config::StudyConfig;
use crate::error::{Result, StudyError, bad, forbidden};
use crate::store::{self, ParticipantRow};

use super::access::{find_participant, new_resume_key, open_session, session_owner};
use super::{State, state};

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
