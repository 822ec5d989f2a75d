//! `tidepool report`: the study report from a study database and/or run folders (people,
//! scripted agents, robots), and optionally robots on many fresh scenarios.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use tidepool_eval::report::{Gathered, ManyRuns, Provenance, ReportConfig, build};
use tidepool_eval::runs::scenarios_beside;
use tidepool_study::Store;
use tidepool_study::source::to_study;

use super::common::{EvalArgs, StatsArgs, with_threads};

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
    let mut given = Gathered::new(&fields);
    if let Some(st) = &study_file {
        given.sources.push(format!("study file: {}", st.source.0));
    }
    if let Some(db) = &a.db {
        let store = Store::open(db).with_context(|| format!("opening {}", db.display()))?;
        let all = tidepool_study::export::gather(&store, &to_study(&scenarios))?;
        let source = format!(
            "study database: {} ({} participants)",
            db.display(),
            all.len()
        );
        given.add_participants(source, all.into_iter().map(|p| (p.record(), p.runs)));
    }
    if !a.runs.is_empty() {
        given.add_folders(&a.runs, &scenarios)?;
    }
    given.check_unique()?;
    let many = a.many.as_deref().map(ManyRuns::read).transpose()?;
    for n in given.notes.iter().chain(many.iter().flat_map(|m| &m.notes)) {
        eprintln!("warning: {n}");
    }
    given
        .sources
        .extend(many.iter().flat_map(ManyRuns::sources));
    let design = study_file.as_ref().map(|st| &st.file.design);
    let cfg = ReportConfig {
        eval: a.eval.config()?,
        stats,
        group_by: a
            .group_by
            .clone()
            .or_else(|| design.and_then(|d| d.group_by.clone())),
        assists: design.map(|d| d.assists()).unwrap_or_default(),
    };
    let robots = given.runs.iter().chain(many.iter().flat_map(|m| &m.runs));
    let prov = Provenance::of(std::env::args().collect(), given.sources.clone(), robots);
    let study = given.into_set(&scenarios);
    let many = many.as_ref().map(ManyRuns::set);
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
