//! Table 2 (the survey), the over-time boxes, and the best participant and robot.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use tidepool_core::record::RunKind;

use super::{Group, Scored, Subset, rmse_of};
use crate::evaluation::Reconstruction;
use crate::stats::{BoxStats, box_stats, mean};

/// Table 2: how many participants ticked each strategy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrategyRow {
    /// `human` or `agent`.
    pub kind: String,
    /// The strategy.
    pub strategy: String,
    /// Participants who ticked it.
    pub count: usize,
    /// Participants of this kind who answered the survey.
    pub respondents: usize,
}

/// Table 2 from the participants' surveys, people and agents counted apart.
pub fn strategies(s: &Scored) -> Vec<StrategyRow> {
    let mut rows = Vec::new();
    for (kind, name) in [(RunKind::Human, "human"), (RunKind::Agent, "agent")] {
        let answered: Vec<_> = s
            .participants
            .iter()
            .filter(|p| p.kind == kind)
            .filter_map(|p| p.survey.as_ref())
            .collect();
        if answered.is_empty() {
            continue;
        }
        for strategy in ["coverage", "maxima", "boundaries", "other"] {
            rows.push(StrategyRow {
                kind: name.to_string(),
                strategy: strategy.to_string(),
                count: answered
                    .iter()
                    .filter(|a| a.strategies.iter().any(|x| x == strategy))
                    .count(),
                respondents: answered.len(),
            });
        }
    }
    rows
}

/// One box of Figs. 5 and 6: a group's GP-model RMSE after `samples` samples on a family.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OverTimeBox {
    /// `GP` or `GMM`.
    pub family: Subset,
    /// Group label.
    pub method: String,
    /// Samples used.
    pub samples: usize,
    /// Runs.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Median.
    pub median: f64,
    /// First quartile.
    pub q1: f64,
    /// Third quartile.
    pub q3: f64,
    /// Lower whisker.
    pub whisker_lo: f64,
    /// Upper whisker.
    pub whisker_hi: f64,
    /// Values beyond the whiskers.
    pub outliers: usize,
}

/// The over-time boxes per family, group and checkpoint, with the full box statistics.
pub fn over_time(s: &Scored) -> Vec<(OverTimeBox, BoxStats)> {
    let mut acc: BTreeMap<(Subset, usize, usize), Vec<f64>> = BTreeMap::new();
    for (i, r) in s.runs.iter().enumerate() {
        let g = s.style(&s.groups[i]);
        for tp in &r.over_time {
            acc.entry((Subset::of(r.family), g, tp.samples))
                .or_default()
                .push(tp.rmse);
        }
    }
    acc.into_iter()
        .filter_map(|((family, g, samples), v)| {
            let b = box_stats(&v)?;
            Some((
                OverTimeBox {
                    family,
                    method: s.order[g].label(),
                    samples,
                    n: b.n,
                    mean: b.mean,
                    min: b.min,
                    max: b.max,
                    median: b.median,
                    q1: b.q1,
                    q3: b.q3,
                    whisker_lo: b.whisker_lo,
                    whisker_hi: b.whisker_hi,
                    outliers: b.outliers.len(),
                },
                b,
            ))
        })
        .collect()
}

/// The participant with the lowest mean GP RMSE over the fields they played (most fields
/// first, so a participant who stopped early is not "best" on two fields).
pub fn best_participant(s: &Scored) -> Option<String> {
    let mut acc: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for i in s.population_runs() {
        if let Some(v) = rmse_of(&s.runs[i], Reconstruction::Gp) {
            acc.entry(s.runs[i].who.as_str()).or_default().push(v);
        }
    }
    acc.into_iter()
        .filter_map(|(who, v)| Some((who, v.len(), mean(&v)?)))
        .min_by(|a, b| b.1.cmp(&a.1).then(a.2.total_cmp(&b.2)))
        .map(|(who, _, _)| who.to_string())
}

/// The robot with the lowest mean GP RMSE over all its runs.
pub fn best_robot(s: &Scored) -> Option<Group> {
    s.robots()
        .into_iter()
        .filter_map(|g| {
            let v: Vec<f64> = (0..s.runs.len())
                .filter(|&i| &s.groups[i] == g)
                .filter_map(|i| rmse_of(&s.runs[i], Reconstruction::Gp))
                .collect();
            Some((g.clone(), mean(&v)?))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(g, _)| g)
}
