//! The survey after the last scenario: the answers checked against the study's questions and
//! stored once (the same answers again are harmless), with the paper's three questions also
//! in fields of their own for the report's strategy groups.

use rusqlite::Connection;
use serde::Deserialize;

use crate::auth::SecretHash;
use crate::config::StudyConfig;
use crate::error::{Result, conflict};
use crate::store::{self, SurveyRow};

use super::access::participant;
use super::{State, state};

/// The strategies a participant may tick in the survey.
pub const STRATEGIES: [&str; 4] = ["coverage", "maxima", "boundaries", "other"];

/// `POST /api/participants/{code}/survey`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurveyRequest {
    /// Answers by question id (see [`crate::study_file::Answers`]); none given: every
    /// question left unanswered.
    #[serde(default)]
    pub answers: crate::study_file::Answers,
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
