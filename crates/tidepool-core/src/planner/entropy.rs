//! GP-based planners: maximum entropy, and entropy plus a weighted predictive mean
//! (SPEC.md, "The robot side"; the paper's equations 4 and 5).

use serde::{Deserialize, Serialize};

use super::{Decision, Planner, random_cell};
use crate::Result;
use crate::gp::{Gp, GpConfig};
use crate::path::MissionView;
use crate::rng::Rng;

/// How the entropy+mean score normalises the predicted mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeanScale {
    /// mu / max(mu) as the paper whenever max(mu) > 0; when every predicted mean is
    /// negative (a zero-mean GP can predict that) mu / max|mu| instead, which keeps
    /// "higher mean is better" where the paper's form flips. If every mean is zero the
    /// mean term is dropped.
    SignSafe,
    /// mu / max(mu), the paper's form: flips the sign of the term when every mean is
    /// negative, then favours the lowest predicted values. Kept for comparison.
    PaperMax,
}

/// What the GP planner maximises over the cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Acquisition {
    /// H = 0.5 ln(2 pi e sigma^2), the latent predictive entropy.
    Entropy,
    /// G = H / max(H) + alpha * mu / scale(mu).
    EntropyMean {
        /// Weight of the mean term (the paper: 0.25).
        alpha: f64,
        /// Normalisation of the mean term.
        scale: MeanScale,
    },
}

/// Refits a GP on all samples before every waypoint (from the configured initial
/// hyperparameters, as the paper did) and goes to the cell that maximises the acquisition.
#[derive(Debug, Clone)]
pub struct EntropyPlanner {
    /// The acquisition function.
    pub acquisition: Acquisition,
    /// The planner's GP (the paper's: SE + white noise, refitted each time).
    pub gp: GpConfig,
    name: &'static str,
    cells_xy: Vec<[f64; 2]>,
}

impl EntropyPlanner {
    /// A planner with the paper's GP configuration.
    pub fn new(acquisition: Acquisition) -> Self {
        EntropyPlanner::with_gp(acquisition, GpConfig::planner())
    }

    /// A planner with the given GP configuration.
    pub fn with_gp(acquisition: Acquisition, gp: GpConfig) -> Self {
        let name = match acquisition {
            Acquisition::Entropy => "entropy",
            Acquisition::EntropyMean { .. } => "entropy_mean",
        };
        EntropyPlanner {
            acquisition,
            gp,
            name,
            cells_xy: Vec::new(),
        }
    }
}

/// Per-cell entropy 0.5 ln(2 pi e var) of a Gaussian with variance `var` (floored at the
/// smallest positive double so that a zero variance gives a finite, very low entropy).
pub fn entropy(var: f64) -> f64 {
    0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * var.max(f64::MIN_POSITIVE)).ln()
}

/// Index of the largest score, skipping `skip`; the first one on ties.
fn argmax_except(scores: &[f64], skip: usize) -> usize {
    let mut best = if skip == 0 { 1 } else { 0 };
    for (i, &s) in scores.iter().enumerate() {
        if i != skip && s > scores[best] {
            best = i;
        }
    }
    best
}

/// The acquisition scores of every cell from predicted means and latent variances.
pub fn scores(acquisition: Acquisition, mean: &[f64], var: &[f64]) -> Vec<f64> {
    let h: Vec<f64> = var.iter().map(|&v| entropy(v)).collect();
    match acquisition {
        Acquisition::Entropy => h,
        Acquisition::EntropyMean { alpha, scale } => {
            let hmax = h.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
            let mmax = mean.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
            let mscale = match scale {
                MeanScale::SignSafe if mmax > 0.0 => mmax,
                MeanScale::SignSafe => mean.iter().fold(0.0f64, |a, &b| a.max(b.abs())),
                MeanScale::PaperMax => mmax,
            };
            let mterm = |m: f64| {
                if mscale == 0.0 {
                    0.0
                } else {
                    alpha * m / mscale
                }
            };
            // H/max(H) as the paper writes it; max(H) > 0 whenever some variance exceeds
            // 1/(2 pi e) ~ 0.059, true on any field scaled to 0..20 far from the samples.
            h.iter()
                .zip(mean)
                .map(|(&hi, &m)| hi / hmax + mterm(m))
                .collect()
        }
    }
}

impl Planner for EntropyPlanner {
    fn name(&self) -> &str {
        self.name
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        if view.samples.is_empty() {
            return Ok(Decision::plain(random_cell(view, rng)));
        }
        if self.cells_xy.len() != view.grid.len() {
            self.cells_xy = view.grid.cells().map(|c| view.grid.xy_m(c)).collect();
        }
        let x: Vec<[f64; 2]> = view
            .samples
            .iter()
            .map(|s| view.grid.xy_m(s.cell))
            .collect();
        let y: Vec<f64> = view.samples.iter().map(|s| s.value).collect();
        let gp = match Gp::fit(&x, &y, &self.gp) {
            Ok(gp) => gp,
            Err(e) => {
                let mut d = Decision::plain(random_cell(view, rng));
                d.note = Some(format!("GP fit failed ({e}); random waypoint instead"));
                return Ok(d);
            }
        };
        let pred = gp.predict(&self.cells_xy);
        let s = scores(self.acquisition, &pred.mean, &pred.var);
        let here = view.grid.index(view.position);
        let best = argmax_except(&s, here);
        Ok(Decision {
            waypoint: view.grid.cell(best),
            fit: Some(gp.report().clone()),
            note: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entropy_formula() {
        let v = 2.0;
        let h = 0.5 * (2.0 * std::f64::consts::PI * v).ln() + 0.5;
        assert!((entropy(v) - h).abs() < 1e-14);
    }

    #[test]
    fn negative_means_keep_preferring_high_values_with_sign_safe() {
        let var = vec![1.0, 1.0, 1.0];
        let mean = vec![-3.0, -1.0, -2.0];
        let a = |scale| Acquisition::EntropyMean { alpha: 0.25, scale };
        let s = scores(a(MeanScale::SignSafe), &mean, &var);
        assert_eq!(argmax_except(&s, usize::MAX), 1);
        // The paper's normalisation flips: it now prefers the lowest mean.
        let p = scores(a(MeanScale::PaperMax), &mean, &var);
        assert_eq!(argmax_except(&p, usize::MAX), 0);
        // With a positive maximum both agree, even when some mean is more negative.
        let mean = vec![3.0, 1.0, -5.0];
        assert_eq!(
            scores(a(MeanScale::SignSafe), &mean, &var),
            scores(a(MeanScale::PaperMax), &mean, &var)
        );
    }

    #[test]
    fn argmax_skips_the_current_cell() {
        assert_eq!(argmax_except(&[5.0, 1.0, 3.0], 0), 2);
        assert_eq!(argmax_except(&[5.0, 1.0, 5.0], 1), 0);
    }
}
