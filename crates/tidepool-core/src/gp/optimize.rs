//! Maximum-likelihood hyperparameters: Newton's method with the analytic Hessian on the
//! profile likelihood in two variables, a backtracking (Armijo) line search, deterministic
//! restarts and visible fallbacks.
//!
//! Variables: p = (ln ell, u) with sn2 / sf2 = r = floor + e^u; sf2 takes its closed-form
//! optimum y^T (R + r I)^-1 y / n, so the optimum is that of the full three-parameter
//! likelihood. The floor keeps the noise ratio above `floor` on noise-free data without a
//! box: the map u -> r is smooth and unbounded.
//!
//! Why Newton: the problem has two variables, so the Hessian is a 2 x 2 matrix whose one
//! costly term, tr(C^-1 C_1 C^-1 C_1), is one n^3 product on top of the gradient's inverse
//! (which it reuses). The exact Hessian is computed at the start (where the curvature is
//! least like any model of it), where the BFGS update of the previous one would not stay
//! positive definite, after a step the line search had to cut back (the model was poor),
//! and once when the gradient first falls below [`NEAR_GRAD`], so that the last steps are
//! Newton's; elsewhere the BFGS update costs nothing. A rejected trial step is followed by the
//! minimiser of the quadratic through what is known along the line, not a plain halving.
//! Where the model is not positive definite (far from an optimum, or along the flat
//! direction at the noise floor) the step uses it shifted to positive definite, and every
//! step is capped in length, so the line search starts from a sane point; no step is rescued
//! after the fact.
//!
//! A length scale far beyond the data (see [`far_step`]) is where the likelihood can rise
//! without end (a field that looks constant or linear at this extent): there the likelihood
//! has a known asymptote in ell, and the step follows it instead of taking Newton steps of
//! 1/2 in ln ell towards infinity.
//!
//! Each rule is there because it saves likelihood evaluations (each one a Cholesky and an
//! inverse, the fit's whole cost) without lowering the likelihood reached: the fit is most
//! of a study's time, and it runs before every waypoint and at every checkpoint. The counts
//! per fit, against the rules before and against L-BFGS, are measured in
//! docs/results/issue9-performance.md.

use std::f64::consts::LN_10;

use super::lml::{Terms, Workspace};
use super::note::{FitNote, StopReason};

/// Stop when the gradient of -LML / n (w.r.t. the log variables) is below this norm.
const TOL_GRAD: f64 = 3e-5;
/// ... and the decrease the Newton model still predicts, g^T H^-1 g / 2, is below this, or the
/// noise ratio is within twice its floor: along a flat direction (noise-free data, the noise
/// ratio running down towards the floor) a small gradient can still hide a likelihood gain
/// of up to n * TOL_GRAD, while on the floor the floor sets the noise anyway.
const TOL_DECREMENT: f64 = 1e-8;
/// Stop when -LML / n changes by less than this in a step.
const TOL_COST: f64 = 1e-10;
/// A stop for another reason (no decrease found) counts as converged below this norm.
const TOL_ACCEPT: f64 = 1e-4;
/// How far the log length scale may move from its start before a point is refused.
const MAX_LOG_MOVE: f64 = 30.0;
/// Longest Newton step, in log units (e^2.5 ~ a factor 12 in the length scale or ratio).
const MAX_STEP: f64 = 2.5;
/// The length scale counts as far beyond the data above this many times the points' largest
/// distance: (d / ell)^2 <= 1e-2 for every pair, so R is 1 - D / (2 ell^2) to 1%.
const FAR: f64 = 10.0;
/// Sufficient-decrease constant of the Armijo condition.
const ARMIJO: f64 = 1e-4;
/// The line search gives up below this fraction of the step (2^-30, thirty halvings).
const MIN_STEP_FRACTION: f64 = 9.313_225_746_154_785e-10;
/// Below this gradient norm the next Hessian is the exact one, once per start.
const NEAR_GRAD: f64 = 3e-2;
/// Fixed restart offsets in (ln ell, u); restart k uses offset k mod len, scaled by
/// 1 + k / len, so restarts never come from entropy.
/// The offsets: length scale x3 or /3 (ln 3), noise ratio x10 or /10 (ln 10).
const OFFSETS: [[f64; 2]; 6] = [
    [LN_3, 0.0],
    [-LN_3, 0.0],
    [0.0, LN_10],
    [0.0, -LN_10],
    [LN_3, LN_10],
    [-LN_3, -LN_10],
];
const LN_3: f64 = 1.098_612_288_668_109_8;

/// One evaluated point of the objective f = -LML_profile / n.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Point {
    /// (ln ell, u).
    pub p: [f64; 2],
    /// Objective value.
    pub f: f64,
    /// Gradient w.r.t. p.
    pub g: [f64; 2],
    /// Hessian w.r.t. p.
    pub h: [[f64; 2]; 2],
    /// Whether `h` is the exact Hessian (else a model of it).
    pub exact: bool,
    /// Profiled signal variance there.
    pub sf2: f64,
}

impl Point {
    fn gnorm(&self) -> f64 {
        self.g[0].hypot(self.g[1])
    }
}

/// Why an evaluation of the objective failed; a start's notes say it.
#[derive(Debug, thiserror::Error)]
enum EvalError {
    /// The point is outside the range the optimiser trusts.
    #[error("step left the sane range: {0:?}")]
    OutOfRange([f64; 2]),
    /// The start's evaluations are spent.
    #[error("evaluation budget exhausted")]
    Budget,
    /// The factorisation failed.
    #[error(transparent)]
    Factor(crate::Error),
    /// y^T K^-1 y is not a positive finite number.
    #[error("y^T K^-1 y = {0}")]
    Quadratic(f64),
    /// The likelihood is not finite.
    #[error("non-finite likelihood")]
    Likelihood,
    /// The gradient is not finite.
    #[error("non-finite gradient")]
    Gradient,
    /// The exact Hessian was asked for at a point the workspace does not hold.
    #[error("the Hessian asked for away from the factored point")]
    HessianAway,
    /// The Hessian is not finite.
    #[error("non-finite Hessian")]
    Hessian,
}

/// The objective over the workspace, counting factorisations (each one LML evaluation).
struct Evaluator<'w> {
    ws: &'w mut Workspace,
    floor: f64,
    ln_ell0: f64,
    evals: usize,
    budget: usize,
    /// Where the workspace's factorisation is.
    at: Option<[f64; 2]>,
    /// The likelihood's sums at `at`, once its inverse (the gradient's and Hessian's terms)
    /// was computed there.
    terms: Option<Terms>,
    /// ln ell beyond which the length scale is far beyond the data (see [`far_step`]).
    far_ln_ell: f64,
}

impl Evaluator<'_> {
    /// Factorises at `p` (unless the workspace already holds it); f there.
    fn value(&mut self, p: [f64; 2]) -> Result<f64, EvalError> {
        if !(p[0].is_finite() && p[1].is_finite())
            || (p[0] - self.ln_ell0).abs() > MAX_LOG_MOVE
            || p[1].abs() > 2.0 * MAX_LOG_MOVE
        {
            return Err(EvalError::OutOfRange(p));
        }
        if self.at != Some(p) {
            if self.evals >= self.budget {
                return Err(EvalError::Budget);
            }
            self.evals += 1;
            self.at = None;
            self.terms = None;
            let r = self.floor + p[1].exp();
            self.ws
                .factor(p[0].exp(), r, 0.0)
                .map_err(EvalError::Factor)?;
            self.at = Some(p);
        }
        let (logdet, q) = self.ws.value_terms();
        if !(q > 0.0 && q.is_finite()) {
            return Err(EvalError::Quadratic(q));
        }
        let n = self.ws.n();
        let f = -Terms::profile_value(n, logdet, q) / n as f64;
        if !f.is_finite() {
            return Err(EvalError::Likelihood);
        }
        Ok(f)
    }

    /// f and its gradient at `p`, with the exact Hessian when `hessian` (else `model`).
    fn point(
        &mut self,
        p: [f64; 2],
        hessian: bool,
        model: [[f64; 2]; 2],
    ) -> Result<Point, EvalError> {
        let f = self.value(p)?;
        let n = self.ws.n();
        let (ell, eu) = (p[0].exp(), p[1].exp());
        let r = self.floor + eu;
        let t = self.ws.terms();
        self.terms = Some(t);
        let (_, g) = t.profile(n, ell, r);
        let nf = n as f64;
        let mut pt = Point {
            p,
            f,
            g: [-g[0] / nf, -g[1] * (eu / r) / nf],
            h: model,
            exact: false,
            sf2: t.sf2_hat(n),
        };
        if !pt.g.iter().all(|v| v.is_finite()) {
            return Err(EvalError::Gradient);
        }
        if hessian {
            pt.h = self.hessian(&pt)?;
            pt.exact = true;
        }
        Ok(pt)
    }

    /// The exact Hessian at `pt`, the point the workspace was last factored and inverted at
    /// (reusing that inverse: one n^3 product).
    fn hessian(&mut self, pt: &Point) -> Result<[[f64; 2]; 2], EvalError> {
        let t = match (self.at, self.terms) {
            (Some(q), Some(t)) if q == pt.p => t,
            _ => return Err(EvalError::HessianAway),
        };
        let h = self.ws.profile_hessian(&t, pt.p[0].exp(), pt.p[1].exp());
        if !h.iter().flatten().all(|v| v.is_finite()) {
            return Err(EvalError::Hessian);
        }
        Ok(h)
    }
}

/// The Newton step -H^-1 g, with H shifted to positive definite where it is not, capped at
/// [`MAX_STEP`]; always a descent direction.
fn newton_step(g: [f64; 2], h: [[f64; 2]; 2]) -> [f64; 2] {
    let (a, b, d) = (h[0][0], h[0][1], h[1][1]);
    let mid = 0.5 * (a + d);
    let rad = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let (lo, hi) = (mid - rad, mid + rad);
    // Keep the smallest eigenvalue at least 1e-6 of the largest (or of 1e-8 absolutely).
    let least = (1e-6 * hi.abs()).max(1e-8);
    let shift = if lo < least { least - lo } else { 0.0 };
    let (a, d) = (a + shift, d + shift);
    let det = a * d - b * b;
    let mut s = [-(d * g[0] - b * g[1]) / det, -(a * g[1] - b * g[0]) / det];
    let len = s[0].hypot(s[1]);
    if !(len.is_finite()) || len == 0.0 {
        // Degenerate: a plain gradient step.
        let gl = g[0].hypot(g[1]).max(f64::MIN_POSITIVE);
        return [
            -g[0] / gl * MAX_STEP.min(1.0),
            -g[1] / gl * MAX_STEP.min(1.0),
        ];
    }
    if len > MAX_STEP {
        s = [s[0] * MAX_STEP / len, s[1] * MAX_STEP / len];
    }
    s
}

/// A step where the length scale is far beyond the data (see [`FAR`]) and the likelihood
/// still rises with it; with whether the point counts as converged.
///
/// There f = f_inf + f_1 e^{-2 ln ell} + O(e^{-4 ln ell}) (R = 1 - D / (2 ell^2) + ...), so
/// the gain still possible along ln ell, all the way to ell = infinity, is -g_ell / 2, and a
/// Newton step in ln ell is only 1/2 (the curvature is -2 g_ell) however far the optimum.
/// The step moves ln ell far enough to bring that gain below [`TOL_DECREMENT`] (at most
/// [`MAX_STEP`]) and takes the Newton step in u alone.
fn far_step(cur: &Point, floor: f64) -> ([f64; 2], bool) {
    let gain = -0.5 * cur.g[0];
    let (gu, huu) = (cur.g[1], cur.h[1][1]);
    let s_u = if huu > 0.0 {
        (-gu / huu).clamp(-MAX_STEP, MAX_STEP)
    } else {
        -gu.signum() * MAX_STEP.min(1.0)
    };
    let settled_u = gu.abs() <= TOL_GRAD
        && ((huu > 0.0 && 0.5 * gu * gu / huu <= TOL_DECREMENT) || cur.p[1].exp() < floor);
    let done = gain <= TOL_DECREMENT && settled_u;
    let s_p = if gain > TOL_DECREMENT {
        (0.5 * (gain / TOL_DECREMENT).ln() + 0.5).min(MAX_STEP)
    } else {
        0.0
    };
    let s = [s_p, s_u];
    if cur.g[0] * s[0] + cur.g[1] * s[1] < 0.0 {
        (s, done)
    } else {
        (newton_step(cur.g, cur.h), done)
    }
}

/// The BFGS update of the model Hessian `h` for a step `s` and gradient change `y`; `None`
/// when the curvature s^T y is not safely positive (the update would lose definiteness).
fn bfgs(h: [[f64; 2]; 2], s: [f64; 2], y: [f64; 2]) -> Option<[[f64; 2]; 2]> {
    let sy = s[0] * y[0] + s[1] * y[1];
    let hs = [
        h[0][0] * s[0] + h[0][1] * s[1],
        h[1][0] * s[0] + h[1][1] * s[1],
    ];
    let shs = s[0] * hs[0] + s[1] * hs[1];
    let scale = s[0].hypot(s[1]) * y[0].hypot(y[1]);
    if !(sy > 1e-10 * scale && shs > 0.0) {
        return None;
    }
    let mut out = h;
    for i in 0..2 {
        for j in 0..2 {
            out[i][j] += y[i] * y[j] / sy - hs[i] * hs[j] / shs;
        }
    }
    Some(out)
}

/// What the optimiser found, with the record of what it had to do.
#[derive(Debug, Clone)]
pub(crate) struct Optimum {
    /// Best point over all starts.
    pub best: Point,
    /// The noise floor used (sn2 / sf2 = floor + e^u).
    pub floor: f64,
    /// Objective evaluations (factorisations) over all starts.
    pub evaluations: usize,
    /// Whether the best start ended at a stationary point.
    pub converged: bool,
    /// Restarts actually run.
    pub restarts: usize,
    /// Fallbacks and observations, in order.
    pub notes: Vec<FitNote>,
    /// Whether the workspace still holds the factorisation and inverse at `best`.
    pub factored_best: bool,
}

impl Optimum {
    /// Length scale at the optimum.
    pub fn ell(&self) -> f64 {
        self.best.p[0].exp()
    }

    /// Noise ratio sn2 / sf2 at the optimum.
    pub fn ratio(&self) -> f64 {
        self.floor + self.best.p[1].exp()
    }
}

/// One local Newton run from `from`, start number `start` (0: the first): the last point
/// reached (if any evaluation succeeded) and whether it is stationary.
fn local(
    ev: &mut Evaluator<'_>,
    from: [f64; 2],
    start: usize,
    notes: &mut Vec<FitNote>,
) -> (Option<Point>, bool) {
    let mut cur = match ev.point(from, true, [[0.0; 2]; 2]) {
        Ok(pt) => pt,
        Err(e) => {
            notes.push(FitNote::StartFailed {
                start,
                error: e.to_string(),
            });
            return (None, false);
        }
    };
    // Whether the exact Hessian was taken once the gradient fell below NEAR_GRAD.
    let mut near_taken = false;
    loop {
        // Far beyond the data (and still rising), check the asymptote with the exact Hessian.
        let mut far = cur.p[0] > ev.far_ln_ell && cur.g[0] < 0.0;
        if far && !cur.exact {
            match ev.hessian(&cur) {
                Ok(h) => {
                    cur.h = h;
                    cur.exact = true;
                }
                Err(_) => far = false,
            }
        }
        // The asymptote holds where the curvature along ln ell is that of f_1 e^{-2 ln ell}:
        // -2 g_ell, to within the 10% that the next term (of relative size 4%) can make.
        far = far && (1.8..=2.2).contains(&(cur.h[0][0] / -cur.g[0]));
        let (s, far_done) = if far {
            far_step(&cur, ev.floor)
        } else {
            (newton_step(cur.g, cur.h), false)
        };
        let slope = cur.g[0] * s[0] + cur.g[1] * s[1];
        let done = if far {
            far_done
        } else {
            cur.gnorm() <= TOL_GRAD && (-0.5 * slope <= TOL_DECREMENT || cur.p[1].exp() < ev.floor)
        };
        if done {
            return (Some(cur), true);
        }
        let mut t = 1.0;
        let mut backtracked = false;
        let next = loop {
            let p = [cur.p[0] + t * s[0], cur.p[1] + t * s[1]];
            let next_t = match ev.value(p) {
                Ok(f) if f <= cur.f + ARMIJO * t * slope => break Ok((p, f)),
                Ok(f) => {
                    // The minimiser of the quadratic through f(0), f'(0) and f(t), kept
                    // within [t / 10, t / 2].
                    let curv = f - cur.f - slope * t;
                    let tq = if curv > 0.0 {
                        -slope * t * t / (2.0 * curv)
                    } else {
                        0.5 * t
                    };
                    tq.clamp(0.1 * t, 0.5 * t)
                }
                Err(EvalError::Budget) => break Err(StopReason::Budget),
                Err(_) => 0.5 * t, // outside the sane range or not factorisable: shorter step
            };
            backtracked = true;
            t = next_t;
            if t < MIN_STEP_FRACTION {
                break Err(StopReason::NoDecrease);
            }
        };
        let (p, f) = match next {
            Ok(pf) => pf,
            Err(reason) => {
                let ok = cur.gnorm() <= TOL_ACCEPT;
                notes.push(if ok {
                    FitNote::Stopped {
                        start,
                        reason,
                        gradient_norm: cur.gnorm(),
                    }
                } else {
                    FitNote::NotConverged {
                        start,
                        reason,
                        gradient_norm: cur.gnorm(),
                        evaluations: ev.evals,
                    }
                });
                return (Some(cur), ok);
            }
        };
        let decrease = cur.f - f;
        // The next model Hessian: a BFGS update of this one from the gradient change, which
        // costs nothing. The exact Hessian (one n^3 product) where the update would not stay
        // positive definite, where the model's step had to be cut back (the model was poor),
        // and once when the gradient first falls below NEAR_GRAD, so that the last steps are
        // Newton's and converge quadratically.
        let next = match ev.point(p, false, cur.h) {
            Ok(pt) => {
                let near = !near_taken && pt.gnorm() < NEAR_GRAD;
                near_taken |= near;
                let update = if backtracked || near {
                    None
                } else {
                    let s = [pt.p[0] - cur.p[0], pt.p[1] - cur.p[1]];
                    let y = [pt.g[0] - cur.g[0], pt.g[1] - cur.g[1]];
                    bfgs(cur.h, s, y)
                };
                match update {
                    Some(h) => Ok(Point { h, ..pt }),
                    None => ev.hessian(&pt).map(|h| Point {
                        h,
                        exact: true,
                        ..pt
                    }),
                }
            }
            Err(e) => Err(e),
        };
        match next {
            Ok(pt) => cur = pt,
            Err(e) => {
                notes.push(FitNote::GradientFailed {
                    start,
                    error: e.to_string(),
                });
                return (Some(cur), cur.gnorm() <= TOL_ACCEPT);
            }
        }
        if decrease < TOL_COST && cur.gnorm() <= TOL_ACCEPT {
            return (Some(cur), true);
        }
    }
}

/// Maximises the profile likelihood from `(ell0, r0)` and from `restarts` fixed offsets of it.
/// `None` only when no evaluation succeeded from any start.
pub(crate) fn optimise(
    ws: &mut Workspace,
    ell0: f64,
    r0: f64,
    floor: f64,
    max_evals: usize,
    restarts: usize,
) -> Option<Optimum> {
    let mut notes = Vec::new();
    let u0 = if r0 > 2.0 * floor {
        (r0 - floor).ln()
    } else {
        notes.push(FitNote::InitialRatioAtFloor { ratio: r0, floor });
        floor.ln()
    };
    let base = [ell0.ln(), u0];
    let far_ln_ell = (FAR * ws.max_sq_dist().sqrt()).ln();
    let mut ev = Evaluator {
        ws,
        floor,
        ln_ell0: base[0],
        evals: 0,
        budget: max_evals,
        at: None,
        terms: None,
        far_ln_ell,
    };
    let mut total = 0usize;
    let mut best: Option<(Point, bool)> = None;
    for k in 0..=restarts {
        let start = if k == 0 {
            base
        } else {
            let o = OFFSETS[(k - 1) % OFFSETS.len()];
            let s = 1.0 + ((k - 1) / OFFSETS.len()) as f64;
            [base[0] + s * o[0], base[1] + s * o[1]]
        };
        ev.evals = 0;
        let (pt, conv) = local(&mut ev, start, k, &mut notes);
        total += ev.evals;
        if let Some(pt) = pt {
            match best {
                Some((b, _)) if pt.f >= b.f => {}
                Some((b, _)) => {
                    // Only a real improvement is news; ties at the stopping tolerance are not.
                    if b.f - pt.f > 1e-6 * b.f.abs().max(1.0) {
                        let n = ev.ws.n() as f64;
                        notes.push(FitNote::Improved {
                            start: k,
                            from: -b.f * n,
                            to: -pt.f * n,
                        });
                    }
                    best = Some((pt, conv));
                }
                None => best = Some((pt, conv)),
            }
        }
    }
    let (best, converged) = best?;
    let factored_best = ev.at == Some(best.p) && ev.terms.is_some();
    // Within twice the floor, the floor and not the data sets the noise: say so.
    if best.p[1].exp() < floor {
        notes.push(FitNote::NoiseFloor {
            ratio: floor + best.p[1].exp(),
            floor,
        });
    }
    Some(Optimum {
        best,
        floor,
        evaluations: total,
        converged,
        restarts,
        notes,
        factored_best,
    })
}
