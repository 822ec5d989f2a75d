//! The study report: the paper's results section rebuilt from run records (people, scripted
//! agents and robots) with the statistics the paper lacked, as one self-contained HTML page
//! plus every figure as SVG and PNG and every table as CSV and JSON.
//!
//! [`build`] scores the runs (never re-running a planner), computes the tables of
//! [`crate::analysis`], draws [`crate::figures`] and writes `index.html`.

mod design;
pub mod html;
mod inputs;
mod page;

pub use inputs::{Gathered, ManyRuns};

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use tidepool_core::record::{ParticipantRecord, RunRecord};

use crate::analysis::{
    self, FieldRow, LearningRow, MeanRow, PairedRow, Scored, StatsConfig, StrategyRow, Subset,
};
pub use crate::evaluation::Excluded;
use crate::evaluation::{EvalConfig, Reconstruction, ScoredRuns, Truth, score_runs};
use crate::figures::{self, Written};
use crate::plot::PlotError;
use crate::progress::Observer;
use html::esc;

/// Runs on the study's own fields: people, agents and robots, with the participant list.
#[derive(Debug, Clone)]
pub struct StudySet<'a> {
    /// The fields the study ran on.
    pub truths: Vec<Truth<'a>>,
    /// Every run on them.
    pub runs: Vec<RunRecord>,
    /// The participants (people and agents), for orders and surveys.
    pub participants: Vec<ParticipantRecord>,
}

/// Robot runs on many fresh scenarios (`tidepool reproduce --scenarios N`).
#[derive(Debug, Clone)]
pub struct ManySet<'a> {
    /// Their fields.
    pub truths: Vec<Truth<'a>>,
    /// The robot runs.
    pub runs: Vec<RunRecord>,
    /// Where they came from (folder), for the page.
    pub source: String,
}

/// What made the report, listed on its page.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Provenance {
    /// Tool name and version.
    pub tool: String,
    /// The command line.
    pub command: Vec<String>,
    /// Inputs read (database, folders).
    pub sources: Vec<String>,
    /// Seeds of the robot runs.
    pub seeds: Vec<u64>,
}

/// How the report is computed.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ReportConfig {
    /// How runs are scored.
    pub eval: EvalConfig,
    /// Bootstrap settings.
    pub stats: StatsConfig,
    /// The single-choice survey question participants are grouped by (a study file's
    /// `group_by`), if any.
    pub group_by: Option<String>,
    /// The study's assisted conditions and their planners (a study file's conditions), for
    /// the comparison with the planner alone.
    pub assists: BTreeMap<String, tidepool_core::planner::Robot>,
}

/// What can go wrong while making a report; each names its file or input.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Scoring failed (a run that does not belong to its field, ...).
    #[error(transparent)]
    Core(#[from] tidepool_core::Error),
    /// A run does not belong to the given fields (no field of its number, other samples).
    #[error(transparent)]
    Run(#[from] crate::evaluation::RunError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A table could not be serialised.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// Nothing to report.
    #[error("nothing to report: {0}")]
    Empty(String),
    /// The same run was given twice (a database and its own export, say).
    #[error(
        "the {} run of {who:?} on scenario {scenario} (seed {seed}) was given twice; pass a \
         database or its export, not both", .kind.name()
    )]
    RunTwice {
        /// Its kind.
        kind: tidepool_core::record::RunKind,
        /// Whose.
        who: String,
        /// Its scenario.
        scenario: usize,
        /// Its seed.
        seed: u64,
    },
    /// The same participant code was given twice.
    #[error("participant {0:?} is listed twice (a database and its export?)")]
    ParticipantTwice(String),
    /// A folder given as robots on many scenarios has no scenario set.
    #[error("{}: expected a `tidepool reproduce --scenarios N` folder: {source}", .dir.display())]
    NotReproduced {
        /// The folder.
        dir: PathBuf,
        /// Why its `scenarios/` could not be read.
        source: tidepool_core::Error,
    },
}

/// What a report holds, for callers and tests.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Table 1 on the study's fields.
    pub table1: Vec<MeanRow>,
    /// Per-field rows.
    pub per_field: Vec<FieldRow>,
    /// Paired tests.
    pub paired: Vec<PairedRow>,
    /// Learning effect.
    pub learning: Vec<LearningRow>,
    /// Table 2.
    pub strategies: Vec<StrategyRow>,
    /// Table 1 on the many fresh scenarios, if given.
    pub many_table1: Vec<MeanRow>,
    /// Runs left out because they could not be scored.
    pub excluded: Vec<Excluded>,
    /// Files written, relative to the report folder.
    pub files: Vec<PathBuf>,
}

struct Writer<'a> {
    out: &'a Path,
    files: Vec<PathBuf>,
}

impl Writer<'_> {
    fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
        move |source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    fn text(&mut self, rel: &str, text: &str) -> Result<(), ReportError> {
        let path = self.out.join(rel);
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d).map_err(Self::io(d))?;
        }
        std::fs::write(&path, text).map_err(Self::io(&path))?;
        self.files.push(PathBuf::from(rel));
        Ok(())
    }

    /// `tables/<name>.csv` and `tables/<name>.json`.
    fn table<T: Serialize>(&mut self, name: &str, rows: &[T]) -> Result<(), ReportError> {
        let json_rel = format!("tables/{name}.json");
        let fmt = |path: &Path, message: String| ReportError::Format {
            path: path.to_path_buf(),
            message,
        };
        let json = serde_json::to_string_pretty(rows)
            .map_err(|e| fmt(&self.out.join(&json_rel), e.to_string()))?;
        self.text(&json_rel, &(json + "\n"))?;
        let csv_rel = format!("tables/{name}.csv");
        // Participant codes and labels end up in cells: none may start a spreadsheet formula.
        let text = tidepool_core::io::spreadsheet_csv(rows, &[])
            .map_err(|e| fmt(&self.out.join(&csv_rel), e.to_string()))?;
        self.text(&csv_rel, &text)
    }

    fn figure(&mut self, w: Option<Written>) -> Result<String, ReportError> {
        let Some(w) = w else {
            return Ok(String::new());
        };
        let svg_path = self.out.join(&w.stem).with_extension("svg");
        let svg = std::fs::read_to_string(&svg_path).map_err(Self::io(&svg_path))?;
        let stem = w.stem.to_string_lossy().into_owned();
        self.files.push(PathBuf::from(format!("{stem}.svg")));
        self.files.push(PathBuf::from(format!("{stem}.png")));
        Ok(html::figure(&svg, &w.caption, &stem))
    }
}

/// Makes the report of `study` (and `many`, if given) in `out`: `index.html`, figures in
/// `figures/` and tables in `tables/`. Progress goes to `progress`.
pub fn build(
    study: &StudySet<'_>,
    many: Option<&ManySet<'_>>,
    cfg: &ReportConfig,
    prov: &Provenance,
    out: &Path,
    progress: &dyn Observer,
) -> Result<Summary, ReportError> {
    if study.runs.is_empty() && many.is_none_or(|m| m.runs.is_empty()) {
        return Err(ReportError::Empty("no runs were given".into()));
    }
    let mut w = Writer {
        out,
        files: Vec::new(),
    };
    let ScoredRuns {
        runs,
        scores,
        mut excluded,
    } = score_runs(study.runs.clone(), &study.truths, &cfg.eval, progress)?;
    let s = Scored::new(scores, study.participants.clone());
    progress.phase("tables", 1);
    let t1 = analysis::table1(&s, Some(&cfg.stats));
    let per_field = analysis::per_field(&s, &cfg.stats);
    let paired = analysis::paired_tests(&s, &cfg.stats);
    let points = analysis::learning_points(&s);
    let learning = analysis::learning(&s, &points);
    let strategies = analysis::strategies(&s);
    let ot_boxes = analysis::over_time(&s);
    let ot: Vec<_> = ot_boxes.iter().map(|(row, _)| row.clone()).collect();
    progress.tick();
    w.table("table1", &t1)?;
    w.table("per_field", &per_field)?;
    w.table("paired_tests", &paired)?;
    w.table("learning", &learning)?;
    w.table("learning_points", &points)?;
    w.table("table2_strategies", &strategies)?;
    w.table("over_time", &ot)?;
    w.table("runs", &analysis::run_rows(&s))?;
    let design_html = design::section(&s, cfg, &mut w, out, progress)?;

    let fig_dir = out.to_path_buf();
    let n_fields = s.fields().len();
    progress.phase("figures", 6 + n_fields);
    let mut figs: Vec<(&str, String)> = Vec::new();
    let mut push =
        |id: &'static str, w: &mut Writer<'_>, f: Option<Written>| -> Result<(), ReportError> {
            progress.tick();
            let html = w.figure(f)?;
            figs.push((id, html));
            Ok(())
        };
    push(
        "fig3",
        &mut w,
        figures::per_field_boxes(
            &s,
            Reconstruction::V4Deg,
            &fig_dir,
            "figures/fig3_per_field_v4",
        )?,
    )?;
    push(
        "fig4",
        &mut w,
        figures::per_field_boxes(
            &s,
            Reconstruction::Gp,
            &fig_dir,
            "figures/fig4_per_field_gp",
        )?,
    )?;
    push(
        "fig5",
        &mut w,
        figures::over_time_boxes(
            &s,
            &ot_boxes,
            Subset::Gp,
            &fig_dir,
            "figures/fig5_over_time_gp_fields",
        )?,
    )?;
    push(
        "fig6",
        &mut w,
        figures::over_time_boxes(
            &s,
            &ot_boxes,
            Subset::Gmm,
            &fig_dir,
            "figures/fig6_over_time_gmm_fields",
        )?,
    )?;
    let learning_fig = if analysis::orders_vary(&s) {
        figures::learning_figure(
            &s,
            &points,
            Reconstruction::Gp,
            &fig_dir,
            "figures/learning_gp",
        )?
    } else {
        None
    };
    push("learning", &mut w, learning_fig)?;
    let best = analysis::best_participant(&s);
    let best_robot = analysis::best_robot(&s);
    let best_fig = match (&best, &best_robot) {
        (Some(b), Some(r)) => figures::best_paths(
            &s,
            &runs,
            &study.truths,
            b,
            r,
            &fig_dir,
            "figures/best_paths",
        )?,
        _ => None,
    };
    push("best", &mut w, best_fig)?;
    for (field, _) in s.fields() {
        let stem = format!("figures/paths_field_{field:02}");
        let f = figures::all_paths(&s, &runs, &study.truths, field, &fig_dir, &stem)?;
        push("paths", &mut w, f)?;
    }

    let mut many_t1 = Vec::new();
    let mut many_html = String::new();
    if let Some(m) = many {
        let many_scored = score_runs(m.runs.clone(), &m.truths, &cfg.eval, progress)?;
        excluded.extend(many_scored.excluded);
        let ms = Scored::new(many_scored.scores, Vec::new());
        many_t1 = analysis::table1(&ms, Some(&cfg.stats));
        let mot_boxes = analysis::over_time(&ms);
        let mot: Vec<_> = mot_boxes.iter().map(|(row, _)| row.clone()).collect();
        w.table("many_table1", &many_t1)?;
        w.table("many_over_time", &mot)?;
        w.table("many_runs", &analysis::run_rows(&ms))?;
        let per_family = ms.fields().len();
        let _ = write!(
            many_html,
            "<h2>Robots on many scenarios</h2><p>{} robot runs on {per_family} fresh scenarios \
             from <code>{}</code>; intervals are bootstrap 95% intervals over runs.</p>",
            ms.runs.len(),
            esc(&m.source)
        );
        many_html += &page::table1_html(&many_t1, "Table 1 on many scenarios");
        for (fam, stem) in [
            (Subset::Gp, "figures/many_over_time_gp"),
            (Subset::Gmm, "figures/many_over_time_gmm"),
        ] {
            let f = figures::over_time_boxes(&ms, &mot_boxes, fam, &fig_dir, stem)?;
            many_html += &w.figure(f)?;
        }
    }

    let fig = |id: &str| -> String {
        figs.iter()
            .filter(|(k, _)| *k == id)
            .map(|(_, h)| h.as_str())
            .collect()
    };
    w.table("excluded_runs", &excluded)?;
    if !excluded.is_empty() {
        let rows: Vec<Vec<String>> = excluded
            .iter()
            .map(|x| {
                vec![
                    esc(&x.who),
                    esc(&x.kind),
                    x.scenario.to_string(),
                    x.samples.to_string(),
                    esc(&x.reason),
                ]
            })
            .collect();
        many_html += "<h2>Runs left out</h2><p>These runs could not be scored (too few \
                      samples to reconstruct from) and are in no table or figure.</p>";
        many_html += &html::table(
            "Runs left out",
            &["who", "kind", "field", "samples", "reason"],
            &rows,
        );
    }
    let body = page::page_body(
        &s,
        &t1,
        &per_field,
        &paired,
        &learning,
        &strategies,
        best.as_deref(),
        best_robot.as_ref(),
        &fig,
        prov,
        cfg,
        &design_html,
        &many_html,
    );
    w.text("index.html", &html::page("Tidepool study report", &body))?;
    w.text(
        "provenance.json",
        &(serde_json::to_string_pretty(&serde_json::json!({"provenance": prov, "config": cfg}))
            .unwrap_or_default()
            + "\n"),
    )?;
    Ok(Summary {
        table1: t1,
        per_field,
        paired,
        learning,
        strategies,
        many_table1: many_t1,
        excluded,
        files: w.files,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tidepool_core::path::MissionConfig;
    use tidepool_core::planner::{PlannerKind, PlannerOpts};
    use tidepool_core::record::RunKind;
    use tidepool_core::scenario::Family;
    use tidepool_core::simulate::run_planner;
    use tidepool_core::{Field, Grid};

    /// A participant who finished a field without a click is listed as left out, and the
    /// report is still made; a run on another field is an error, not an omission.
    #[test]
    fn unscorable_runs_are_listed_and_foreign_runs_refused() {
        let g = Grid::paper();
        let field = Field::new(
            g,
            g.cells()
                .map(|c| {
                    let [x, y] = g.xy_m(c);
                    10.0 + 5.0 * (x / 80.0).sin() * (y / 60.0).cos()
                })
                .collect(),
        )
        .unwrap();
        let truths = vec![Truth {
            id: 1,
            family: Family::Gp,
            field: &field,
        }];
        let mut p = PlannerKind::Random.build(&PlannerOpts::default());
        let robot = run_planner(&field, 1, p.as_mut(), MissionConfig::default(), 1).unwrap();
        let empty = RunRecord {
            who: "P1".into(),
            kind: RunKind::Human,
            seed: 0,
            waypoints: Vec::new(),
            samples: Vec::new(),
            steps: Vec::new(),
            ..robot.clone()
        };
        let cfg = ReportConfig {
            group_by: None,
            assists: BTreeMap::new(),
            eval: EvalConfig {
                over_time: false,
                ..EvalConfig::default()
            },
            stats: StatsConfig {
                resamples: 50,
                ..StatsConfig::default()
            },
        };
        let out = std::env::temp_dir().join(format!("tidepool-report-unit-{}", std::process::id()));
        let study = StudySet {
            truths: truths.clone(),
            runs: vec![robot.clone(), empty],
            participants: Vec::new(),
        };
        let sum = build(
            &study,
            None,
            &cfg,
            &Provenance::default(),
            &out,
            &crate::progress::Silent,
        )
        .unwrap();
        assert_eq!(sum.excluded.len(), 1);
        assert_eq!(
            (sum.excluded[0].who.as_str(), sum.excluded[0].samples),
            ("P1", 0)
        );
        assert!(sum.table1.iter().all(|r| r.method == "random"));
        let html = std::fs::read_to_string(out.join("index.html")).unwrap();
        assert!(html.contains("Runs left out") && html.contains("P1"));

        let mut foreign = robot;
        foreign.samples[3].value += 1.0;
        let study = StudySet {
            truths,
            runs: vec![foreign],
            participants: Vec::new(),
        };
        let e = build(
            &study,
            None,
            &cfg,
            &Provenance::default(),
            &out,
            &crate::progress::Silent,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("random (robot) on scenario 1"), "{e}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
