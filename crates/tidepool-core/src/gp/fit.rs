//! Model configuration (the paper's two GPs), fitting, and the fit report.

use faer::Mat;
use serde::{Deserialize, Serialize};

use super::kernel::{Hyper, Kernel};
use super::lml::{GP_MATRIX, Workspace};
use super::note::FitNote;
use super::optimize::optimise;
use super::warp::Warp;
use crate::{Error, Result};

/// How hyperparameters are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Tuning {
    /// Use `GpConfig::init` as given.
    Fixed,
    /// Maximise the marginal likelihood from `init`, then from `restarts` fixed offsets
    /// of it; `max_evals` bounds the likelihood evaluations per start.
    Optimize {
        /// Likelihood evaluations allowed per start (GPML's `minimize(-N)`).
        max_evals: usize,
        /// Extra deterministic starts to check the optimum against.
        restarts: usize,
    },
}

/// Everything that defines a GP model before it sees data.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GpConfig {
    /// The correlation function (the paper's: SE).
    #[serde(default)]
    pub kernel: Kernel,
    /// What the GP models: the values (the paper's) or a warp of them.
    #[serde(default)]
    pub warp: Warp,
    /// Initial (or, with `Tuning::Fixed`, final) hyperparameters.
    pub init: Hyper,
    /// Fixed or maximum-likelihood hyperparameters.
    pub tuning: Tuning,
    /// GPML covNoise semantics at query points (see the module doc); `false` = scikit-learn.
    pub coincident_noise: bool,
    /// Lower bound on sn2 / sf2 while optimising, so noise cannot collapse on clean data.
    pub noise_floor: f64,
}

/// Default lower bound on sn2 / sf2: noise sd at least 0.1% of the signal sd.
pub const DEFAULT_NOISE_FLOOR: f64 = 1e-6;

/// Likelihood evaluations per start by default (GPML `minimize` with 500, as in the paper).
pub const DEFAULT_MAX_EVALS: usize = 500;

impl GpConfig {
    /// The paper's planner GP: ell 55 grid units (the paper's 55 m on its 10 m cells: 5.5
    /// cells on any grid), sf2 = e^1, sn2 = e^2 (covNoise) + e^-2 (likGauss).
    pub fn planner() -> Self {
        GpConfig {
            kernel: Kernel::Se,
            warp: Warp::None,
            init: Hyper {
                ell: 55.0,
                sf2: 1.0f64.exp(),
                sn2: 2.0f64.exp() + (-2.0f64).exp(),
            },
            tuning: Tuning::Optimize {
                max_evals: DEFAULT_MAX_EVALS,
                restarts: 0,
            },
            coincident_noise: false,
            noise_floor: DEFAULT_NOISE_FLOOR,
        }
    }

    /// The paper's evaluation GP: ell 55 grid units (5.5 cells), sf2 = e^3, sn2 = e^-2.
    pub fn evaluation() -> Self {
        GpConfig {
            kernel: Kernel::Se,
            warp: Warp::None,
            init: Hyper {
                ell: 55.0,
                sf2: 3.0f64.exp(),
                sn2: (-2.0f64).exp(),
            },
            // One start, as GPML's minimize: over 5 seeds of the robot study (240 final
            // fits), 2 extra starts raised the LML in 2 fits and tripled the cost.
            tuning: Tuning::Optimize {
                max_evals: DEFAULT_MAX_EVALS,
                restarts: 0,
            },
            coincident_noise: false,
            noise_floor: DEFAULT_NOISE_FLOOR,
        }
    }

    /// The same model with fixed hyperparameters `h` (no optimisation).
    pub fn fixed(h: Hyper) -> Self {
        GpConfig {
            init: h,
            tuning: Tuning::Fixed,
            ..GpConfig::evaluation()
        }
    }

    /// Checks every field; all validation of a configuration happens here.
    pub fn check(&self) -> Result<()> {
        self.init.check()?;
        self.warp.check()?;
        if !(self.noise_floor > 0.0 && self.noise_floor < 1.0) {
            return Err(Error::invalid(
                "noise_floor",
                format!("must lie in (0, 1), got {}", self.noise_floor),
            ));
        }
        if let Tuning::Optimize { max_evals, .. } = self.tuning
            && max_evals == 0
        {
            return Err(Error::invalid("max_evals", "must be at least 1"));
        }
        Ok(())
    }
}

/// What a fit did: final hyperparameters, likelihood, effort, and every fallback taken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Hyperparameters of the fitted model.
    pub hyper: Hyper,
    /// Log marginal likelihood at `hyper` (with `jitter`, if any, on the diagonal), of the
    /// warped targets under a warp (the warp's Jacobian, constant in `hyper`, left out).
    pub lml: f64,
    /// Likelihood evaluations spent by the optimiser (0 for `Tuning::Fixed`).
    pub evaluations: usize,
    /// Whether the optimiser ended at a stationary point (`true` for `Tuning::Fixed`).
    pub converged: bool,
    /// Extra variance added to the training diagonal of K to make it factorable.
    pub jitter: f64,
    /// Restarts run after the first start.
    pub restarts: usize,
    /// Visible record of fallbacks taken and noteworthy conditions, in order.
    pub notes: Vec<FitNote>,
}

/// A fitted GP: the Cholesky factor of R + r I and the weights for prediction.
#[derive(Debug, Clone)]
pub struct Gp {
    pub(crate) x: Vec<[f64; 2]>,
    pub(crate) y: Vec<f64>,
    /// r + jitter / sf2: the diagonal of R + r I beyond 1.
    pub(crate) ratio: f64,
    /// diag (R + r I)^-1, for the variance at training points.
    pub(crate) inv_diag: Vec<f64>,
    /// Lower Cholesky factor of R + (r + jitter / sf2) I.
    pub(crate) chol: Mat<f64>,
    /// (R + (r + jitter / sf2) I)^-1 y.
    pub(crate) alpha: Vec<f64>,
    pub(crate) kernel: Kernel,
    pub(crate) warp: Warp,
    pub(crate) coincident_noise: bool,
    pub(crate) report: FitReport,
}

/// Relative jitters tried on the diagonal of R + r I, in order.
const JITTERS: [f64; 5] = [0.0, 1e-10, 1e-8, 1e-6, 1e-4];

impl Gp {
    /// Fits the model to targets `y` at points `x` (hyperparameters as `cfg.tuning` says;
    /// the GP sees `cfg.warp` of the targets).
    pub fn fit(x: &[[f64; 2]], y: &[f64], cfg: &GpConfig) -> Result<Gp> {
        cfg.check()?;
        let y = &cfg.warp.forward(y)?;
        let mut ws = Workspace::new(x, y, cfg.kernel)?;
        let n = ws.n();
        let mut notes = Vec::new();
        let mut hyper = cfg.init;
        let (mut evaluations, mut converged, mut restarts) = (0, true, 0);
        // Set when the optimiser's last evaluation was its best point: its factor,
        // inverse and LML are still in the workspace.
        let mut ready: Option<(f64, f64)> = None;
        if let Tuning::Optimize {
            max_evals,
            restarts: want,
        } = cfg.tuning
        {
            if y.iter().all(|&v| v == 0.0) {
                notes.push(FitNote::AllTargetsZero);
            } else {
                let r0 = cfg.init.sn2 / cfg.init.sf2;
                match optimise(&mut ws, cfg.init.ell, r0, cfg.noise_floor, max_evals, want) {
                    Some(opt) => {
                        let r = opt.ratio();
                        hyper = Hyper {
                            ell: opt.ell(),
                            sf2: opt.best.sf2,
                            sn2: r * opt.best.sf2,
                        };
                        evaluations = opt.evaluations;
                        converged = opt.converged;
                        restarts = opt.restarts;
                        notes.extend(opt.notes);
                        if opt.factored_best {
                            ready = Some((-opt.best.f * n as f64, r));
                        }
                    }
                    None => {
                        converged = false;
                        notes.push(FitNote::OptimisationFailed);
                    }
                }
            }
        }
        let r = ready.map_or(hyper.sn2 / hyper.sf2, |(_, r)| r);
        let (lml, j) = match ready {
            Some((lml, _)) => (lml, 0.0),
            None => {
                let (mut used, mut pivot) = (None, None);
                for j in JITTERS {
                    match ws.factor(hyper.ell, r, j) {
                        Ok(()) => {
                            used = Some(j);
                            break;
                        }
                        Err(e) => {
                            notes.push(FitNote::factor_failed(&e, j));
                            if let Error::NotPositiveDefinite { pivot: p, .. } = e {
                                pivot = p;
                            }
                        }
                    }
                }
                let Some(j) = used else {
                    return Err(Error::NotPositiveDefinite {
                        matrix: GP_MATRIX,
                        size: n,
                        jitter_tried: JITTERS.to_vec(),
                        pivot,
                    });
                };
                let t = ws.terms();
                (t.full(n, hyper.ell, hyper.sf2, r + j).0, j)
            }
        };
        let jitter = j * hyper.sf2;
        if j > 0.0 {
            notes.push(FitNote::Jitter { jitter });
        }
        let alpha = (0..n).map(|i| ws.alpha[(i, 0)]).collect();
        let inv_diag = ws.inv_diag();
        Ok(Gp {
            ratio: r + j,
            inv_diag,
            y: ws.y,
            x: ws.x,
            chol: ws.chol,
            alpha,
            kernel: cfg.kernel,
            warp: cfg.warp,
            coincident_noise: cfg.coincident_noise,
            report: FitReport {
                hyper,
                lml,
                evaluations,
                converged,
                jitter,
                restarts,
                notes,
            },
        })
    }

    /// The report of the fit that made this model.
    pub fn report(&self) -> &FitReport {
        &self.report
    }

    /// The fitted hyperparameters.
    pub fn hyper(&self) -> Hyper {
        self.report.hyper
    }

    /// Number of training points.
    pub fn n_train(&self) -> usize {
        self.x.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::kernel::{se, sq_dist};
    use crate::rng::stream;
    use faer::linalg::cholesky::llt;
    use rand::Rng as _;
    use rand_distr::StandardNormal;

    /// A draw from a zero-mean GP with (ell, sf2, sn2) at `n` distinct random grid cells.
    fn gp_draw(n: usize, h: Hyper, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
        let mut rng = stream(seed, "gp-draw", 0);
        let mut cells: Vec<usize> = (0..861).collect();
        for i in 0..n {
            let j = rng.random_range(i..861);
            cells.swap(i, j);
        }
        let x: Vec<[f64; 2]> = cells[..n]
            .iter()
            .map(|&c| [(c % 41) as f64 * 10.0, (c / 41) as f64 * 10.0])
            .collect();
        let mut k = Mat::from_fn(n, n, |i, j| h.sf2 * se(sq_dist(x[i], x[j]), h.ell));
        for i in 0..n {
            k[(i, i)] += 1e-9 * h.sf2;
        }
        let mut buf = faer::dyn_stack::MemBuffer::new(
            llt::factor::cholesky_in_place_scratch::<f64>(n, faer::Par::Seq, Default::default()),
        );
        llt::factor::cholesky_in_place(
            k.as_mut(),
            Default::default(),
            faer::Par::Seq,
            faer::dyn_stack::MemStack::new(&mut buf),
            Default::default(),
        )
        .unwrap();
        let z: Vec<f64> = (0..n).map(|_| rng.sample(StandardNormal)).collect();
        let y = (0..n)
            .map(|i| {
                let f: f64 = (0..=i).map(|j| k[(i, j)] * z[j]).sum();
                let e: f64 = rng.sample(StandardNormal);
                f + h.sn2.sqrt() * e
            })
            .collect();
        (x, y)
    }

    #[test]
    fn fit_recovers_a_sensible_length_scale() {
        let truth = Hyper {
            ell: 40.0,
            sf2: 4.0,
            sn2: 0.04,
        };
        for seed in 1..=3 {
            let (x, y) = gp_draw(150, truth, seed);
            let cfg = GpConfig {
                tuning: Tuning::Optimize {
                    max_evals: DEFAULT_MAX_EVALS,
                    restarts: 2,
                },
                ..GpConfig::evaluation()
            };
            let gp = Gp::fit(&x, &y, &cfg).unwrap();
            let r = gp.report();
            assert!(r.converged, "{r:?}");
            assert!(
                r.hyper.ell > 28.0 && r.hyper.ell < 56.0,
                "seed {seed}: {r:?}"
            );
            assert!(
                r.hyper.sn2 > 0.01 && r.hyper.sn2 < 0.16,
                "seed {seed}: {r:?}"
            );
            assert_eq!(r.restarts, 2);
            // The fit is a stationary point: the full gradient per point is within the
            // optimiser's acceptance threshold (1e-4).
            let (lml, g) =
                super::super::log_marginal_likelihood(&x, &y, &r.hyper, Kernel::Se).unwrap();
            assert!((lml - r.lml).abs() < 1e-9 * lml.abs());
            assert!(g.iter().all(|v| v.abs() < 1e-4 * 150.0), "{g:?}");
        }
    }

    #[test]
    fn fits_reproduce_exactly() {
        let (x, y) = gp_draw(
            60,
            Hyper {
                ell: 30.0,
                sf2: 2.0,
                sn2: 0.1,
            },
            9,
        );
        let a = Gp::fit(&x, &y, &GpConfig::planner()).unwrap();
        let b = Gp::fit(&x, &y, &GpConfig::planner()).unwrap();
        assert_eq!(a.report(), b.report());
    }

    #[test]
    fn noise_free_data_stops_at_the_floor_with_a_note() {
        let x: Vec<[f64; 2]> = (0..60)
            .map(|i| [((i * 7) % 41) as f64 * 10.0, ((i * 11) % 21) as f64 * 10.0])
            .collect();
        let y: Vec<f64> = x
            .iter()
            .map(|p| (p[0] / 90.0).sin() + (p[1] / 70.0).cos())
            .collect();
        let gp = Gp::fit(&x, &y, &GpConfig::evaluation()).unwrap();
        let r = gp.report();
        let ratio = r.hyper.sn2 / r.hyper.sf2;
        assert!(
            (DEFAULT_NOISE_FLOOR..1.01 * DEFAULT_NOISE_FLOOR).contains(&ratio),
            "{r:?}"
        );
        assert!(
            r.notes.iter().any(
                |n| matches!(n, FitNote::NoiseFloor { floor, .. } if *floor == DEFAULT_NOISE_FLOOR)
            ),
            "{r:?}"
        );
    }

    #[test]
    fn near_singular_fixed_model_gets_visible_jitter() {
        // Two coincident points with different values and almost no noise.
        let x = [[0.0, 0.0], [0.0, 0.0], [10.0, 0.0]];
        let y = [1.0, 1.5, 2.0];
        let h = Hyper {
            ell: 1e4,
            sf2: 1.0,
            sn2: 1e-300,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let r = gp.report();
        assert!(r.jitter > 0.0, "{r:?}");
        assert!(
            r.notes
                .iter()
                .any(|n| matches!(n, FitNote::Jitter { jitter } if *jitter == r.jitter)),
            "{r:?}"
        );
        assert!(gp.predict(&[[5.0, 0.0]]).mean[0].is_finite());
    }

    #[test]
    fn a_log_warped_gp_is_the_gp_of_log_values_with_its_median_mapped_back() {
        let x: Vec<[f64; 2]> = (0..40)
            .map(|i| [((i * 7) % 41) as f64 * 10.0, ((i * 3) % 21) as f64 * 10.0])
            .collect();
        // A positive, peaky field: a narrow bloom on a flat background of 0.
        let y: Vec<f64> = x
            .iter()
            .map(|p| 18.0 * (-((p[0] - 200.0).powi(2) + (p[1] - 100.0).powi(2)) / 3000.0).exp())
            .collect();
        let c = 1.0;
        let warped = GpConfig {
            warp: Warp::Log { offset: c },
            ..GpConfig::evaluation()
        };
        let gw = Gp::fit(&x, &y, &warped).unwrap();
        let z: Vec<f64> = y.iter().map(|v| (v + c).ln()).collect();
        let gz = Gp::fit(&x, &z, &GpConfig::evaluation()).unwrap();
        assert_eq!(gw.report(), gz.report());
        let xq = [
            [205.0, 95.0],
            [0.0, 0.0],
            [400.0, 200.0],
            [x[3][0], x[3][1]],
        ];
        let (pw, pz) = (gw.predict(&xq), gz.predict(&xq));
        for j in 0..xq.len() {
            assert_eq!(pw.mean[j], pz.mean[j].exp() - c);
            assert_eq!(pw.var[j], pz.var[j]);
            // (predict takes a shortcut at the training point x[3]; predict_mean does not)
            assert!((gw.predict_mean(&xq)[j] - pw.mean[j]).abs() < 1e-12);
            let up = (pz.mean[j] + 2.0 * pz.var[j].sqrt()).exp() - c;
            assert!((pw.upper(2.0)[j] - up).abs() <= 1e-12 * up.abs().max(1.0));
        }
        let bad = Gp::fit(&x, &[-2.0; 40], &warped).unwrap_err().to_string();
        assert!(bad.contains("target 0"), "{bad}");
    }

    #[test]
    fn degenerate_targets_are_handled() {
        let x = [[0.0, 0.0], [10.0, 0.0]];
        let gp = Gp::fit(&x, &[0.0, 0.0], &GpConfig::planner()).unwrap();
        assert!(matches!(gp.report().notes[0], FitNote::AllTargetsZero));
        assert_eq!(gp.predict_mean(&[[5.0, 5.0]]), vec![0.0]);
        // One sample: still fits (the likelihood is flat in ell) and predicts.
        let gp = Gp::fit(&[[30.0, 40.0]], &[7.0], &GpConfig::planner()).unwrap();
        let p = gp.predict(&[[30.0, 40.0]]);
        assert!(p.mean[0].is_finite() && p.var[0].is_finite());
    }

    #[test]
    fn failed_factorisation_is_noted_with_its_data_and_jitter_rescues_it() {
        // A revisited cell with noise below the rounding of R's unit diagonal: the fit at
        // jitter 0 is not positive definite (pivot 2), the next rung (1e-10) works.
        let x = [[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]];
        let h = Hyper {
            ell: 30.0,
            sf2: 2.0,
            sn2: 1e-300,
        };
        let gp = Gp::fit(&x, &[1.0, 2.0, 1.5], &GpConfig::fixed(h)).unwrap();
        let r = gp.report();
        assert_eq!(r.jitter, 1e-10 * h.sf2);
        assert!(
            matches!(
                r.notes[..],
                [
                    FitNote::NotPositiveDefinite {
                        size: 3,
                        pivot: Some(2),
                        jitter: 0.0
                    },
                    FitNote::Jitter { jitter }
                ] if jitter == 2e-10
            ),
            "{:?}",
            r.notes
        );
        let text: Vec<String> = r.notes.iter().map(|n| n.to_string()).collect();
        assert_eq!(
            text,
            [
                "GP correlation matrix R + r I (3x3) is not positive definite: \
                 Cholesky pivot 2 not positive with relative jitter 0e0",
                "used jitter 2.000e-10 on the diagonal of K"
            ]
        );
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let cfg = GpConfig::planner();
        let x = [[0.0, 0.0], [10.0, 0.0]];
        assert!(Gp::fit(&[], &[], &cfg).is_err());
        assert!(Gp::fit(&x, &[1.0], &cfg).is_err());
        assert!(Gp::fit(&x, &[1.0, f64::NAN], &cfg).is_err());
        assert!(Gp::fit(&[[0.0, f64::NAN], [1.0, 1.0]], &[1.0, 2.0], &cfg).is_err());
        for h in [
            Hyper {
                ell: -1.0,
                ..cfg.init
            },
            Hyper {
                sf2: 0.0,
                ..cfg.init
            },
            Hyper {
                sn2: -0.1,
                ..cfg.init
            },
        ] {
            assert!(Gp::fit(&x, &[1.0, 2.0], &GpConfig { init: h, ..cfg }).is_err());
            assert!(Gp::fit(&x, &[1.0, 2.0], &GpConfig::fixed(h)).is_err());
        }
        let zero_evals = GpConfig {
            tuning: Tuning::Optimize {
                max_evals: 0,
                restarts: 0,
            },
            ..cfg
        };
        assert!(Gp::fit(&x, &[1.0, 2.0], &zero_evals).is_err());
        assert!(
            Gp::fit(
                &x,
                &[1.0, 2.0],
                &GpConfig {
                    noise_floor: 0.0,
                    ..cfg
                }
            )
            .is_err()
        );
    }

    /// One of the optimiser's far cases (see the file's `_about`): points and targets, and
    /// the evaluation GP's fit to them, which must have converged.
    fn far_fit(name: &str) -> (Vec<[f64; 2]>, Vec<f64>, FitReport) {
        #[derive(serde::Deserialize)]
        struct Case {
            x: Vec<[f64; 2]>,
            y: Vec<f64>,
        }
        let all: serde_json::Value =
            serde_json::from_str(include_str!("../../tests/data/optimiser_far_cases.json"))
                .unwrap();
        let Case { x, y } = serde_json::from_value(all[name].clone()).unwrap();
        let r = Gp::fit(&x, &y, &GpConfig::evaluation())
            .unwrap()
            .report()
            .clone();
        assert!(r.converged, "{r:?}");
        (x, y, r)
    }

    /// The profile LML (sf2 at its optimum) at (ell, r).
    fn profile_lml(x: &[[f64; 2]], y: &[f64], ell: f64, r: f64) -> f64 {
        let mut ws = Workspace::new(x, y, Kernel::Se).unwrap();
        ws.factor(ell, r, 0.0).unwrap();
        let t = ws.terms();
        t.profile(x.len(), ell, r).0
    }

    /// The best profile LML over the noise ratio at a fixed ell: golden-section search in
    /// ln r over [1e-6, 1e2] after a coarse scan, an independent 1-D maximisation.
    fn best_over_r(x: &[[f64; 2]], y: &[f64], ell: f64) -> (f64, f64) {
        let f = |u: f64| profile_lml(x, y, ell, u.exp());
        let grid: Vec<f64> = (0..=80).map(|k| -13.8 + k as f64 * 0.23).collect();
        let k = (0..grid.len())
            .max_by(|&a, &b| f(grid[a]).total_cmp(&f(grid[b])))
            .unwrap();
        let (mut a, mut b) = (grid[k.saturating_sub(1)], grid[(k + 1).min(80)]);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..80 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if f(c) > f(d) { b = d } else { a = c }
        }
        let u = 0.5 * (a + b);
        (f(u), u.exp())
    }

    #[test]
    fn a_likelihood_rising_without_end_in_ell_is_followed_to_its_asymptote() {
        let (x, y, r) = far_fit("rising_without_end");
        // Far beyond the data's 248 m: the asymptote is reached, not a Newton walk.
        assert!(r.hyper.ell > 1e5, "{r:?}");
        // The likelihood as ell -> infinity (ell = 1e9, the noise ratio maximised on its own)
        // is no more than the optimiser's tolerance (n * 1e-8) above the fit's.
        let (at_infinity, _) = best_over_r(&x, &y, 1e9);
        assert!(
            r.lml >= at_infinity - 20.0 * 1e-8,
            "fit {} against the asymptote {at_infinity}",
            r.lml
        );
        // Following the asymptote takes far fewer evaluations than the 37 of Newton steps.
        assert!(r.evaluations <= 25, "{r:?}");
    }

    #[test]
    fn an_optimum_beyond_ten_times_the_data_extent_is_not_jumped_over() {
        let (x, y, r) = far_fit("optimum_beyond_ten_extents");
        // A scan over ell (each with its best noise ratio) finds the interior optimum near
        // 7.6 km, above both the asymptote and the fit's neighbourhood's edges.
        let scan: Vec<(f64, f64)> = (0..=40)
            .map(|k| {
                let ell = 2000.0 * 1.1f64.powi(k);
                (ell, best_over_r(&x, &y, ell).0)
            })
            .collect();
        let (ell_best, lml_best) = scan
            .iter()
            .copied()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let (at_infinity, _) = best_over_r(&x, &y, 1e9);
        assert!(lml_best > at_infinity + 1e-5, "{lml_best} vs {at_infinity}");
        assert!(ell_best > 3000.0 && ell_best < 30_000.0, "{ell_best}");
        assert!(
            r.lml >= lml_best - 40.0 * 1e-8,
            "fit {r:?} against the scan's {lml_best}"
        );
        assert!(
            (r.hyper.ell / ell_best).ln().abs() < 0.3,
            "fit {} against the scan's {ell_best}",
            r.hyper.ell
        );
    }
}
