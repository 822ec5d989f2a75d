//! Maximum-likelihood hyperparameters: L-BFGS (argmin, More-Thuente line search) on the
//! profile likelihood in two variables, with deterministic restarts and visible fallbacks.
//!
//! Variables: p = (ln ell, u) with sn2 / sf2 = r = floor + e^u; sf2 takes its closed-form
//! optimum y^T (R + r I)^-1 y / n, so the optimum is that of the full three-parameter
//! likelihood. The floor keeps the noise ratio above `floor` on noise-free data without a
//! box: the map u -> r is smooth and unbounded, and L-BFGS just sees a flat direction.

use std::cell::RefCell;
use std::f64::consts::LN_10;

use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, State, TerminationReason,
};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

use super::lml::Workspace;

/// Stop when the gradient of -LML / n (w.r.t. the log variables) is below this norm.
const TOL_GRAD: f64 = 3e-5;
/// Stop when -LML / n changes by less than this between iterations.
const TOL_COST: f64 = 1e-10;
/// A stop for another reason (line search failure) counts as converged below this norm.
const TOL_ACCEPT: f64 = 1e-4;
/// How far the log length scale may move from its start before we call the run diverged.
const MAX_LOG_MOVE: f64 = 30.0;
/// L-BFGS memory.
const MEMORY: usize = 7;
/// Fresh L-BFGS runs from the best point after an early stop, per start.
const RESUMES: usize = 2;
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
    /// Profiled signal variance there.
    pub sf2: f64,
}

impl Point {
    fn gnorm(&self) -> f64 {
        self.g[0].hypot(self.g[1])
    }
}

/// The objective and its bookkeeping, kept outside argmin so that nothing is lost when
/// argmin stops with an error.
struct Evaluator<'w> {
    ws: &'w mut Workspace,
    floor: f64,
    ln_ell0: f64,
    evals: usize,
    budget: usize,
    cache: Option<Point>,
    /// Whether the workspace holds the factorisation at `cache` (not a failed later try).
    valid: bool,
    best: Option<Point>,
}

impl Evaluator<'_> {
    fn remember(&mut self, pt: Point) {
        if self.best.is_none_or(|b| pt.f < b.f) {
            self.best = Some(pt);
        }
    }

    fn eval(&mut self, p: &[f64]) -> Result<Point, ArgminError> {
        let p = [p[0], p[1]];
        if let Some(c) = self.cache
            && c.p == p
        {
            self.remember(c);
            return Ok(c);
        }
        if !(p[0].is_finite() && p[1].is_finite())
            || (p[0] - self.ln_ell0).abs() > MAX_LOG_MOVE
            || p[1].abs() > 2.0 * MAX_LOG_MOVE
        {
            return Err(ArgminError::msg(format!("step left the sane range: {p:?}")));
        }
        if self.evals >= self.budget {
            return Err(ArgminError::msg("evaluation budget exhausted"));
        }
        self.evals += 1;
        self.valid = false;
        let n = self.ws.n();
        let ell = p[0].exp();
        let eu = p[1].exp();
        let r = self.floor + eu;
        self.ws
            .factor(ell, r, 0.0)
            .map_err(|e| ArgminError::msg(e.to_string()))?;
        let t = self.ws.terms();
        if !(t.q > 0.0 && t.q.is_finite()) {
            return Err(ArgminError::msg(format!("y^T K^-1 y = {}", t.q)));
        }
        let (lml, g) = t.profile(n, ell, r);
        let nf = n as f64;
        let pt = Point {
            p,
            f: -lml / nf,
            g: [-g[0] / nf, -g[1] * (eu / r) / nf],
            sf2: t.sf2_hat(n),
        };
        if !(pt.f.is_finite() && pt.g[0].is_finite() && pt.g[1].is_finite()) {
            return Err(ArgminError::msg("non-finite likelihood"));
        }
        self.cache = Some(pt);
        self.valid = true;
        self.remember(pt);
        Ok(pt)
    }
}

/// The argmin problem: a thin handle on the evaluator.
struct Problem<'a, 'w> {
    ev: &'a RefCell<Evaluator<'w>>,
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, ArgminError> {
        Ok(self.ev.borrow_mut().eval(p)?.f)
    }
}

impl Gradient for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        Ok(self.ev.borrow_mut().eval(p)?.g.to_vec())
    }
}

/// What the optimiser found, with the record of what it had to do.
#[derive(Debug, Clone)]
pub(crate) struct Optimum {
    /// Best point over all starts.
    pub best: Point,
    /// The noise floor used (sn2 / sf2 = floor + e^u).
    pub floor: f64,
    /// Objective evaluations over all starts.
    pub evaluations: usize,
    /// Whether the best start ended at a stationary point.
    pub converged: bool,
    /// Restarts actually run.
    pub restarts: usize,
    /// Fallbacks and observations, in order.
    pub notes: Vec<String>,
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

/// One local L-BFGS run from `start`, resumed from its best point after an early stop.
/// Returns the best point (if any evaluation succeeded) and whether it is stationary.
fn local(
    ev: &RefCell<Evaluator<'_>>,
    start: [f64; 2],
    label: &str,
    notes: &mut Vec<String>,
) -> (Option<Point>, bool) {
    ev.borrow_mut().best = None;
    let mut from = start;
    let mut attempt = 0;
    loop {
        let reason = run_lbfgs(ev, from);
        let e = ev.borrow();
        let Some(best) = e.best else {
            notes.push(format!("{label}: no successful evaluation ({reason})"));
            return (None, false);
        };
        if best.gnorm() <= TOL_ACCEPT {
            if reason != "converged" {
                notes.push(format!(
                    "{label}: L-BFGS stopped ({reason}); accepted, gradient norm {:.2e}",
                    best.gnorm()
                ));
            }
            return (Some(best), true);
        }
        if e.evals >= e.budget || attempt == RESUMES {
            notes.push(format!(
                "{label}: not converged ({reason}); gradient norm {:.2e} after {} evaluations",
                best.gnorm(),
                e.evals
            ));
            return (Some(best), false);
        }
        notes.push(format!(
            "{label}: L-BFGS stopped ({reason}) with gradient norm {:.2e}; resumed from its best point",
            best.gnorm()
        ));
        from = best.p;
        attempt += 1;
    }
}

/// Runs argmin's L-BFGS once and describes why it stopped.
fn run_lbfgs(ev: &RefCell<Evaluator<'_>>, from: [f64; 2]) -> String {
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), MEMORY)
        .with_tolerance_grad(TOL_GRAD)
        .and_then(|s| s.with_tolerance_cost(TOL_COST));
    let solver = match solver {
        Ok(s) => s,
        Err(e) => return format!("solver setup failed: {e}"),
    };
    let budget = ev.borrow().budget as u64;
    let res = Executor::new(Problem { ev }, solver)
        .configure(|s| s.param(from.to_vec()).max_iters(budget))
        .timer(false)
        .run();
    match res {
        Ok(r) => match r.state.get_termination_reason() {
            Some(TerminationReason::SolverConverged) => "converged".to_string(),
            Some(other) => other.text().to_string(),
            None => "no termination reason".to_string(),
        },
        Err(e) => e.to_string(),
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
        notes.push(format!(
            "initial noise ratio {r0:.3e} at or below the floor {floor:.1e}; started at twice the floor"
        ));
        floor.ln()
    };
    let base = [ell0.ln(), u0];
    let ev = RefCell::new(Evaluator {
        ws,
        floor,
        ln_ell0: base[0],
        evals: 0,
        budget: max_evals,
        cache: None,
        valid: false,
        best: None,
    });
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
        ev.borrow_mut().evals = 0;
        let label = if k == 0 {
            "start".to_string()
        } else {
            format!("restart {k}")
        };
        let (pt, conv) = local(&ev, start, &label, &mut notes);
        total += ev.borrow().evals;
        if let Some(pt) = pt {
            match best {
                Some((b, _)) if pt.f >= b.f => {}
                Some((b, _)) => {
                    // Only a real improvement is news; ties at the stopping tolerance are not.
                    if b.f - pt.f > 1e-6 * b.f.abs().max(1.0) {
                        let n = ev.borrow().ws.n() as f64;
                        notes.push(format!(
                            "{label} improved the LML from {:.6} to {:.6}",
                            -b.f * n,
                            -pt.f * n
                        ));
                    }
                    best = Some((pt, conv));
                }
                None => best = Some((pt, conv)),
            }
        }
    }
    let (best, converged) = best?;
    let factored_best = {
        let e = ev.borrow();
        e.valid && e.cache.is_some_and(|c| c.p == best.p)
    };
    if best.p[1].exp() < 1e-3 * floor {
        notes.push(format!(
            "noise floor active: sn2/sf2 = {:.3e} (floor {floor:.1e})",
            floor + best.p[1].exp()
        ));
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
