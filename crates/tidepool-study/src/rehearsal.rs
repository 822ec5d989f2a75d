//! A study rehearsed by virtual participants: scripted agents play its scenarios in the
//! orders and conditions the server would give people (in an assisted condition they are
//! shown the server's suggestion and take it with a probability), written in the layout of
//! the export, so a study's report can be made before anyone takes part.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use serde_json::{Value, json};
use tidepool_core::planner::agents::{AGENTS, AgentInfo, agent_info};
use tidepool_core::planner::assisted::{Assistant, Assisted};
use tidepool_core::planner::{Planner, PlannerOpts};
use tidepool_core::record::{
    PARTICIPANTS_FILE, ParticipantRecord, RunKind, RunRecord, SurveyAnswers,
};
use tidepool_core::simulate::run_agent;
use tidepool_external::build_planner;

use crate::config::StudyConfig;
use crate::error::{Result, StudyError};
use crate::study_file::{Answers, Design, QuestionKind};

/// Who plays: the strategies (participant i follows strategy i modulo the list), each one's
/// probability of taking a suggestion, how many participants, and the agents' master seed.
#[derive(Debug, Clone)]
pub struct Cast {
    /// The strategies, in order.
    pub strategies: Vec<&'static AgentInfo>,
    /// Per strategy, the probability of taking a suggestion in an assisted condition.
    pub accept: Vec<f64>,
    /// Number of virtual participants.
    pub participants: usize,
    /// Master seed of the agents' streams (one per participant and scenario).
    pub seed: u64,
}

/// A strategy's own acceptance probability (`maxima=0.8` on the command line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcceptFor {
    /// The strategy.
    pub strategy: &'static AgentInfo,
    /// Its probability of taking a suggestion.
    pub p: f64,
}

/// A strategy's probability written other than `STRATEGY=P`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AcceptForError {
    /// No `=`.
    #[error("expected STRATEGY=P, e.g. maxima=0.8")]
    Form,
    /// P is not a number.
    #[error("{0:?} is not a number")]
    NotANumber(String),
    /// STRATEGY is none of the agents'.
    #[error(transparent)]
    Strategy(#[from] UnknownStrategy),
}

impl std::str::FromStr for AcceptFor {
    type Err = AcceptForError;

    /// `maxima=0.8`: the strategy with or without its `agent_` prefix, then the probability
    /// (its range is checked by [`Cast::new`]).
    fn from_str(item: &str) -> std::result::Result<AcceptFor, AcceptForError> {
        let (name, p) = item.split_once('=').ok_or(AcceptForError::Form)?;
        let p = p.trim();
        Ok(AcceptFor {
            strategy: strategy(name)?,
            p: p.parse()
                .map_err(|_| AcceptForError::NotANumber(p.to_string()))?,
        })
    }
}

impl Cast {
    /// `strategies` (all four when empty) with probability `accept` of taking a suggestion,
    /// except where `accept_for` names a strategy's own; checked: probabilities in [0, 1],
    /// each `accept_for` strategy among those played, at least one participant.
    pub fn new(
        strategies: Vec<&'static AgentInfo>,
        accept: f64,
        accept_for: &[AcceptFor],
        participants: usize,
        seed: u64,
    ) -> Result<Cast> {
        let bad = |m: String| Err(StudyError::Config(m));
        if participants == 0 {
            return bad("the number of participants must be at least 1".into());
        }
        let strategies = if strategies.is_empty() {
            AGENTS.iter().collect()
        } else {
            strategies
        };
        let probability = |p: f64| (0.0..=1.0).contains(&p);
        if !probability(accept) {
            return bad(format!(
                "acceptance: {accept} is not a probability in [0, 1]"
            ));
        }
        let mut out = vec![accept; strategies.len()];
        for a in accept_for {
            if !probability(a.p) {
                return bad(format!(
                    "acceptance of {}: {} is not a probability in [0, 1]",
                    a.strategy.short, a.p
                ));
            }
            let mut found = false;
            for (slot, s) in out.iter_mut().zip(&strategies) {
                if s.kind == a.strategy.kind {
                    *slot = a.p;
                    found = true;
                }
            }
            if !found {
                return bad(format!(
                    "acceptance of {}: the strategy is not among those played",
                    a.strategy.short
                ));
            }
        }
        Ok(Cast {
            strategies,
            accept: out,
            participants,
            seed,
        })
    }
}

/// A name that is no agent strategy; its message lists the known ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown strategy {name:?} (known: {})", known_strategies())]
pub struct UnknownStrategy {
    /// The name given (trimmed).
    pub name: String,
}

/// The strategies' short names, for [`UnknownStrategy`]'s message.
fn known_strategies() -> String {
    let known: Vec<&str> = AGENTS.iter().map(|a| a.short).collect();
    known.join(", ")
}

/// A strategy by its name, with or without the `agent_` prefix.
pub fn strategy(name: &str) -> std::result::Result<&'static AgentInfo, UnknownStrategy> {
    agent_info(name.trim()).ok_or_else(|| UnknownStrategy {
        name: name.trim().to_string(),
    })
}

/// One virtual participant's rehearsal: their record and their runs in play order.
#[derive(Debug, Clone)]
pub struct Played {
    /// The participant record (code, order, strategy, survey, conditions).
    pub participant: ParticipantRecord,
    /// Their runs.
    pub runs: Vec<RunRecord>,
}

/// Runs participant `i` of `cast` through `cfg`'s scenarios, in the order and conditions the
/// server would give the i-th person to join. `survey` adds stand-in answers to the study
/// file's own questions (a rehearsal of a study file).
pub fn play(cfg: &StudyConfig, cast: &Cast, i: usize, survey: bool) -> Result<Played> {
    let k = i % cast.strategies.len();
    let info = cast.strategies[k];
    let code = format!("agent-{:02}-{}", i + 1, info.short.replace('_', "-"));
    let rules = cfg.mission();
    let order = cfg.order_for(i as u64);
    let conditions = cfg.conditions_for(i as u64);
    let mut runs = Vec::with_capacity(order.len());
    for &id in &order {
        let field = cfg
            .field(id)
            .ok_or_else(|| StudyError::Config(format!("scenario {id} is not in the study")))?;
        let own = info.kind.build(&PlannerOpts::default());
        // The server numbers participants from 1 in joining order: the same suggestions.
        let mut planner: Box<dyn Planner> = match cfg.design.assist(&conditions[&id]) {
            Some(robot) => Box::new(Assisted::new(
                own,
                Assistant {
                    robot: robot.clone(),
                    build: build_planner,
                },
                cast.accept[k],
                i as u64 + 1,
                id,
            )?),
            None => own,
        };
        let run = run_agent(field, id, planner.as_mut(), rules, &code, i, cast.seed)
            .map_err(|e| StudyError::Config(format!("{code} on scenario {id}: {e}")))?;
        runs.push(run);
    }
    let participant = ParticipantRecord {
        code: code.clone(),
        kind: RunKind::Agent,
        folder: code,
        order,
        order_kind: cfg.order,
        strategy: Some(info.name().to_string()),
        survey: Some(SurveyAnswers {
            strategy: info.description.to_string(),
            changed: String::new(),
            strategies: info.survey.iter().map(|s| s.to_string()).collect(),
            other: String::new(),
            answers: if survey {
                agent_answers(&cfg.design, info, i)
            } else {
                Answers::default()
            },
        }),
        recruitment: None,
        study_version: None,
        conditions: if survey { conditions } else { BTreeMap::new() },
    };
    Ok(Played { participant, runs })
}

/// An agent's answers to a study file's survey: its strategy in the strategies question and
/// the free text `strategy`, and, as rehearsal stand-ins, participant `i`'s share of every
/// required or grouping question (option `i` modulo the options, the smallest number, ...).
fn agent_answers(design: &Design, info: &AgentInfo, i: usize) -> Answers {
    use QuestionKind as K;
    let mut out = Answers::new();
    for q in &design.survey {
        let grouping = design.group_by.as_deref() == Some(q.id.as_str());
        let v: Option<Value> = match &q.kind {
            K::Strategies => Some(json!({"chosen": info.survey, "other": ""})),
            K::FreeText if q.id == "strategy" => Some(json!(info.description)),
            _ if !(q.required || grouping) => None,
            K::FreeText | K::ShortText => Some(json!("(a scripted agent)")),
            K::SingleChoice { options } => Some(json!(options[i % options.len()])),
            K::MultipleChoice { options } => Some(json!([options[i % options.len()]])),
            K::Number { min, .. } => Some(json!(min)),
            K::Likert { points, .. } => Some(json!(i % points + 1)),
        };
        if let Some(v) = v {
            out.insert(q.id.clone(), v);
        }
    }
    out
}

/// What a rehearsal's `manifest.json` records beside its runs.
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    /// The tool and its version.
    pub tool: String,
    /// The version of the tool.
    pub version: String,
    /// The command line.
    pub command: Vec<String>,
    /// The agents' master seed.
    pub seed: u64,
    /// The order rule.
    pub order: crate::config::Order,
    /// The random orders' seed.
    pub order_seed: u64,
    /// Number of virtual participants.
    pub participants: usize,
    /// The strategies' planner names, in play order.
    pub strategies: Vec<&'static str>,
    /// The study file rehearsed, if any.
    pub study: Option<String>,
    /// Each strategy's (short name's) acceptance probability.
    pub accept: BTreeMap<&'static str, f64>,
}

impl Manifest {
    /// The manifest of rehearsing `cfg` with `cast` (`study`: the study file's name).
    pub fn new(
        cfg: &StudyConfig,
        cast: &Cast,
        study: Option<String>,
        command: Vec<String>,
    ) -> Self {
        Manifest {
            tool: "tidepool".into(),
            version: tidepool_core::io::VERSION.to_string(),
            command,
            seed: cast.seed,
            order: cfg.order,
            order_seed: cfg.order_seed,
            participants: cast.participants,
            strategies: cast.strategies.iter().map(|s| s.name()).collect(),
            study,
            accept: cast
                .strategies
                .iter()
                .zip(&cast.accept)
                .map(|(s, p)| (s.short, *p))
                .collect(),
        }
    }
}

/// Writes one participant's run files into `dir/<code>/` (the export's layout).
pub fn write_played(dir: &Path, cfg: &StudyConfig, played: &Played) -> Result<()> {
    let folder = dir.join(&played.participant.folder);
    for run in &played.runs {
        let grid = cfg
            .field(run.scenario)
            .map(|f| *f.grid())
            .ok_or_else(|| StudyError::Integrity(format!("no scenario {}", run.scenario)))?;
        tidepool_core::io::write_run_files(&folder, run, &grid)?;
    }
    Ok(())
}

/// Plays every participant of `cast` through `cfg` (see [`play`]) and writes each one's run
/// files into `dir` as soon as they are played, telling `played` of each; returns the
/// participant records for [`write_records`].
pub fn rehearse(
    dir: &Path,
    cfg: &StudyConfig,
    cast: &Cast,
    survey: bool,
    mut played: impl FnMut(&Played),
) -> Result<Vec<ParticipantRecord>> {
    tidepool_core::io::create_dir(dir)?;
    let mut participants = Vec::with_capacity(cast.participants);
    for i in 0..cast.participants {
        let p = play(cfg, cast, i, survey)?;
        write_played(dir, cfg, &p)?;
        played(&p);
        participants.push(p.participant);
    }
    Ok(participants)
}

/// Writes `participants.json` and `manifest.json` into `dir`, after every participant's
/// runs.
pub fn write_records(
    dir: &Path,
    participants: &[ParticipantRecord],
    manifest: &Manifest,
) -> Result<()> {
    tidepool_core::io::write_json_file(&dir.join(PARTICIPANTS_FILE), participants)?;
    tidepool_core::io::write_json_file(&dir.join("manifest.json"), manifest)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_strategy_is_found_by_its_name_and_an_unknown_one_is_named() {
        assert_eq!(strategy(" agent_maxima ").unwrap().short, "maxima");
        assert_eq!(strategy("maxima").unwrap().short, "maxima");
        let e = strategy(" luck ").unwrap_err();
        assert_eq!(e.name, "luck");
        assert_eq!(
            e.to_string(),
            "unknown strategy \"luck\" (known: coverage, maxima, boundaries, coverage_boundaries)"
        );
    }

    #[test]
    fn an_acceptance_is_read_as_strategy_equals_p_and_a_bad_one_says_which_part() {
        let a: AcceptFor = " agent_maxima = 0.8".parse().unwrap();
        assert_eq!((a.strategy.short, a.p), ("maxima", 0.8));
        assert_eq!("maxima".parse::<AcceptFor>(), Err(AcceptForError::Form));
        assert_eq!(
            "maxima=most".parse::<AcceptFor>(),
            Err(AcceptForError::NotANumber("most".into()))
        );
        assert!(matches!(
            "luck=0.5".parse::<AcceptFor>(),
            Err(AcceptForError::Strategy(UnknownStrategy { .. }))
        ));
    }
}
