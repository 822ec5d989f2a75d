//! The figures the commands write, built from records and scores only.

use std::path::Path;

use anyhow::Result;
use rayon::prelude::*;
use tidepool_core::Cell;
use tidepool_core::record::RunRecord;
use tidepool_eval::evaluation::RunScores;
use tidepool_eval::plot::{
    ChartLabels, FieldFigure, FieldPoints, MethodSeries, StepStats, field_figure, points_by_field,
    series_over_time,
};
use tidepool_eval::table::{method_of, over_time};

use crate::cmd::common::LoadedScenario;

/// A picture of one scenario, with a path (start first) when given.
pub fn scenario_picture(dir: &Path, s: &LoadedScenario, path: &[Cell]) -> Result<()> {
    let mut fig = FieldFigure::new(format!("Scenario {} ({} field)", s.id, s.family));
    fig.path = path.to_vec();
    field_figure(&s.field, &fig, &dir.join(format!("scenario_{:02}", s.id)))?;
    Ok(())
}

/// Every figure of `reproduce`: each field with each robot's path, RMSE per field by
/// method for each reconstruction, and GP RMSE over time for each field family.
pub fn reproduce_figures(
    dir: &Path,
    scenarios: &[LoadedScenario],
    runs: &[RunRecord],
    scores: &[RunScores],
) -> Result<()> {
    runs.par_iter().try_for_each(|r| -> Result<()> {
        let Some(s) = scenarios.iter().find(|s| s.id == r.scenario) else {
            return Ok(());
        };
        let mut fig = FieldFigure::new(format!("Scenario {} ({}): {}", s.id, s.family, r.who));
        fig.path = r.sampled_path();
        fig.samples = r.samples.iter().map(|x| x.cell).collect();
        field_figure(
            &s.field,
            &fig,
            &dir.join(format!("field_{:02}_{}", s.id, r.who)),
        )?;
        Ok(())
    })?;

    let mut keys: Vec<String> = scores
        .iter()
        .flat_map(|s| s.scores.iter().map(|x| x.key()))
        .collect();
    keys.sort();
    keys.dedup();
    for key in &keys {
        let mut series: Vec<FieldPoints> = Vec::new();
        for s in scores {
            let m = method_of(s);
            let Some(sc) = s.scores.iter().find(|x| &x.key() == key) else {
                continue;
            };
            match series.iter_mut().find(|f| f.method == m) {
                Some(f) => f.points.push((s.scenario, sc.rmse)),
                None => series.push(FieldPoints {
                    method: m,
                    points: vec![(s.scenario, sc.rmse)],
                }),
            }
        }
        let labels = ChartLabels {
            title: format!("RMSE per field, {} reconstruction", key.replace('_', " ")),
            x_label: "field".into(),
            y_label: "RMSE (true, ug/L)".into(),
        };
        points_by_field(&series, &labels, &dir.join(format!("per_field_rmse_{key}")))?;
    }

    let rows = over_time(scores);
    for (family, label) in [("GP", "GP fields"), ("GMM", "GMM fields")] {
        let mut series: Vec<MethodSeries> = Vec::new();
        for r in rows.iter().filter(|r| r.family == family) {
            let st = StepStats {
                samples: r.samples,
                mean: r.rmse_mean,
                min: r.rmse_min,
                max: r.rmse_max,
            };
            match series.iter_mut().find(|m| m.method == r.method) {
                Some(m) => m.steps.push(st),
                None => series.push(MethodSeries {
                    method: r.method.clone(),
                    steps: vec![st],
                }),
            }
        }
        if series.is_empty() {
            continue;
        }
        let labels = ChartLabels {
            title: format!("GP-model RMSE over time, {label}: mean and min-max"),
            x_label: "samples collected".into(),
            y_label: "RMSE (true, ug/L)".into(),
        };
        let stem = format!("over_time_{}_fields", family.to_lowercase());
        series_over_time(&series, &labels, &dir.join(stem))?;
    }
    Ok(())
}
