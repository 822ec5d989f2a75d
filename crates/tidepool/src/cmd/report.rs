//! `tidepool report`: the study report from a study database and/or run folders (people,
//! scripted agents, robots), and optionally robots on many fresh scenarios.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use tidepool_core::io::scenarios_beside;
use tidepool_core::record::{ParticipantRecord, RunKind, RunRecord};
use tidepool_eval::evaluation::Truth;
use tidepool_eval::report::{ManySet, Provenance, ReportConfig, StudySet, build};
use tidepool_eval::results::MadeBy;
use tidepool_study::Store;

use super::common::{
    EvalArgs, LoadedScenario, StatsArgs, VERSION, load_runs, load_scenarios, with_threads,
};
use tidepool_study::source::to_study;

use super::serve::{read_study, study_scenarios};
use crate::progress::Bars;

/// Arguments of `tidepool report`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A study database: its participants' runs, orders and survey answers.
    #[arg(long)]
    db: Option<PathBuf>,
    /// The fields of the study. When not given: the `scenarios/` folder that a `tidepool
    /// reproduce` folder holds beside the `runs/` given to --runs, else `study-scenarios`
    /// (created with the paper set, seed 1, when absent).
    #[arg(long)]
    scenarios: Option<PathBuf>,
    /// Folders (or files) of run records on the study's fields: robot runs from
    /// `tidepool reproduce`, exported human runs, `tidepool agents` runs; a folder's
    /// participants.json gives its participants' orders and surveys.
    #[arg(long, num_args = 1..)]
    runs: Vec<PathBuf>,
    /// A `tidepool reproduce --scenarios N` folder: robots on many fresh scenarios.
    #[arg(long)]
    many: Option<PathBuf>,
    /// A sweep folder: merge it (its tables and figures in DIR/merged), as
    /// `tidepool sweep merge DIR` does, instead of a study report.
    #[arg(long, conflicts_with_all = ["db", "runs", "many"])]
    sweep: Option<PathBuf>,
    #[command(flatten)]
    eval: EvalArgs,
    #[command(flatten)]
    stats: StatsArgs,
    /// Worker threads.
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder: index.html, figures/, tables/.
    #[arg(long, default_value = "out/report")]
    out: PathBuf,
    /// Group participants by their answer to this single-choice survey question (e.g.
    /// `background`): tables/groups, group_tests, table1_by_group and per_field_by_group.
    /// Default: the study file's `group_by`.
    #[arg(long)]
    group_by: Option<String>,
    /// The study file the runs were taken under: its fields (unless --scenarios is given),
    /// its `group_by`, and which planner assists in which condition (for the comparison of
    /// the participants with the planner alone).
    #[arg(long)]
    study: Option<PathBuf>,
}

/// The "made by" line of a folder of runs, from its manifest.
fn made_by(p: &Path) -> Option<String> {
    let m = MadeBy::of(p)?;
    Some(format!(
        "{} made by `{}` (tidepool {})",
        p.display(),
        m.command.join(" "),
        m.version
    ))
}

fn truths(s: &[LoadedScenario]) -> Vec<Truth<'_>> {
    s.iter().map(Truth::from).collect()
}

/// Refuses a run that appears twice (e.g. a database and its own export both given).
fn check_unique(runs: &[RunRecord]) -> Result<()> {
    let mut seen = HashSet::new();
    for r in runs {
        let kind = r.kind.name();
        if !seen.insert((r.who.clone(), kind, r.scenario, r.seed)) {
            bail!(
                "the {kind} run of {:?} on scenario {} (seed {}) was given twice; \
                 pass a database or its export, not both",
                r.who,
                r.scenario,
                r.seed
            );
        }
    }
    Ok(())
}

/// The scenario folder the report scores on: `given`; else, without a database, the
/// `scenarios/` folder beside `runs/` of the --runs folders that come from `tidepool
/// reproduce`; else `study-scenarios`.
fn fields_folder(given: Option<&Path>, with_db: bool, runs: &[PathBuf]) -> Result<PathBuf> {
    if let Some(g) = given {
        return Ok(g.to_path_buf());
    }
    let default = PathBuf::from("study-scenarios");
    if with_db {
        return Ok(default);
    }
    Ok(scenarios_beside(runs)
        .context("say which with --scenarios")?
        .unwrap_or(default))
}

pub fn run(a: Args) -> Result<()> {
    if let Some(dir) = &a.sweep {
        return super::sweep::merge_cmd(dir);
    }
    if a.db.is_none() && a.runs.is_empty() && a.many.is_none() {
        bail!("nothing to report: give --db, --runs or --many");
    }
    let Some(stats) = a.stats.config() else {
        bail!("--resamples must be at least 1: the report shows intervals");
    };
    if let Some(db) = a.db.as_ref().filter(|d| !d.exists()) {
        bail!("{}: no such study database", db.display());
    }
    let study_file = read_study(a.study.as_deref())?;
    let (fields, scenarios) = match (&study_file, &a.scenarios) {
        (Some(st), None) => (
            format!("the study file {}", st.source.0),
            st.scenarios.clone(),
        ),
        _ => {
            let f = fields_folder(a.scenarios.as_deref(), a.db.is_some(), &a.runs)?;
            let sc = study_scenarios(&f)?;
            (f.display().to_string(), sc)
        }
    };
    let mut runs: Vec<RunRecord> = Vec::new();
    let mut participants: Vec<ParticipantRecord> = Vec::new();
    let mut sources = vec![format!("fields: {fields}")];
    if let Some(st) = &study_file {
        sources.push(format!("study file: {}", st.source.0));
    }
    if let Some(db) = &a.db {
        let store = Store::open(db).with_context(|| format!("opening {}", db.display()))?;
        let all = tidepool_study::export::gather(&store, &to_study(&scenarios))?;
        for p in &all {
            participants.push(p.record());
            runs.extend(p.runs.iter().cloned());
        }
        sources.push(format!(
            "study database: {} ({} participants)",
            db.display(),
            all.len()
        ));
    }
    if !a.runs.is_empty() {
        for p in &a.runs {
            sources.push(format!("runs: {}", p.display()));
            sources.extend(made_by(p));
        }
        let set = load_runs(&a.runs, &scenarios, RunKind::Human)?;
        runs.extend(set.runs);
        participants.extend(set.participants);
    }
    check_unique(&runs)?;
    let mut codes = HashSet::new();
    for p in &participants {
        if !codes.insert(p.code.clone()) {
            bail!(
                "participant {:?} is listed twice (a database and its export?)",
                p.code
            );
        }
    }
    let many_scenarios = match &a.many {
        Some(d) => Some(load_scenarios(&d.join("scenarios")).with_context(|| {
            format!(
                "{}: expected a `tidepool reproduce --scenarios N` folder",
                d.display()
            )
        })?),
        None => None,
    };
    let many_runs = match (&a.many, &many_scenarios) {
        (Some(d), Some(sc)) => {
            let r = load_runs(&[d.join("runs")], sc, RunKind::Robot)?.runs;
            sources.push(format!(
                "many scenarios: {} ({} runs)",
                d.display(),
                r.len()
            ));
            sources.extend(made_by(d));
            Some(r)
        }
        _ => None,
    };
    let mut seeds: Vec<u64> = runs
        .iter()
        .chain(many_runs.iter().flatten())
        .filter(|r| r.kind == RunKind::Robot)
        .map(|r| r.seed)
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    let design = study_file.as_ref().map(|st| &st.file.design);
    let assists = design
        .map(|d| {
            d.conditions
                .iter()
                .filter_map(|c| Some((c.name.clone(), c.assist?)))
                .collect()
        })
        .unwrap_or_default();
    let cfg = ReportConfig {
        eval: a.eval.config()?,
        stats,
        group_by: a
            .group_by
            .clone()
            .or_else(|| design.and_then(|d| d.group_by.clone())),
        assists,
    };
    let prov = Provenance {
        tool: format!("tidepool {VERSION}"),
        command: std::env::args().collect(),
        sources,
        seeds,
    };
    let study = StudySet {
        truths: truths(&scenarios),
        runs,
        participants,
    };
    let many = match (&a.many, &many_scenarios, many_runs) {
        (Some(d), Some(sc), Some(r)) => Some(ManySet {
            truths: truths(sc),
            runs: r,
            source: d.display().to_string(),
        }),
        _ => None,
    };
    let bars = Bars::new();
    let summary = with_threads(a.threads, || {
        build(&study, many.as_ref(), &cfg, &prov, &a.out, &bars)
    })??;
    bars.finish();
    for x in &summary.excluded {
        eprintln!(
            "warning: left out the {} run of {:?} on scenario {} ({} samples): {}",
            x.kind, x.who, x.scenario, x.samples, x.reason
        );
    }
    eprintln!(
        "report: {} files in {}; open {}",
        summary.files.len(),
        a.out.display(),
        a.out.join("index.html").display()
    );
    Ok(())
}
