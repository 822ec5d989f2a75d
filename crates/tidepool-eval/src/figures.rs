//! The figures of every command, from the one analysis, each written as SVG and PNG:
//! Figs. 3-6 of the paper as boxplots, the learning effect, the paths (best participant next
//! to the best robot, every participant on every field, each run on its field).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use tidepool_core::io::who_file_name;
use tidepool_core::record::RunRecord;
use tidepool_core::scenario::Family;
use tidepool_core::{Cell, Field};

use crate::analysis::{
    AcceptanceBy, AcceptanceRow, Group, LearningPoint, OverTimeBox, Scored, Subset,
    population_label, rmse_of,
};
use crate::evaluation::{Reconstruction, Truth};
use crate::plot::{
    BoxSeries, ChartLabels, Entry, FieldFigure, FieldPoints, PathPanel, PlotError, field_figure,
    grouped_boxplot, path_panels, points_by_field,
};
use crate::stats::{BoxStats, box_stats};

/// One written figure: its file stem (relative to the report folder) and caption.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// Path of the figure without extension, relative to the report folder.
    pub stem: PathBuf,
    /// What it shows, for the HTML caption.
    pub caption: String,
}

/// The RMSE axis: the study's stand-in unit on generated fields, the field's own unit
/// (a depth in metres, say) when every field is one's own.
fn rmse_label(s: &Scored) -> String {
    let own = s.fields().iter().all(|(_, f)| *f == Family::Field);
    if own && !s.runs.is_empty() {
        "RMSE (true, in the fields' own unit)".into()
    } else {
        "RMSE (true, ug/L)".into()
    }
}

/// Figs. 3 and 4: per field, the participants' RMSE as boxes and each robot as a point.
pub fn per_field_boxes(
    s: &Scored,
    key: Reconstruction,
    out: &Path,
    stem: &str,
) -> Result<Option<Written>, PlotError> {
    let name = key.title();
    let fields = s.fields();
    let categories: Vec<String> = fields.iter().map(|(f, _)| f.to_string()).collect();
    let mut series = Vec::new();
    for g in &s.order {
        let mut entries = Vec::new();
        for (c, (field, _)) in fields.iter().enumerate() {
            let v: Vec<f64> = s
                .runs_of(g)
                .filter(|&i| s.runs[i].scenario == *field)
                .filter_map(|i| rmse_of(&s.runs[i], key))
                .collect();
            let entry = match g {
                Group::Robot(_) => crate::stats::mean(&v).map(Entry::Point),
                _ => box_stats(&v).map(Entry::Box),
            };
            if let Some(e) = entry {
                entries.push((c, e));
            }
        }
        push_series(&mut series, s, g, entries);
    }
    if series.is_empty() {
        return Ok(None);
    }
    let who = population_label(s.population);
    let (title, caption) = if s.population_runs().next().is_some() {
        (
            format!("RMSE per field, {name} reconstruction: {who} (boxes), robots (points)"),
            format!(
                "Per field, RMSE of the {who} with {name} reconstruction (box: quartiles and \
                 median, whiskers 1.5 IQR) and each robot planner's RMSE (marker)."
            ),
        )
    } else {
        (
            format!("RMSE per field, {name} reconstruction: robots"),
            format!("Per field, each robot planner's RMSE with {name} reconstruction."),
        )
    };
    let labels = ChartLabels {
        title,
        x_label: "field".into(),
        y_label: rmse_label(s),
    };
    grouped_boxplot(&categories, &series, &labels, &out.join(stem))?;
    Ok(Some(Written {
        stem: PathBuf::from(stem),
        caption,
    }))
}

/// Table 1 as a picture: per family, each group's RMSE over its runs as a box (robots
/// included: over many scenarios a robot's runs have a spread too).
pub fn family_boxes(
    s: &Scored,
    key: Reconstruction,
    out: &Path,
    stem: &str,
) -> Result<Option<Written>, PlotError> {
    // The paper's two families side by side whenever either is there; fields of one's own
    // beside them when there are any.
    let has = |f: Subset| s.runs.iter().any(|r| f.contains(r.family));
    let mut families = Vec::new();
    if has(Subset::Gp) || has(Subset::Gmm) {
        families.extend([Subset::Gp, Subset::Gmm]);
    }
    if has(Subset::Field) {
        families.push(Subset::Field);
    }
    let mut series = Vec::new();
    for g in &s.order {
        let entries: Vec<(usize, Entry)> = families
            .iter()
            .enumerate()
            .filter_map(|(c, f)| {
                let v: Vec<f64> = s
                    .runs_of(g)
                    .filter(|&i| f.contains(s.runs[i].family))
                    .filter_map(|i| rmse_of(&s.runs[i], key))
                    .collect();
                Some((c, Entry::Box(box_stats(&v)?)))
            })
            .collect();
        push_series(&mut series, s, g, entries);
    }
    if series.is_empty() {
        return Ok(None);
    }
    let name = key.title();
    let categories: Vec<String> = families.iter().map(|f| format!("{f} fields")).collect();
    let labels = ChartLabels {
        title: format!("RMSE per run, {name} reconstruction, by field family"),
        x_label: "field family".into(),
        y_label: rmse_label(s),
    };
    grouped_boxplot(&categories, &series, &labels, &out.join(stem))?;
    Ok(Some(Written {
        stem: PathBuf::from(stem),
        caption: format!(
            "Table 1 as boxes: per field family, the RMSE of every run with {name} \
             reconstruction (box: quartiles and median, whiskers 1.5 IQR), one box per group."
        ),
    }))
}

/// Adds group `g`'s entries as a series, unless it has none.
fn push_series(series: &mut Vec<BoxSeries>, s: &Scored, g: &Group, entries: Vec<(usize, Entry)>) {
    if !entries.is_empty() {
        series.push(BoxSeries {
            name: legend(g),
            style: s.style(g),
            entries,
        });
    }
}

fn legend(g: &Group) -> String {
    match g {
        Group::Human => "humans".into(),
        Group::Agent(a) => format!("{} (agent)", a.strip_prefix("agent_").unwrap_or(a)),
        Group::Robot(p) => format!("robot {p}"),
        Group::Part(k, name) => match k {
            tidepool_core::record::RunKind::Human => format!("humans: {name}"),
            _ => format!("agents: {name}"),
        },
    }
}

/// Figs. 5 and 6: GP-model RMSE after 20, 40, ..., 190 samples as boxes per group, for
/// the fields of one family, drawn from the over-time table's boxes.
pub fn over_time_boxes(
    s: &Scored,
    boxes: &[(OverTimeBox, BoxStats)],
    family: Subset,
    out: &Path,
    stem: &str,
) -> Result<Option<Written>, PlotError> {
    let mine: Vec<&(OverTimeBox, BoxStats)> =
        boxes.iter().filter(|(b, _)| b.family == family).collect();
    let mut checkpoints: Vec<usize> = mine.iter().map(|(b, _)| b.samples).collect();
    checkpoints.sort_unstable();
    checkpoints.dedup();
    if checkpoints.is_empty() {
        return Ok(None);
    }
    let mut series = Vec::new();
    for g in &s.order {
        let label = g.label();
        let entries: Vec<(usize, Entry)> = mine
            .iter()
            .filter(|(b, _)| b.method == label)
            .filter_map(|(b, st)| {
                let c = checkpoints.iter().position(|x| *x == b.samples)?;
                Some((c, Entry::Box(st.clone())))
            })
            .collect();
        push_series(&mut series, s, g, entries);
    }
    let categories: Vec<String> = checkpoints.iter().map(usize::to_string).collect();
    let labels = ChartLabels {
        title: format!("GP-model RMSE over time, {family} fields"),
        x_label: "samples collected".into(),
        y_label: rmse_label(s),
    };
    grouped_boxplot(&categories, &series, &labels, &out.join(stem))?;
    Ok(Some(Written {
        stem: PathBuf::from(stem),
        caption: format!(
            "RMSE of the GP reconstruction refitted after 20, 40, ..., 180 and 190 samples in \
             collection order, {family} fields, one box per method and sample count."
        ),
    }))
}

/// The learning effect: each participant run's relative error against its position.
pub fn learning_figure(
    s: &Scored,
    points: &[LearningPoint],
    key: Reconstruction,
    out: &Path,
    stem: &str,
) -> Result<Option<Written>, PlotError> {
    let mine: Vec<&LearningPoint> = points
        .iter()
        .filter(|p| p.reconstruction == key && p.relative.is_finite())
        .collect();
    if mine.is_empty() {
        return Ok(None);
    }
    let mut by: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
    for p in &mine {
        by.entry(p.position).or_default().push(p.relative);
    }
    let who = population_label(s.population);
    let series = [
        FieldPoints {
            method: format!("{who}: one run"),
            points: mine.iter().map(|p| (p.position, p.relative)).collect(),
        },
        FieldPoints {
            method: "mean per position".into(),
            points: by
                .iter()
                .filter_map(|(k, v)| Some((*k, crate::stats::mean(v)?)))
                .collect(),
        },
    ];
    let labels = ChartLabels {
        title: format!("Learning effect ({key}): error against position in the order"),
        x_label: "position of the field in the participant's order".into(),
        y_label: "RMSE / participants' mean RMSE on the field".into(),
    };
    points_by_field(&series, &labels, &out.join(stem))?;
    Ok(Some(Written {
        stem: PathBuf::from(stem),
        caption: format!(
            "Each {who} run's RMSE ({key}) divided by the mean over participants on that \
             field, against the field's position in that participant's order; a falling \
             trend would show learning."
        ),
    }))
}

fn truth<'a>(truths: &'a [Truth<'a>], id: usize) -> Option<&'a Field> {
    truths.iter().find(|t| t.id == id).map(|t| t.field)
}

fn panel<'a>(field: &'a Field, run: &RunRecord, title: String) -> PathPanel<'a> {
    PathPanel {
        field,
        title,
        path: run.sampled_path(),
        samples: run.samples.iter().map(|s| s.cell).collect(),
    }
}

/// The best participant's path on each field next to the best robot's.
pub fn best_paths(
    s: &Scored,
    runs: &[RunRecord],
    truths: &[Truth<'_>],
    best: &str,
    robot: &Group,
    out: &Path,
    stem: &str,
) -> Result<Option<Written>, PlotError> {
    let mut panels = Vec::new();
    for (field, _) in s.fields() {
        let Some(f) = truth(truths, field) else {
            continue;
        };
        let find = |who: &str, kind| {
            runs.iter()
                .zip(&s.runs)
                .find(|(r, sc)| r.scenario == field && r.who == who && sc.kind == kind)
        };
        let score =
            |sc: &crate::evaluation::RunScores| rmse_of(sc, Reconstruction::Gp).unwrap_or(f64::NAN);
        let (Some((h, hs)), Some((r, rs))) = (
            find(best, s.population),
            find(&robot.label(), tidepool_core::record::RunKind::Robot),
        ) else {
            continue;
        };
        panels.push(panel(
            f,
            h,
            format!("field {field}: {best}, GP RMSE {:.2}", score(hs)),
        ));
        panels.push(panel(
            f,
            r,
            format!("field {field}: {}, GP RMSE {:.2}", robot.label(), score(rs)),
        ));
    }
    if panels.is_empty() {
        return Ok(None);
    }
    let who = population_label(s.population);
    let title = format!(
        "Best of the {who} ({best}, left) and best robot ({}, right)",
        robot.label()
    );
    path_panels(&panels, 2, &title, &out.join(stem))?;
    Ok(Some(Written {
        stem: PathBuf::from(stem),
        caption: format!(
            "Paths (white line from the start circle) and samples (dots) of the best of the \
             {who} by mean GP RMSE, {best}, next to the best robot planner, {}, on each field.",
            robot.label()
        ),
    }))
}

/// Every participant's path on one field, as small multiples.
pub fn all_paths(
    s: &Scored,
    runs: &[RunRecord],
    truths: &[Truth<'_>],
    field: usize,
    out: &Path,
    stem: &str,
) -> Result<Option<Written>, PlotError> {
    let Some(f) = truth(truths, field) else {
        return Ok(None);
    };
    let panels: Vec<PathPanel<'_>> = runs
        .iter()
        .zip(&s.runs)
        .filter(|(r, sc)| r.scenario == field && sc.kind == s.population)
        .map(|(r, sc)| {
            let e = rmse_of(sc, Reconstruction::Gp).unwrap_or(f64::NAN);
            panel(f, r, format!("{}: GP RMSE {e:.2}", r.who))
        })
        .collect();
    if panels.is_empty() {
        return Ok(None);
    }
    let who = population_label(s.population);
    path_panels(
        &panels,
        4,
        &format!("Field {field}: every one of the {who}"),
        &out.join(stem),
    )?;
    Ok(Some(Written {
        stem: PathBuf::from(stem),
        caption: format!("Field {field}: the path and samples of each of the {who}."),
    }))
}

/// A picture of one field, with a path (start first) when given.
pub fn field_picture(
    field: &Field,
    title: String,
    path: &[Cell],
    out: &Path,
    stem: &str,
) -> Result<Written, PlotError> {
    let mut fig = FieldFigure::for_field(title.clone(), field);
    fig.path = path.to_vec();
    field_figure(field, &fig, &out.join(stem))?;
    Ok(Written {
        stem: PathBuf::from(stem),
        caption: title,
    })
}

/// Each run's path and samples on its own field, one figure per run
/// (`<dir>/field_NN_<who>`), drawn in parallel.
pub fn run_maps(
    runs: &[RunRecord],
    truths: &[Truth<'_>],
    out: &Path,
    dir: &str,
) -> Result<Vec<Written>, PlotError> {
    runs.par_iter()
        .filter_map(|r| Some((r, truths.iter().find(|t| t.id == r.scenario)?)))
        .map(|(r, t)| {
            let stem = format!("{dir}/field_{:02}_{}", r.scenario, who_file_name(&r.who));
            let mut fig = FieldFigure::for_field(
                format!("Scenario {} ({}): {}", r.scenario, t.family, r.who),
                t.field,
            );
            fig.path = r.sampled_path();
            fig.samples = r.samples.iter().map(|x| x.cell).collect();
            field_figure(t.field, &fig, &out.join(&stem))?;
            Ok(Written {
                stem: PathBuf::from(stem),
                caption: fig.title,
            })
        })
        .collect()
}

/// The figures that summarise a set of runs whatever its size: Table 1 as boxes per family
/// for every reconstruction scored (`<dir>/families_<reconstruction>`).
pub fn summary_figures(s: &Scored, out: &Path, dir: &str) -> Result<Vec<Written>, PlotError> {
    let mut written = Vec::new();
    for key in crate::analysis::reconstructions(s) {
        let stem = format!("{dir}/families_{}", key.key());
        written.extend(family_boxes(s, key, out, &stem)?);
    }
    Ok(written)
}

/// The figures of a set of runs without a study page (`reproduce`, `evaluate`): each run on
/// its field, the summary figures, Figs. 3 and 4 for every reconstruction scored, and
/// Figs. 5 and 6 when the over-time series was computed; files under `out/<dir>/`.
pub fn run_set_figures(
    s: &Scored,
    runs: &[RunRecord],
    truths: &[Truth<'_>],
    out: &Path,
    dir: &str,
) -> Result<Vec<Written>, PlotError> {
    let mut written = run_maps(runs, truths, out, dir)?;
    written.extend(summary_figures(s, out, dir)?);
    for key in crate::analysis::reconstructions(s) {
        let stem = format!("{dir}/per_field_{}", key.key());
        written.extend(per_field_boxes(s, key, out, &stem)?);
    }
    let boxes = crate::analysis::over_time(s);
    for family in [Subset::Gp, Subset::Gmm, Subset::Field] {
        let stem = format!("{dir}/over_time_{}_fields", family.name().to_lowercase());
        written.extend(over_time_boxes(s, &boxes, family, out, &stem)?);
    }
    Ok(written)
}

/// The acceptance of suggestions per bin (of the mission, or of the suggestion's distance),
/// one marker per assisted condition and bin.
pub fn acceptance_figure(
    rows: &[AcceptanceRow],
    by: AcceptanceBy,
    out: &Path,
    stem: &str,
) -> Result<Option<Written>, PlotError> {
    let mine: Vec<&AcceptanceRow> = rows.iter().filter(|r| r.by == by).collect();
    let mut bins: Vec<(u64, String)> = mine.iter().map(|r| (r.lo as u64, r.bin())).collect();
    bins.sort();
    bins.dedup();
    if bins.is_empty() {
        return Ok(None);
    }
    let mut conditions: Vec<&str> = mine.iter().map(|r| r.condition.as_str()).collect();
    conditions.dedup();
    let series: Vec<BoxSeries> = conditions
        .iter()
        .enumerate()
        .map(|(k, c)| BoxSeries {
            name: (*c).to_string(),
            style: k,
            entries: mine
                .iter()
                .filter(|r| r.condition == *c)
                .filter_map(|r| {
                    let at = bins.iter().position(|b| b.1 == r.bin())?;
                    Some((at, Entry::Point(r.acceptance)))
                })
                .collect(),
        })
        .collect();
    let (what, x_label) = match by {
        AcceptanceBy::Samples => (
            "over the mission",
            "samples collected before the suggestion",
        ),
        AcceptanceBy::DistanceM => (
            "by the suggestion's distance",
            "distance from the participant's position to the suggestion (m)",
        ),
    };
    let labels = ChartLabels {
        title: format!("Suggestions taken {what}"),
        x_label: x_label.into(),
        y_label: "share of suggestions taken".into(),
    };
    let categories: Vec<String> = bins.into_iter().map(|b| b.1).collect();
    grouped_boxplot(&categories, &series, &labels, &out.join(stem))?;
    Ok(Some(Written {
        stem: PathBuf::from(stem),
        caption: format!(
            "Share of the shown suggestions that the participants took, {what}, one marker per \
             assisted condition and bin (counts in the table beside)."
        ),
    }))
}
