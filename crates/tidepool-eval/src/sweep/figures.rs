//! The figures the paper should have had: each planner's GP-model RMSE as a ratio to
//! `random`'s on the same scenario, as a function of one generator setting (blob size,
//! blob count, elongation, noise), one line per planner with a 95% band.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde::Serialize;

use super::{Plan, Setting};
use crate::analysis::{StatsConfig, Subset, rmse_of};
use crate::evaluation::{Reconstruction, RunScores};
use crate::plot::{ChartLabels, MethodSeries, PlotError, StepStats, lines_with_bands};
use crate::stats::bootstrap_mean_ci;

/// One point of a figure: a planner's mean ratio to random at one value of an axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RatioPoint {
    /// The setting swept (`mixture_sd`, `mixture_components`, `elongation`, `noise`).
    pub axis: &'static str,
    /// Its value (the midpoint of a range).
    pub x: f64,
    /// The fields the ratio is over.
    pub family: Subset,
    /// The planner.
    pub planner: String,
    /// Scenarios paired with a random run.
    pub n: usize,
    /// Mean over scenarios of RMSE(planner) / RMSE(random), GP model.
    pub mean_ratio: f64,
    /// Lower end of its bootstrap interval.
    pub ci_lo: Option<f64>,
    /// Upper end.
    pub ci_hi: Option<f64>,
}

/// The axes drawn, the fields each affects, the value of a setting on it, and the integer
/// scale the chart stores it at.
type AxisOf = fn(&Setting) -> f64;
const AXES: [(&str, &str, Subset, AxisOf, f64); 4] = [
    (
        "mixture_sd",
        "blob size (midpoint of the sd range), m",
        Subset::Gmm,
        |s| 0.5 * (s.mixture_sd[0] + s.mixture_sd[1]),
        0.5,
    ),
    (
        "mixture_components",
        "blobs per mixture (midpoint of the range)",
        Subset::Gmm,
        |s| 0.5 * (s.mixture_components[0] + s.mixture_components[1]) as f64,
        0.5,
    ),
    (
        "elongation",
        "blob elongation (midpoint of the range)",
        Subset::Gmm,
        |s| 0.5 * (s.elongation[0] + s.elongation[1]),
        0.05,
    ),
    (
        "noise",
        "noise half-width / field maximum",
        Subset::All,
        |s| s.noise,
        0.001,
    ),
];

/// Every axis the plan varies, every value on it and every planner: the mean ratio to
/// `random` (settings that share the value pooled), with a bootstrap interval over
/// scenarios. Empty without `random` in the plan.
pub fn ratio_to_random(
    plan: &Plan,
    by_setting: &HashMap<usize, Vec<RunScores>>,
    stats: &StatsConfig,
) -> Vec<RatioPoint> {
    let mut out = Vec::new();
    if !plan.planners.iter().any(|p| p == "random") {
        return out;
    }
    for (axis, _, subset, value, _) in AXES {
        let mut values: Vec<f64> = plan.settings.iter().map(value).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        if values.len() < 2 {
            continue;
        }
        // Per setting: each planner's ratios on the axis's fields, in run order.
        let per_setting: Vec<HashMap<&str, Vec<f64>>> = plan
            .settings
            .iter()
            .map(|s| {
                let runs = by_setting.get(&s.index).map_or(&[][..], Vec::as_slice);
                ratios_to_random(runs, subset)
            })
            .collect();
        for &x in &values {
            for planner in plan.planners.iter().filter(|p| *p != "random") {
                let ratios: Vec<f64> = plan
                    .settings
                    .iter()
                    .zip(&per_setting)
                    .filter(|(s, _)| value(s) == x)
                    .filter_map(|(_, r)| r.get(planner.as_str()))
                    .flatten()
                    .copied()
                    .collect();
                if ratios.is_empty() {
                    continue;
                }
                let ci = bootstrap_mean_ci(&ratios, stats.resamples, stats.level, stats.seed);
                out.push(RatioPoint {
                    axis,
                    x,
                    family: subset,
                    planner: planner.clone(),
                    n: ratios.len(),
                    mean_ratio: ratios.iter().sum::<f64>() / ratios.len() as f64,
                    ci_lo: ci.map(|c| c.lo),
                    ci_hi: ci.map(|c| c.hi),
                });
            }
        }
    }
    out
}

/// Each planner's RMSE(run) / RMSE(random's run on the same (seed, scenario)), GP model,
/// over the runs on `subset`'s fields, in run order.
fn ratios_to_random(runs: &[RunScores], subset: Subset) -> HashMap<&str, Vec<f64>> {
    let random: BTreeMap<(u64, usize), f64> = runs
        .iter()
        .filter(|r| r.who == "random" && subset.contains(r.family))
        .filter_map(|r| Some(((r.seed, r.scenario), rmse_of(r, Reconstruction::Gp)?)))
        .collect();
    let mut out: HashMap<&str, Vec<f64>> = HashMap::new();
    for r in runs
        .iter()
        .filter(|r| r.who != "random" && subset.contains(r.family))
    {
        if let (Some(a), Some(b)) = (
            rmse_of(r, Reconstruction::Gp),
            random.get(&(r.seed, r.scenario)),
        ) && *b > 0.0
        {
            out.entry(r.who.as_str()).or_default().push(a / b);
        }
    }
    out
}

/// Draws one figure per axis in `points` into `dir` (`ratio_random_<axis>.svg/png`);
/// returns the stems written.
pub fn draw_ratio_figures(points: &[RatioPoint], dir: &Path) -> Result<Vec<String>, PlotError> {
    let mut written = Vec::new();
    for (axis, label, subset, _, scale) in AXES {
        let mine: Vec<&RatioPoint> = points.iter().filter(|p| p.axis == axis).collect();
        if mine.is_empty() {
            continue;
        }
        let mut planners: Vec<&str> = Vec::new();
        for p in &mine {
            if !planners.contains(&p.planner.as_str()) {
                planners.push(&p.planner);
            }
        }
        let series: Vec<MethodSeries> = planners
            .iter()
            .map(|name| MethodSeries {
                method: name.to_string(),
                steps: mine
                    .iter()
                    .filter(|p| p.planner == *name)
                    .map(|p| StepStats {
                        samples: (p.x / scale).round() as usize,
                        mean: p.mean_ratio,
                        min: p.ci_lo.unwrap_or(p.mean_ratio),
                        max: p.ci_hi.unwrap_or(p.mean_ratio),
                    })
                    .collect(),
            })
            .collect();
        let stem = format!("ratio_random_{axis}");
        let labels = ChartLabels {
            title: format!("GP-model RMSE / random's on the same field, {subset} fields"),
            x_label: label.to_string(),
            y_label: "RMSE ratio to random".into(),
        };
        lines_with_bands(
            &series,
            &labels,
            "line: mean ratio; band: 95% CI",
            scale,
            &dir.join(&stem),
        )?;
        written.push(stem);
    }
    Ok(written)
}
