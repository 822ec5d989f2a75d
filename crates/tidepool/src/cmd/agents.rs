//! `tidepool agents`: virtual participants play the human study's scenarios in the orders
//! the server would give them, written in the layout of `tidepool export`, so that a study
//! can be rehearsed and its report made before any person takes part.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tidepool_core::planner::agents::{AGENTS, AgentInfo, agent_info};
use tidepool_core::planner::{AGENT_STRATEGIES, PlannerOpts, by_name};
use tidepool_core::record::{PARTICIPANTS_FILE, ParticipantRecord, RunKind, SurveyAnswers};
use tidepool_core::simulate::run_agent;
use tidepool_study::StudyConfig;

use super::serve::{OrderArgs, study_scenarios, to_study};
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
    let scenarios = study_scenarios(&a.scenarios)?;
    // The server's configuration, so that orders and rules are those a person would get.
    let mut cfg = StudyConfig::new(to_study(&scenarios), "virtual-participants");
    a.order.apply(&mut cfg);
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
        let mut waypoints = 0;
        for &id in &order {
            let field = cfg
                .field(id)
                .with_context(|| format!("scenario {id} is not in the study"))?;
            let mut planner = by_name(info.name, &PlannerOpts::default())?;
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
                answers: Default::default(),
            }),
            recruitment: None,
            study_version: None,
            conditions: Default::default(),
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
