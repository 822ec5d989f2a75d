//! The learning effect: error against the position of a field in the participant's order.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};

use super::{Scored, population_label, reconstructions, rmse_of};
use crate::evaluation::Reconstruction;
use crate::stats::{mean, spearman};

/// Error against the position in the participant's order, under one reconstruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearningRow {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// `humans` or `agents (scripted)`.
    pub population: String,
    /// Runs with a known position.
    pub n: usize,
    /// Spearman's rho of (position, relative error).
    pub rho: f64,
    /// Its two-sided p-value.
    pub p_value: f64,
    /// Why no correlation could be computed, if so.
    pub note: Option<String>,
}

/// One participant run's position in their order and its relative error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearningPoint {
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// Participant code.
    pub who: String,
    /// Field id.
    pub field: usize,
    /// 1-based position of the field in the participant's order.
    pub position: usize,
    /// True RMSE.
    pub rmse: f64,
    /// RMSE over the participants' mean RMSE on that field (fields differ in difficulty).
    pub relative: f64,
}

/// The learning-effect points: every participant run with its position and relative error.
pub fn learning_points(s: &Scored) -> Vec<LearningPoint> {
    let order: HashMap<&str, &[usize]> = s
        .participants
        .iter()
        .map(|p| (p.code.as_str(), p.order.as_slice()))
        .collect();
    let mut out = Vec::new();
    for key in reconstructions(s) {
        let mut by_field: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
        for i in s.population_runs() {
            if let Some(v) = rmse_of(&s.runs[i], key) {
                by_field.entry(s.runs[i].scenario).or_default().push(v);
            }
        }
        for i in s.population_runs() {
            let r = &s.runs[i];
            let (Some(v), Some(ord)) = (rmse_of(r, key), order.get(r.who.as_str())) else {
                continue;
            };
            let Some(pos) = ord.iter().position(|&f| f == r.scenario) else {
                continue;
            };
            let Some(m) = by_field.get(&r.scenario).and_then(|v| mean(v)) else {
                continue;
            };
            out.push(LearningPoint {
                reconstruction: key,
                who: r.who.clone(),
                field: r.scenario,
                position: pos + 1,
                rmse: v,
                relative: if m > 0.0 { v / m } else { f64::NAN },
            });
        }
    }
    out
}

/// True when the participants met the fields in at least two different orders; with one
/// shared order, position and field are confounded.
pub fn orders_vary(s: &Scored) -> bool {
    let mut orders: Vec<&[usize]> = s
        .participants
        .iter()
        .filter(|q| q.kind == s.population && !q.order.is_empty())
        .map(|q| q.order.as_slice())
        .collect();
    orders.sort_unstable();
    orders.dedup();
    orders.len() > 1
}

/// Spearman's rho of position against relative error, per reconstruction.
pub fn learning(s: &Scored, points: &[LearningPoint]) -> Vec<LearningRow> {
    reconstructions(s)
        .into_iter()
        .map(|key| {
            let p: Vec<&LearningPoint> = points
                .iter()
                .filter(|p| p.reconstruction == key && p.relative.is_finite())
                .collect();
            let x: Vec<f64> = p.iter().map(|p| p.position as f64).collect();
            let y: Vec<f64> = p.iter().map(|p| p.relative).collect();
            let mut row = LearningRow {
                reconstruction: key,
                population: population_label(s.population).to_string(),
                n: p.len(),
                rho: f64::NAN,
                p_value: f64::NAN,
                note: None,
            };
            if !orders_vary(s) {
                row.note = Some(
                    "every participant met the fields in the same order, so position and \
                     field are confounded and no learning effect can be estimated (run the \
                     study with --order counterbalanced or random)"
                        .into(),
                );
                return row;
            }
            match spearman(&x, &y) {
                Ok(r) => {
                    row.rho = r.rho;
                    row.p_value = r.p_value;
                }
                Err(e) => row.note = Some(e.to_string()),
            }
            row
        })
        .collect()
}
