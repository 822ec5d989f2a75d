//! Exact Gaussian-process regression: zero prior mean, an isotropic kernel
//! k(x, x') = sf2 R(|x - x'|) plus white noise sn2 on the training diagonal, Gaussian
//! likelihood (Rasmussen & Williams 2006, ch. 2 and 5). R is the paper's squared
//! exponential exp(-d^2 / (2 ell^2)) or a Matern 3/2 or 5/2 ([`Kernel`], as scikit-learn's
//! `RBF` and `Matern`).
//!
//! Coordinates are `[f64; 2]` in the caller's units (the planners and the reconstruction:
//! grid units, `CoordFrame::Grid`, which are the paper's metres on its 10 m cells).
//! With a [`Warp`] the GP models ln(y + c) and predicts the median back in y's units.
//!
//! * **Fitting.** [`Gp::fit`] uses the hyperparameters of [`GpConfig::init`]
//!   ([`Tuning::Fixed`]) or maximises the log marginal likelihood ([`Tuning::Optimize`]):
//!   a Newton method on the profile likelihood in (ln ell, u) (the exact analytic Hessian
//!   at the start and wherever a secant update would lose definiteness, BFGS updates of it
//!   otherwise, an Armijo backtracking line search), where the noise ratio is sn2 / sf2 =
//!   `noise_floor` + e^u and sf2 takes its closed form y^T (R + r I)^-1 y / n. The optimum
//!   is the full likelihood's optimum. The objective is -LML / n; it stops at a gradient norm of 3e-5 (per point,
//!   w.r.t. the log variables), and any stop is accepted as converged only at a gradient
//!   norm <= 1e-4. Deterministic restarts from fixed offsets of the start (ell x3, /3,
//!   noise ratio x10, /10, ...) check the optimum; `max_evals` applies per start.
//! * **Noise collapse.** On noise-free data the likelihood keeps rising as sn2 -> 0. The
//!   reparametrisation r = floor + e^u keeps sn2 / sf2 above `noise_floor` (default 1e-6:
//!   noise sd >= 0.1% of the signal sd) smoothly, with no box for the optimiser to hit; a fit that
//!   ends on the floor says so in [`FitReport::notes`]. The floor is relative, so it means
//!   the same in metres and in degrees (scikit-learn's default bound is an absolute 1e-5).
//! * **Fallbacks.** A line-search stop is accepted as converged only if the gradient is
//!   small there; otherwise that start is reported as not converged (in the notes) and the
//!   best point over all starts is kept. A Cholesky that fails at the final
//!   hyperparameters gets escalating jitter. Every such step is written to the notes; an
//!   error is returned only when nothing works.
//! * **`coincident_noise`.** `false` (default for both paper models): scikit-learn's
//!   `WhiteKernel` semantics — noise only on the training diagonal; [`Prediction::var`] is
//!   the latent posterior variance and [`Prediction::var_with_noise`] adds sn2. `true`:
//!   GPML's `covNoise` semantics that the paper's planner inherited — sn2 is also added to
//!   the cross-covariance between a query and a training point that coincide (distance <
//!   machine epsilon) and to the prior variance at every query point, so `var` is GPML's
//!   `fs2` with the noise inside and `Prediction::sn2` is 0. GPML splits the planner's noise
//!   into covNoise and likGauss parts that the likelihood cannot tell apart; we attribute all
//!   of sn2 to covNoise (98% of it at the paper's start).
//! * **Speed.** Points on an axis-aligned lattice (grid cells, in metres or degrees) use
//!   per-axis exp tables for the SE kernel (a table per lattice offset for the Matern
//!   kernels, on exact lattices only), corrected to first order where the coordinates are
//!   off the lattice by rounding (equal to the direct formula to rounding); others the
//!   direct formula. One evaluation = Cholesky + triangular inverse + K^-1 (reused for both
//!   gradient traces); the factor from the optimiser's last evaluation is reused for
//!   prediction when it was the best; queries that coincide with training points need no
//!   triangular solve. All linear algebra is faer in sequential mode (parallelise across
//!   fits, not inside one).

mod axes;
mod fit;
mod kernel;
mod lml;
mod note;
mod optimize;
mod predict;
mod warp;

pub use fit::{DEFAULT_MAX_EVALS, DEFAULT_NOISE_FLOOR, FitReport, Gp, GpConfig, Tuning};
pub(crate) use kernel::sq_dist;
pub use kernel::{Hyper, Kernel};
pub use lml::log_marginal_likelihood;
pub use note::{FitNote, StopReason};
pub use predict::{FactorCache, Prediction};
pub use warp::Warp;

/// Points in metres on the paper grid's 10 m cells moved to the same cells' lon/lat
/// degrees (where the grid is a lattice only to rounding), for the fast paths' tests.
#[cfg(test)]
pub(crate) fn in_degrees(points_m: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let g = crate::Grid::paper();
    points_m
        .iter()
        .map(|p| {
            let cell = crate::Cell::new((p[0] / 10.0) as usize, (p[1] / 10.0) as usize);
            g.coords(cell, crate::CoordFrame::Deg)
        })
        .collect()
}
