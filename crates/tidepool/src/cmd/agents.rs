//! `tidepool agents`: virtual participants play the human study's scenarios in the orders
//! the server would give them, written in the layout of `tidepool export`, so that a study
//! can be rehearsed and its report made before any person takes part.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tidepool_core::planner::agents::{AGENTS, AgentInfo, agent_info};
use tidepool_core::planner::assisted::Assisted;
use tidepool_core::planner::{AGENT_STRATEGIES, Planner, PlannerOpts, by_name};
use tidepool_core::record::{PARTICIPANTS_FILE, ParticipantRecord, RunKind, SurveyAnswers};
use tidepool_core::simulate::run_agent;
use tidepool_study::StudyConfig;

use super::serve::{LoadedStudy, OrderArgs, study_scenarios, to_study};
use crate::output::{ensure_dir, write_json};

/// Arguments of `tidepool agents`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario folder the study runs with; created with the paper set (seed 1) when absent.
    #[arg(long, default_value = "study-scenarios")]
    scenarios: PathBuf,
    /// Number of virtual participants; participant i follows strategy i modulo the list.
    #[arg(long, default_value_t = 4)]
    participants: usize,
    /// Strategies, comma-separated, with or without the `agent_` prefix (default: all four:
    /// coverage, maxima, boundaries, coverage_boundaries).
    #[arg(long, value_delimiter = ',')]
    strategies: Option<Vec<String>>,
    /// Scenario orders, chosen as the server would choose them.
    #[command(flatten)]
    order: OrderArgs,
    /// Master seed of the agents' random streams (one per participant and scenario).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: <code>/scenario_NN_samples.csv and _run.json, and participants.json.
    #[arg(long, default_value = "out/agents")]
    out: PathBuf,
    /// Rehearse a study file: its fields, rules, order rule and conditions (instead of
    /// --scenarios and --order). In an assisted condition each agent is shown the server's
    /// suggestion at every step and takes it with its acceptance probability.
    #[arg(long, conflicts_with_all = ["scenarios", "order", "order_seed"])]
    study: Option<PathBuf>,
    /// Probability that an agent takes a suggestion (assisted conditions).
    #[arg(long, default_value_t = 0.5)]
    accept: f64,
    /// Per strategy STRATEGY=P (e.g. maxima=0.8,coverage=0.2), overriding --accept.
    #[arg(long, value_delimiter = ',')]
    accept_for: Vec<String>,
}

/// Each strategy's probability of taking a suggestion: `default`, or what `--accept-for`
/// names for it.
fn acceptance(default: f64, per: &[String], chosen: &[&AgentInfo]) -> Result<Vec<f64>> {
    let check = |what: &str, p: f64| {
        if (0.0..=1.0).contains(&p) {
            Ok(p)
        } else {
            bail!("{what}: {p} is not a probability in [0, 1]")
        }
    };
    let default = check("--accept", default)?;
    let mut out = vec![default; chosen.len()];
    for item in per {
        let Some((name, p)) = item.split_once('=') else {
            bail!("--accept-for {item:?}: expected STRATEGY=P, e.g. maxima=0.8");
        };
        let p: f64 = p
            .trim()
            .parse()
            .with_context(|| format!("--accept-for {item:?}: {p:?} is not a number"))?;
        let p = check(&format!("--accept-for {item:?}"), p)?;
        let Some(info) = agent_info(name.trim()) else {
            bail!("--accept-for {item:?}: unknown strategy {name:?}");
        };
        let mut found = false;
        for (slot, c) in out.iter_mut().zip(chosen) {
            if c.name == info.name {
                *slot = p;
                found = true;
            }
        }
        if !found {
            bail!("--accept-for {item:?}: {name} is not among the strategies played");
        }
    }
    Ok(out)
}

/// An agent's answers to a study file's survey: its strategy in the strategies question and
/// the free text `strategy`, and, as rehearsal stand-ins, participant `i`'s share of every
/// required or grouping question (option `i` modulo the options, the smallest number, ...).
fn agent_answers(
    design: &tidepool_study::study_file::Design,
    info: &AgentInfo,
    i: usize,
) -> tidepool_study::study_file::Answers {
    use serde_json::{Value, json};
    use tidepool_study::study_file::QuestionKind as K;
    let mut out = tidepool_study::study_file::Answers::new();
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

/// The strategies named on the command line, checked, in order.
fn strategies(names: Option<&[String]>) -> Result<Vec<&'static AgentInfo>> {
    let Some(names) = names else {
        return Ok(AGENTS.iter().collect());
    };
    let known = || {
        AGENT_STRATEGIES
            .iter()
            .map(|n| n.trim_start_matches("agent_"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = Vec::new();
    for n in names.iter().map(|n| n.trim()) {
        match agent_info(n) {
            Some(a) => out.push(a),
            None => bail!("--strategies: unknown strategy {n:?} (known: {})", known()),
        }
    }
    if out.is_empty() {
        bail!("--strategies: name at least one of {}", known());
    }
    Ok(out)
}

/// Runs every virtual participant on every scenario of the study and writes their files.
pub fn run(a: Args) -> Result<()> {
    if a.participants == 0 {
        bail!("--participants must be at least 1");
    }
    let chosen = strategies(a.strategies.as_deref())?;
    let accept = acceptance(a.accept, &a.accept_for, &chosen)?;
    // The server's configuration, so that orders, rules and conditions are those a person
    // would get.
    let study = a.study.as_deref().map(LoadedStudy::read).transpose()?;
    let mut cfg = match &study {
        Some(s) => s.config("virtual-participants".into()),
        None => {
            let scenarios = study_scenarios(&a.scenarios)?;
            let mut cfg = StudyConfig::new(to_study(&scenarios), "virtual-participants");
            a.order.apply(&mut cfg);
            cfg
        }
    };
    cfg.study_version = 1;
    let order_kind = cfg.order;
    cfg.check().context("the study's scenarios")?;
    let rules = cfg.mission();
    ensure_dir(&a.out)?;
    let mut participants = Vec::with_capacity(a.participants);
    let mut runs = 0;
    for i in 0..a.participants {
        let info = chosen[i % chosen.len()];
        let code = format!("agent-{:02}-{}", i + 1, info.short.replace('_', "-"));
        let dir = a.out.join(&code);
        let order = cfg.order_for(i as u64);
        let conditions = cfg.conditions_for(i as u64);
        let mut waypoints = 0;
        for &id in &order {
            let field = cfg
                .field(id)
                .with_context(|| format!("scenario {id} is not in the study"))?;
            let own = by_name(info.name, &PlannerOpts::default())?;
            let assist = cfg.design.assist(&conditions[&id]);
            // The server numbers participants from 1 in joining order: the same suggestions.
            let mut planner: Box<dyn Planner> = match assist {
                Some(name) => Box::new(Assisted::new(
                    own,
                    name,
                    accept[i % chosen.len()],
                    i as u64 + 1,
                    id,
                )?),
                None => own,
            };
            let run = run_agent(field, id, planner.as_mut(), rules, &code, i, a.seed)
                .with_context(|| format!("{code} on scenario {id}"))?;
            tidepool_core::io::write_run_files(&dir, &run, field.grid())?;
            waypoints += run.waypoints.len();
            runs += 1;
        }
        eprintln!(
            "{code}: {} scenarios ({} order), {waypoints} clicks",
            order.len(),
            order_kind.name()
        );
        participants.push(ParticipantRecord {
            code: code.clone(),
            kind: RunKind::Agent,
            folder: code,
            order,
            order_kind: order_kind.name().to_string(),
            strategy: Some(info.name.to_string()),
            survey: Some(SurveyAnswers {
                strategy: info.description.to_string(),
                changed: String::new(),
                strategies: info.survey.iter().map(|s| s.to_string()).collect(),
                other: String::new(),
                answers: match &study {
                    Some(_) => agent_answers(&cfg.design, info, i),
                    None => Default::default(),
                },
            }),
            recruitment: None,
            study_version: None,
            conditions: if study.is_some() {
                conditions
            } else {
                Default::default()
            },
        });
    }
    write_json(&a.out.join(PARTICIPANTS_FILE), &participants)?;
    write_json(
        &a.out.join("manifest.json"),
        &serde_json::json!({
            "tool": "tidepool", "version": super::common::VERSION,
            "command": std::env::args().collect::<Vec<_>>(),
            "seed": a.seed, "order": order_kind.name(), "order_seed": a.order.order_seed, "participants": a.participants,
            "strategies": chosen.iter().map(|c| c.name).collect::<Vec<_>>(),
            "study": study.as_ref().map(|s| &s.source.0),
            "accept": chosen.iter().zip(&accept).map(|(c, p)| (c.short, *p)).collect::<std::collections::BTreeMap<_, _>>(),
        }),
    )?;
    println!(
        "{} virtual participants, {runs} runs (seed {}, {} order) written to {}",
        participants.len(),
        a.seed,
        order_kind.name(),
        a.out.display()
    );
    Ok(())
}
