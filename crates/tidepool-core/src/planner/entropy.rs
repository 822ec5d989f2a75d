//! GP-based planners: maximum entropy, and entropy plus a weighted predictive mean
//! (SPEC.md, "The robot side"; the paper's equations 4 and 5).

use serde::{Deserialize, Serialize};

use super::{Decision, Planner, Refit, StepNote, random_cell};
use crate::gp::GpConfig;
use crate::path::MissionView;
use crate::rng::Rng;
use crate::{CoordFrame, Result};

/// How the entropy+mean score normalises its two terms, H/max(H) and mu/max(mu).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum MeanScale {
    /// The paper's x/max(x) for each term whenever max(x) > 0; otherwise x/max|x|.
    /// Both terms can have a non-positive maximum: every predicted mean negative (a
    /// zero-mean GP can predict that), or every predictive variance below 1/(2 pi e)
    /// so that every entropy is negative (seen on mixture fields whose first samples
    /// are all background). Dividing by a negative maximum flips the term: the paper's
    /// form then prefers the lowest means, or the best-known cells, and can spend every
    /// remaining waypoint on cells already sampled. A zero maximum drops the mean term.
    SignSafe,
    /// x/max(x) always, the paper's form, flips included. Kept for comparison.
    #[cfg_attr(feature = "clap", value(name = "paper"))]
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
    /// The planner's GP (the paper's: SE + white noise), refitted as `refit` says.
    pub gp: GpConfig,
    /// Cells it may choose.
    pub candidates: Candidates,
    /// When its GP's hyperparameters are optimised (every waypoint unless set).
    pub refit: Refit,
    name: &'static str,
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
            candidates: Candidates::All,
            refit: Refit::default(),
            name,
        }
    }
}

/// Per-cell entropy 0.5 ln(2 pi e var) of a Gaussian with variance `var` (floored at the
/// smallest positive double so that a zero variance gives a finite, very low entropy).
pub fn entropy(var: f64) -> f64 {
    if var.is_nan() {
        // Not a variance at all: no entropy, rather than the lowest one.
        return f64::NAN;
    }
    0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * var.max(f64::MIN_POSITIVE)).ln()
}

/// Index of the largest score among the allowed cells; the first one on ties. A NaN score
/// is never chosen (it compares as nothing); `None` when no allowed cell has a number.
fn argmax_where(scores: &[f64], allowed: impl Fn(usize) -> bool) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, &s) in scores.iter().enumerate() {
        if allowed(i) && !s.is_nan() && best.is_none_or(|b| s > scores[b]) {
            best = Some(i);
        }
    }
    best
}

/// Which cells a GP planner may choose as its next waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Candidates {
    /// Only cells not yet revealed, so every waypoint reveals at least one new cell.
    Unrevealed,
    /// Any cell but the current one, as the paper's planner (the default). With the
    /// sign-safe normalisation a waypoint that reveals nothing is rare (1 in 1618 over
    /// seeds 1-5 and 18); with the paper's, a flipped entropy term can spend every
    /// waypoint on sampled cells.
    All,
}

/// The acquisition scores of every cell from predicted means and latent variances.
pub fn scores(acquisition: Acquisition, mean: &[f64], var: &[f64]) -> Vec<f64> {
    let h: Vec<f64> = var.iter().map(|&v| entropy(v)).collect();
    match acquisition {
        Acquisition::Entropy => h,
        Acquisition::EntropyMean { alpha, scale } => {
            let norm = |x: &[f64]| {
                let max = x.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
                match scale {
                    MeanScale::SignSafe if max > 0.0 => max,
                    MeanScale::SignSafe => x.iter().fold(0.0f64, |a, &b| a.max(b.abs())),
                    MeanScale::PaperMax => max,
                }
            };
            let (hscale, mscale) = (norm(&h), norm(mean));
            let hterm = |e: f64| if hscale == 0.0 { e } else { e / hscale };
            let mterm = |m: f64| {
                if mscale == 0.0 {
                    0.0
                } else {
                    alpha * m / mscale
                }
            };
            h.iter()
                .zip(mean)
                .map(|(&e, &m)| hterm(e) + mterm(m))
                .collect()
        }
    }
}

impl Planner for EntropyPlanner {
    fn name(&self) -> &str {
        self.name
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        let gp = match self.refit.fit(view, &self.gp, rng) {
            Ok(gp) => gp,
            Err(d) => return Ok(*d),
        };
        let pred = self
            .refit
            .predict(&gp, &view.grid.all_coords(CoordFrame::Grid));
        let s = scores(self.acquisition, &pred.mean, &pred.var);
        let here = view.grid.index(view.position);
        let visit = |i: usize| view.chart.can_visit_index(i);
        let best = match self.candidates {
            Candidates::Unrevealed => argmax_where(&s, |i| !view.revealed[i] && visit(i)),
            Candidates::All => None,
        };
        // With every cell revealed (a budget as large as the grid) fall back to any cell.
        let Some(best) = best.or_else(|| argmax_where(&s, |i| i != here && visit(i))) else {
            let mut d = Decision::plain(random_cell(view, rng));
            d.note = Some(StepNote::NanPredictions);
            d.fit = Some(gp.report().clone());
            return Ok(d);
        };
        Ok(Decision {
            waypoint: view.grid.cell(best),
            fit: Some(gp.report().clone()),
            note: None,
            suggestion: None,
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
        assert_eq!(argmax_where(&s, |_| true).unwrap(), 1);
        // The paper's normalisation flips: it now prefers the lowest mean.
        let p = scores(a(MeanScale::PaperMax), &mean, &var);
        assert_eq!(argmax_where(&p, |_| true).unwrap(), 0);
        // With a positive maximum both agree, even when some mean is more negative.
        let mean = vec![3.0, 1.0, -5.0];
        assert_eq!(
            scores(a(MeanScale::SignSafe), &mean, &var),
            scores(a(MeanScale::PaperMax), &mean, &var)
        );
    }

    #[test]
    fn all_negative_entropies_keep_preferring_uncertain_cells_with_sign_safe() {
        // Every variance below 1/(2 pi e): every entropy is negative.
        let var = vec![0.01, 0.001, 0.02];
        let mean = vec![1.0, 1.0, 1.0];
        let a = |scale| Acquisition::EntropyMean { alpha: 0.25, scale };
        let s = scores(a(MeanScale::SignSafe), &mean, &var);
        assert_eq!(argmax_where(&s, |_| true).unwrap(), 2);
        // The paper's form flips and goes for the best-known cell.
        let p = scores(a(MeanScale::PaperMax), &mean, &var);
        assert_eq!(argmax_where(&p, |_| true).unwrap(), 1);
    }

    #[test]
    fn nan_scores_are_never_chosen_and_a_nan_variance_has_no_entropy() {
        assert!(entropy(f64::NAN).is_nan());
        assert!(
            entropy(0.0).is_finite(),
            "a zero variance: the floor's entropy"
        );
        let nan = f64::NAN;
        assert_eq!(argmax_where(&[nan, 1.0, 3.0], |_| true), Some(2));
        assert_eq!(argmax_where(&[1.0, nan, 0.5], |_| true), Some(0));
        assert_eq!(argmax_where(&[nan, nan], |_| true), None);
    }

    #[test]
    fn argmax_skips_the_current_cell() {
        assert_eq!(argmax_where(&[5.0, 1.0, 3.0], |i| i != 0), Some(2));
        assert_eq!(argmax_where(&[5.0, 1.0, 5.0], |i| i != 1), Some(0));
        assert_eq!(argmax_where(&[5.0], |i| i != 0), None);
    }
}
