//! `tidepool agents`: virtual participants play the human study's scenarios in the orders
//! the server would give them, written in the layout of `tidepool export`, so that a study
//! can be rehearsed and its report made before any person takes part
//! (`tidepool_study::rehearsal`).

use std::path::PathBuf;

use anyhow::{Context, Result};
use tidepool_core::planner::agents::AgentInfo;
use tidepool_study::StudyConfig;
use tidepool_study::rehearsal::{self, AcceptFor, Cast, Manifest};
use tidepool_study::source::to_study;

use super::serve::{OrderArgs, study_scenarios};

/// Arguments of `tidepool agents`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario folder the study runs with; created with the paper set (seed 1) when absent.
    #[arg(long, default_value = "study-scenarios")]
    scenarios: PathBuf,
    /// Number of virtual participants; participant i follows strategy i modulo the list.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..))]
    participants: u64,
    /// Strategies, comma-separated, with or without the `agent_` prefix (default: all four:
    /// coverage, maxima, boundaries, coverage_boundaries).
    #[arg(long, value_delimiter = ',', value_parser = rehearsal::strategy)]
    strategies: Vec<&'static AgentInfo>,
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
    accept_for: Vec<AcceptFor>,
}

/// Runs every virtual participant on every scenario of the study and writes their files.
pub fn run(a: Args) -> Result<()> {
    let cast = Cast::new(
        a.strategies.clone(),
        a.accept,
        &a.accept_for,
        usize::try_from(a.participants).context("--participants")?,
        a.seed,
    )?;
    // The server's configuration, so that orders, rules and conditions are those a person
    // would get.
    let study = super::serve::read_study(a.study.as_deref())?;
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
    cfg.check().context("the study's scenarios")?;
    let mut runs = 0;
    let participants = rehearsal::rehearse(&a.out, &cfg, &cast, study.is_some(), |played| {
        let clicks: usize = played.runs.iter().map(|r| r.waypoints.len()).sum();
        eprintln!(
            "{}: {} scenarios ({} order), {clicks} clicks",
            played.participant.code,
            played.runs.len(),
            cfg.order.name()
        );
        runs += played.runs.len();
    })?;
    let manifest = Manifest::new(
        &cfg,
        &cast,
        study.as_ref().map(|s| s.source.0.clone()),
        std::env::args().collect(),
    );
    rehearsal::write_records(&a.out, &participants, &manifest)?;
    println!(
        "{} virtual participants, {runs} runs (seed {}, {} order) written to {}",
        participants.len(),
        a.seed,
        cfg.order.name(),
        a.out.display()
    );
    Ok(())
}
