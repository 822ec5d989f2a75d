//! The study report: the paper's results section rebuilt from run records (people, scripted
//! agents and robots) with the statistics the paper lacked, as one self-contained HTML page
//! plus every figure as SVG and PNG and every table as CSV and JSON.
//!
//! [`build`] scores the runs (never re-running a planner), computes the tables of
//! [`analysis`], draws [`figures`] and writes `index.html`.

pub mod analysis;
pub mod figures;
pub mod html;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use tidepool_core::record::{ParticipantRecord, RunKind, RunRecord};

use rayon::prelude::*;

use crate::evaluation::{EvalConfig, RunScores, Truth, check_run_against, evaluate_run};
use crate::plot::PlotError;
use crate::progress::Observer;
use analysis::{
    FieldRow, LearningRow, MeanRow, PairedRow, RECONSTRUCTIONS, Scored, StatsConfig, StrategyRow,
    population_label,
};
use figures::Written;
use html::{esc, num, pval};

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
}

/// What can go wrong while making a report; each names its file or input.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Scoring failed (a run that does not belong to its field, ...).
    #[error(transparent)]
    Core(#[from] tidepool_core::Error),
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
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in rows {
            w.serialize(r)
                .map_err(|e| fmt(&self.out.join(&csv_rel), e.to_string()))?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| fmt(&self.out.join(&csv_rel), e.to_string()))?;
        self.text(&csv_rel, &String::from_utf8_lossy(&bytes))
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

/// Per-run scores as a flat row (the raw numbers behind every table).
#[derive(Debug, Clone, Serialize)]
struct RunRow {
    who: String,
    kind: String,
    group: String,
    scenario: usize,
    family: String,
    samples: usize,
    rmse_v4_deg: Option<f64>,
    rmse_gp: Option<f64>,
    rmse_v4_m: Option<f64>,
}

fn run_rows(s: &Scored) -> Vec<RunRow> {
    s.runs
        .iter()
        .zip(&s.groups)
        .map(|(r, g)| RunRow {
            who: r.who.clone(),
            kind: format!("{:?}", r.kind).to_lowercase(),
            group: g.label(),
            scenario: r.scenario,
            family: r.family.to_string(),
            samples: r.samples,
            rmse_v4_deg: analysis::rmse_of(r, "v4_deg"),
            rmse_gp: analysis::rmse_of(r, "gp"),
            rmse_v4_m: analysis::rmse_of(r, "v4_m"),
        })
        .collect()
}

/// A run the report could not score, with the reason (listed on the page, not dropped
/// silently).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Excluded {
    /// Participant code or planner.
    pub who: String,
    /// `human`, `agent` or `robot`.
    pub kind: String,
    /// Field id.
    pub scenario: usize,
    /// Samples the run collected.
    pub samples: usize,
    /// Why it could not be scored.
    pub reason: String,
}

/// The runs that could be scored with their scores (same order), and those left out.
struct ScoredRuns {
    runs: Vec<RunRecord>,
    scores: Vec<RunScores>,
    excluded: Vec<Excluded>,
}

/// Scores `runs`. A run whose field is missing or whose samples are not the field's is an
/// error (wrong inputs); a run that cannot be reconstructed (a participant who finished a
/// field with no or too few samples) is left out and listed.
fn score(
    truths: &[Truth<'_>],
    runs: Vec<RunRecord>,
    cfg: &ReportConfig,
    progress: &dyn Observer,
) -> Result<ScoredRuns, ReportError> {
    for r in &runs {
        let truth = truths.iter().find(|t| t.id == r.scenario).ok_or_else(|| {
            tidepool_core::Error::invalid(
                "run",
                format!(
                    "{} on scenario {}: no field has this number",
                    r.who, r.scenario
                ),
            )
        })?;
        check_run_against(&r.samples, truth.field).map_err(|e| {
            tidepool_core::Error::invalid(
                "run",
                format!("{} on scenario {}: {e}", r.who, r.scenario),
            )
        })?;
    }
    progress.phase("evaluation", runs.len());
    let results: Vec<_> = runs
        .par_iter()
        .map(|r| {
            let x = evaluate_run(r, truths, &cfg.eval);
            progress.tick();
            x
        })
        .collect();
    let (mut kept, mut scores, mut excluded) = (Vec::new(), Vec::new(), Vec::new());
    for (r, x) in runs.into_iter().zip(results) {
        match x {
            Ok(sc) => {
                kept.push(r);
                scores.push(sc);
            }
            Err(e) => excluded.push(Excluded {
                who: r.who.clone(),
                kind: format!("{:?}", r.kind).to_lowercase(),
                scenario: r.scenario,
                samples: r.samples.len(),
                reason: e.to_string(),
            }),
        }
    }
    Ok(ScoredRuns {
        runs: kept,
        scores,
        excluded,
    })
}

fn table1_html(rows: &[MeanRow], caption: &str) -> String {
    let mut out = String::new();
    for (key, name) in RECONSTRUCTIONS {
        let mut body = Vec::new();
        let methods: Vec<&str> = {
            let mut m: Vec<&str> = Vec::new();
            for r in rows.iter().filter(|r| r.reconstruction == key) {
                if !m.contains(&r.method.as_str()) {
                    m.push(&r.method);
                }
            }
            m
        };
        for m in methods {
            let cell = |fam: &str| {
                rows.iter()
                    .find(|r| r.reconstruction == key && r.method == m && r.family == fam)
            };
            let mut line = vec![esc(m)];
            for fam in analysis::SUBSETS {
                line.push(match cell(fam) {
                    Some(r) => format!(
                        "{} [{}, {}] <small>n={}</small>",
                        num(Some(r.rmse), 3),
                        num(Some(r.ci_lo), 3),
                        num(Some(r.ci_hi), 3),
                        r.n
                    ),
                    None => "\u{2013}".into(),
                });
            }
            let all = cell("all");
            line.push(num(all.map(|r| r.paper_unit), 4));
            line.push(num(all.and_then(|r| r.paper), 3));
            body.push(line);
        }
        if body.is_empty() {
            continue;
        }
        out += &html::table(
            &format!("{caption}, {} reconstruction", esc(name)),
            &[
                "method",
                "all fields: mean RMSE [95% CI]",
                "GP fields",
                "GMM fields",
                "paper's unit (all)",
                "paper (its unit)",
            ],
            &body,
        );
    }
    out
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
    } = score(&study.truths, study.runs.clone(), cfg, progress)?;
    let s = Scored::new(scores, study.participants.clone());
    progress.phase("tables", 1);
    let t1 = analysis::table1(&s, &cfg.stats);
    let per_field = analysis::per_field(&s, &cfg.stats);
    let paired = analysis::paired_tests(&s, &cfg.stats);
    let points = analysis::learning_points(&s);
    let learning = analysis::learning(&s, &points);
    let strategies = analysis::strategies(&s);
    let ot: Vec<_> = analysis::over_time(&s)
        .into_iter()
        .map(|(row, _)| row)
        .collect();
    progress.tick();
    w.table("table1", &t1)?;
    w.table("per_field", &per_field)?;
    w.table("paired_tests", &paired)?;
    w.table("learning", &learning)?;
    w.table("learning_points", &points)?;
    w.table("table2_strategies", &strategies)?;
    w.table("over_time", &ot)?;
    w.table("runs", &run_rows(&s))?;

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
        figures::per_field_boxes(&s, "v4_deg", "V4", &fig_dir, "figures/fig3_per_field_v4")?,
    )?;
    push(
        "fig4",
        &mut w,
        figures::per_field_boxes(&s, "gp", "GP", &fig_dir, "figures/fig4_per_field_gp")?,
    )?;
    push(
        "fig5",
        &mut w,
        figures::over_time_boxes(&s, "GP", &fig_dir, "figures/fig5_over_time_gp_fields")?,
    )?;
    push(
        "fig6",
        &mut w,
        figures::over_time_boxes(&s, "GMM", &fig_dir, "figures/fig6_over_time_gmm_fields")?,
    )?;
    let learning_fig = if analysis::orders_vary(&s) {
        figures::learning_figure(&s, &points, "gp", &fig_dir, "figures/learning_gp")?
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
        let many_scored = score(&m.truths, m.runs.clone(), cfg, progress)?;
        excluded.extend(many_scored.excluded);
        let ms = Scored::new(many_scored.scores, Vec::new());
        many_t1 = analysis::table1(&ms, &cfg.stats);
        let mot: Vec<_> = analysis::over_time(&ms)
            .into_iter()
            .map(|(row, _)| row)
            .collect();
        w.table("many_table1", &many_t1)?;
        w.table("many_over_time", &mot)?;
        w.table("many_runs", &run_rows(&ms))?;
        let per_family = ms.fields().len();
        let _ = write!(
            many_html,
            "<h2>Robots on many scenarios</h2><p>{} robot runs on {per_family} fresh scenarios \
             from <code>{}</code>; intervals are bootstrap 95% intervals over runs.</p>",
            ms.runs.len(),
            esc(&m.source)
        );
        many_html += &table1_html(&many_t1, "Table 1 on many scenarios");
        for (fam, stem) in [
            ("GP", "figures/many_over_time_gp"),
            ("GMM", "figures/many_over_time_gmm"),
        ] {
            let f = figures::over_time_boxes(&ms, fam, &fig_dir, stem)?;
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
    let body = page_body(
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

/// The paper's two findings, checked on this data (GP reconstruction).
fn findings(s: &Scored, t1: &[MeanRow], per_field: &[FieldRow], paired: &[PairedRow]) -> String {
    let who = population_label(s.population);
    let mean = |m: &str, fam: &str| {
        t1.iter()
            .find(|r| r.reconstruction == "gp" && r.method == m && r.family == fam)
    };
    let mut items = Vec::new();
    let has_people = s.population == RunKind::Human;
    let robot = if s.robots().iter().any(|g| g.label() == "entropy") {
        Some("entropy".to_string())
    } else {
        analysis::best_robot(s).map(|g| g.label())
    };
    if let Some(robot) = &robot {
        let test = paired
            .iter()
            .find(|r| r.reconstruction == "gp" && r.robot == *robot && r.family == "GP");
        let pct: Vec<f64> = per_field
            .iter()
            .filter(|r| r.reconstruction == "gp" && r.robot == *robot && r.family == "GP")
            .filter_map(|r| r.robot_percentile)
            .collect();
        let best: Vec<f64> = per_field
            .iter()
            .filter(|r| r.reconstruction == "gp" && r.robot == *robot && r.family == "GP")
            .filter_map(|r| r.best_rmse)
            .collect();
        if let (Some(t), Some(r)) = (test, mean(robot, "GP")) {
            items.push(format!(
                "On the GP fields, robot {} has mean GP RMSE {}; the per-field means of the {who} \
                 are higher by {} on average [95% CI {}, {}] (Wilcoxon over {} fields: p = {}); \
                 the robot beats on average {}% of the {who} per field, and the best of them \
                 averages {} per field. The paper: GP+entropy beats the average human and is \
                 close to the best one.",
                esc(robot),
                num(Some(r.rmse), 3),
                num(Some(t.mean_difference), 3),
                num(Some(t.ci_lo), 3),
                num(Some(t.ci_hi), 3),
                t.fields,
                pval(t.p_value),
                num(crate::stats::mean(&pct), 0),
                num(crate::stats::mean(&best), 3),
            ));
        }
    }
    if let Some(random) = mean("random", "GMM") {
        let mut parts = Vec::new();
        for g in &s.order {
            let m = g.label();
            if m == "random" || (has_people && matches!(g, analysis::Group::Agent(_))) {
                continue;
            }
            if let Some(r) = mean(&m, "GMM") {
                parts.push(format!(
                    "{} {}",
                    esc(&m),
                    num(Some(r.rmse / random.rmse), 2)
                ));
            }
        }
        items.push(format!(
            "On the GMM fields, mean GP RMSE relative to random ({}): {}. The paper: on the \
             mixture fields every method, humans included, is near random.",
            num(Some(random.rmse), 3),
            parts.join(", ")
        ));
    }
    if items.is_empty() {
        return String::new();
    }
    let mut out = String::from("<h3>The paper's findings, checked here</h3><ul>");
    for i in items {
        let _ = write!(out, "<li>{i}</li>");
    }
    out + "</ul>"
}

#[allow(clippy::too_many_arguments)]
fn page_body(
    s: &Scored,
    t1: &[MeanRow],
    per_field: &[FieldRow],
    paired: &[PairedRow],
    learning: &[LearningRow],
    strategies: &[StrategyRow],
    best: Option<&str>,
    best_robot: Option<&analysis::Group>,
    fig: &dyn Fn(&str) -> String,
    prov: &Provenance,
    cfg: &ReportConfig,
    many_html: &str,
) -> String {
    let who = population_label(s.population);
    let count = |k: RunKind| s.participants.iter().filter(|p| p.kind == k).count();
    let (humans, agents) = (count(RunKind::Human), count(RunKind::Agent));
    let robots: Vec<String> = s.robots().iter().map(|g| g.label()).collect();
    let mut b = String::new();
    let _ = write!(
        b,
        "<p>{humans} human participant(s), {agents} scripted agent(s), robots: {}; {} field(s), \
         {} run(s) scored.</p>",
        esc(&robots.join(", ")),
        s.fields().len(),
        s.runs.len()
    );
    if s.population_runs().next().is_none() {
        b += "<p class=\"note\">No participant runs (neither people nor scripted agents): \
              the report shows the robots only.</p>";
    } else if s.population == RunKind::Agent {
        b += "<p class=\"note\">This study has no human participants yet: every participant \
              row, box and path below is a <b>scripted agent</b> (a rehearsal), not a person.</p>";
    }
    b += "<h2>Table 1: mean RMSE per method</h2><p>True RMSE (sqrt(SSE/N) over the 861 \
          cells) averaged over runs, with percentile-bootstrap 95% intervals over runs; the \
          paper's own unit, sqrt(SSE)/N, beside the paper's values. n is the number of runs.</p>";
    b += &table1_html(t1, "Table 1");
    b += &findings(s, t1, per_field, paired);
    b += "<h2>Figures 3 and 4: RMSE per field</h2>";
    b += &fig("fig3");
    b += &fig("fig4");
    let _ = write!(
        b,
        "<h2>Per field: the robots among the {who}</h2><p>Percentile: the share of the {who} \
         whose RMSE on the field is higher than the robot's (ties count half); best: the \
         lowest RMSE among the {who}.</p>"
    );
    for (key, name) in RECONSTRUCTIONS.iter().take(2) {
        let mine: Vec<&FieldRow> = per_field
            .iter()
            .filter(|r| r.reconstruction == *key)
            .collect();
        let mut robots: Vec<&str> = Vec::new();
        for r in &mine {
            if !robots.contains(&r.robot.as_str()) {
                robots.push(&r.robot);
            }
        }
        let mut fields: Vec<usize> = mine.iter().map(|r| r.field).collect();
        fields.dedup();
        let rows: Vec<Vec<String>> = fields
            .iter()
            .filter_map(|f| {
                let first = mine.iter().find(|r| r.field == *f)?;
                let mut line = vec![
                    f.to_string(),
                    esc(&first.family),
                    first.n.to_string(),
                    format!(
                        "{} [{}, {}]",
                        num(first.mean, 3),
                        num(first.mean_ci_lo, 3),
                        num(first.mean_ci_hi, 3)
                    ),
                    num(first.median, 3),
                    format!("{} \u{2013} {}", num(first.q1, 3), num(first.q3, 3)),
                    format!(
                        "{} ({})",
                        num(first.best_rmse, 3),
                        esc(first.best.as_deref().unwrap_or("-"))
                    ),
                ];
                for robot in &robots {
                    line.push(
                        match mine.iter().find(|r| r.field == *f && r.robot == *robot) {
                            Some(r) => format!(
                                "{} <small>({}%)</small>",
                                num(Some(r.robot_rmse), 3),
                                num(r.robot_percentile, 0)
                            ),
                            None => "\u{2013}".into(),
                        },
                    );
                }
                Some(line)
            })
            .collect();
        let mut headers: Vec<String> = [
            "field",
            "family",
            "n",
            "mean [95% CI]",
            "median",
            "quartiles",
            "best (who)",
        ]
        .iter()
        .map(|h| h.to_string())
        .collect();
        headers.extend(robots.iter().map(|r| format!("{r} (percentile)")));
        let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
        b += &html::table(
            &format!("Per field, {} reconstruction", esc(name)),
            &headers,
            &rows,
        );
    }
    let _ = write!(
        b,
        "<h2>Paired tests</h2><p>Wilcoxon signed-rank test over fields of the mean RMSE of the {who} \
         on each field against the robot's RMSE there (two-sided; exact null distribution \
         when there are no ties or zeros and n &le; 50, else the normal approximation). \
         Difference = {who} minus robot, so positive means the robot is better; its \
         interval is a bootstrap over fields.</p>"
    );
    let rows: Vec<Vec<String>> = paired
        .iter()
        .filter(|r| r.reconstruction != "v4_m")
        .map(|r| {
            vec![
                esc(&r.reconstruction),
                esc(&r.robot),
                esc(&r.family),
                r.fields.to_string(),
                format!(
                    "{} [{}, {}]",
                    num(Some(r.mean_difference), 3),
                    num(Some(r.ci_lo), 3),
                    num(Some(r.ci_hi), 3)
                ),
                format!("{} / {}", num(Some(r.w_plus), 1), num(Some(r.w_minus), 1)),
                pval(r.p_value),
                esc(r.note.as_deref().unwrap_or(&r.method)),
            ]
        })
        .collect();
    b += &html::table(
        "Wilcoxon signed-rank tests",
        &[
            "reconstruction",
            "robot",
            "fields",
            "n fields",
            "mean difference [95% CI]",
            "W+ / W-",
            "p",
            "method",
        ],
        &rows,
    );
    b += "<h2>Figures 5 and 6: RMSE over time</h2>";
    b += &fig("fig5");
    b += &fig("fig6");
    let _ = write!(
        b,
        "<h2>Learning effect</h2><p>Does a participant's error fall over their 12 fields? Each \
         run's RMSE is divided by the mean of the {who} on that field (fields differ in difficulty) \
         and ranked against the field's position in that participant's order (Spearman).</p>"
    );
    let rows: Vec<Vec<String>> = learning
        .iter()
        .map(|r| {
            vec![
                esc(&r.reconstruction),
                esc(&r.population),
                r.n.to_string(),
                num(Some(r.rho), 3),
                pval(r.p_value),
                esc(r.note.as_deref().unwrap_or("")),
            ]
        })
        .collect();
    b += &html::table(
        "Spearman rank correlation of position and relative error",
        &[
            "reconstruction",
            "participants",
            "n runs",
            "rho",
            "p",
            "note",
        ],
        &rows,
    );
    b += &fig("learning");
    b += "<h2>Table 2: strategies from the survey</h2>";
    let rows: Vec<Vec<String>> = strategies
        .iter()
        .map(|r| {
            vec![
                esc(if r.kind == "agent" {
                    "agents (scripted)"
                } else {
                    "humans"
                }),
                esc(&r.strategy),
                r.count.to_string(),
                r.respondents.to_string(),
            ]
        })
        .collect();
    if rows.is_empty() {
        b += "<p>No survey answers.</p>";
    } else {
        b += &html::table(
            "Strategies ticked",
            &["who", "strategy", "count", "respondents (n)"],
            &rows,
        );
    }
    b += "<h2>Paths</h2>";
    if let (Some(h), Some(r)) = (best, best_robot) {
        let _ = write!(
            b,
            "<p>The best of the {who} by mean GP RMSE over the fields they played: <b>{}</b>; \
             the best robot: <b>{}</b>.</p>",
            esc(h),
            esc(&r.label())
        );
    }
    b += &fig("best");
    b += &fig("paths");
    b += many_html;
    b += "<h2>How this report was made</h2><ul>";
    let _ = write!(b, "<li>tool: {}</li>", esc(&prov.tool));
    let _ = write!(
        b,
        "<li>command: <code>{}</code></li>",
        esc(&prov.command.join(" "))
    );
    for src in &prov.sources {
        let _ = write!(b, "<li>input: <code>{}</code></li>", esc(src));
    }
    let seeds: Vec<String> = prov.seeds.iter().map(u64::to_string).collect();
    let _ = write!(b, "<li>robot seeds: {}</li>", esc(&seeds.join(", ")));
    let _ = write!(
        b,
        "<li>evaluation: V4 in {:?}, GP tuning {}, over-time refits {}; bootstrap {} \
         resamples, level {}, seed {}</li>",
        cfg.eval.v4_coords,
        esc(&format!("{:?}", cfg.eval.gp.config.tuning)),
        cfg.eval.over_time,
        cfg.stats.resamples,
        cfg.stats.level,
        cfg.stats.seed
    );
    b += "<li>quartiles: linear interpolation between order statistics (numpy's default); \
          whiskers: the most extreme values within 1.5 IQR of the box.</li></ul>";
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use tidepool_core::path::MissionConfig;
    use tidepool_core::planner::{PlannerOpts, by_name};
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
        let mut p = by_name("random", &PlannerOpts::default()).unwrap();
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
        assert!(e.contains("random on scenario 1"), "{e}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
