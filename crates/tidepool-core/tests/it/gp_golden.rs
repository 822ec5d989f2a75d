//! The GP against scikit-learn (golden JSON from scripts/golden_gp.py): likelihood,
//! gradient and predictions at fixed hyperparameters to 1e-9 relative, and a fitted
//! likelihood no lower than scikit-learn's L-BFGS-B from the same start; for the SE kernel
//! (`RBF`) and the Matern 3/2 and 5/2 kernels (`Matern(nu=1.5)`, `Matern(nu=2.5)`), each on
//! the lattice path (metres) and the direct path (degrees); and a GP on ln(y + 1) against
//! scikit-learn's `TransformedTargetRegressor` around the same GP (mean mapped back, the
//! median; std and likelihood of the warped targets).

use serde_json::Value;
use tidepool_core::gp::{
    FitNote, Gp, GpConfig, Hyper, Kernel, Tuning, Warp, log_marginal_likelihood,
};

const CASES: [&str; 13] = [
    "n5",
    "n20",
    "n80",
    "n190",
    "n80_deg",
    "n80_clean",
    "n20_matern32",
    "n190_matern32",
    "n80_deg_matern32",
    "n20_matern52",
    "n190_matern52",
    "n80_deg_matern52",
    "n80_warp_log",
];
const REL: f64 = 1e-9;

fn load(name: &str) -> Value {
    let path = format!("{}/tests/data/gp_{name}.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn points(v: &Value) -> Vec<[f64; 2]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_f64().unwrap())
        .collect()
}

fn hyper(v: &Value) -> Hyper {
    Hyper {
        ell: v["ell"].as_f64().unwrap(),
        sf2: v["sf2"].as_f64().unwrap(),
        sn2: v["sn2"].as_f64().unwrap(),
    }
}

/// The case's kernel (SE unless it names one).
fn kernel(case: &Value) -> Kernel {
    match case["kernel"].as_str() {
        None => Kernel::Se,
        Some("matern32") => Kernel::Matern32,
        Some("matern52") => Kernel::Matern52,
        Some(other) => panic!("unknown kernel {other}"),
    }
}

/// The case's warp (none unless it names one).
fn warp(case: &Value) -> Warp {
    match case.get("warp") {
        None => Warp::None,
        Some(w) => serde_json::from_value(w.clone()).unwrap(),
    }
}

/// Relative difference, with `scale` guarding quantities that are near zero by nature.
fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / b.abs().max(scale)
}

#[test]
fn fixed_hyperparameters_match_sklearn() {
    for name in CASES {
        let case = load(name);
        let x = points(&case["x"]);
        let y = floats(&case["y"]);
        let xq = points(&case["xq"]);
        let (kernel, warp) = (kernel(&case), warp(&case));
        for start in ["evaluation", "planner"] {
            let blk = &case["fixed"][start];
            let h = hyper(&blk["hyper"]);
            let z = warp.forward(&y).unwrap();
            let (lml, g) = log_marginal_likelihood(&x, &z, &h, kernel).unwrap();
            let want = blk["lml"].as_f64().unwrap();
            assert!(
                rel(lml, want, 0.0) < REL,
                "{name}/{start} lml {lml} vs {want}"
            );
            let gw = floats(&blk["grad"]);
            let gscale = gw.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..3 {
                // The largest component sets the scale: the gradient is one vector.
                assert!(
                    rel(g[k], gw[k], 1e-3 * gscale) < REL,
                    "{name}/{start} grad[{k}] {} vs {}",
                    g[k],
                    gw[k]
                );
            }
            let cfg = GpConfig {
                kernel,
                warp,
                ..GpConfig::fixed(h)
            };
            let gp = Gp::fit(&x, &y, &cfg).unwrap();
            assert_eq!(gp.report().jitter, 0.0);
            let p = gp.predict(&xq);
            let mean_w = floats(&blk["mean"]);
            let std_w = floats(&blk["std"]);
            let stdn_w = floats(&blk["std_noisy"]);
            let mscale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let std = p.std();
            let stdn: Vec<f64> = p.var_with_noise().iter().map(|v| v.sqrt()).collect();
            let mean_only = gp.predict_mean(&xq);
            for j in 0..xq.len() {
                assert!(
                    rel(p.mean[j], mean_w[j], 1e-3 * mscale) < REL,
                    "{name}/{start} mean[{j}] {} vs {}",
                    p.mean[j],
                    mean_w[j]
                );
                assert!(rel(mean_only[j], mean_w[j], 1e-3 * mscale) < REL);
                assert!(
                    rel(std[j], std_w[j], 0.0) < REL,
                    "{name}/{start} std[{j}] {} vs {}",
                    std[j],
                    std_w[j]
                );
                assert!(
                    rel(stdn[j], stdn_w[j], 0.0) < REL,
                    "{name}/{start} std_noisy[{j}] {} vs {}",
                    stdn[j],
                    stdn_w[j]
                );
            }
        }
    }
}

#[test]
fn fitted_likelihood_is_no_lower_than_sklearn() {
    for name in CASES {
        let case = load(name);
        let x = points(&case["x"]);
        let y = floats(&case["y"]);
        for start in ["evaluation", "planner"] {
            let blk = &case["optimised"][start];
            let theirs = blk["lml"].as_f64().unwrap();
            let sk = hyper(&blk["hyper"]);
            let cfg = GpConfig {
                kernel: kernel(&case),
                warp: warp(&case),
                init: hyper(&blk["start"]),
                tuning: Tuning::Optimize {
                    max_evals: 500,
                    restarts: 0,
                },
                ..GpConfig::evaluation()
            };
            let gp = Gp::fit(&x, &y, &cfg).unwrap();
            let r = gp.report();
            let floor_bites = sk.sn2 / sk.sf2 < cfg.noise_floor;
            eprintln!(
                "{name}/{start}: ours {:.9} ({} evals, ell {:.4e}, sf2 {:.4}, sn2 {:.4e}) sklearn {theirs:.9} (ell {:.4e}, sf2 {:.4}, sn2 {:.4e}) notes {:?}",
                r.lml,
                r.evaluations,
                r.hyper.ell,
                r.hyper.sf2,
                r.hyper.sn2,
                sk.ell,
                sk.sf2,
                sk.sn2,
                r.notes
            );
            assert!(r.converged, "{name}/{start}: {r:?}");
            if floor_bites {
                // sklearn's absolute bound (1e-5) sits below our relative floor here:
                // our optimum must be on the floor, and with the floor lowered below
                // sklearn's point we must again reach at least its likelihood.
                assert!(
                    r.notes.iter().any(|n| matches!(
                        n,
                        FitNote::NoiseFloor { floor, .. } if *floor == cfg.noise_floor
                    )),
                    "{r:?}"
                );
                let low = GpConfig {
                    noise_floor: 1e-9,
                    ..cfg
                };
                let r2 = Gp::fit(&x, &y, &low).unwrap().report().clone();
                eprintln!(
                    "{name}/{start}: with floor 1e-9: {:.9} {:?}",
                    r2.lml, r2.hyper
                );
                assert!(
                    r2.lml >= theirs - 1e-6 * theirs.abs(),
                    "{name}/{start}: {r2:?}"
                );
            } else {
                assert!(
                    r.lml >= theirs - 1e-6 * theirs.abs(),
                    "{name}/{start}: {r:?} vs {theirs}"
                );
            }
        }
    }
}

#[test]
fn restarts_keep_the_optimum_at_least_as_good_as_sklearn() {
    // With restarts the optimum can only improve; it must still be a stationary point.
    for name in ["n80", "n190"] {
        let case = load(name);
        let x = points(&case["x"]);
        let y = floats(&case["y"]);
        let theirs = case["optimised"]["evaluation"]["lml"].as_f64().unwrap();
        let cfg = GpConfig {
            tuning: Tuning::Optimize {
                max_evals: 500,
                restarts: 6,
            },
            ..GpConfig::evaluation()
        };
        let r = Gp::fit(&x, &y, &cfg).unwrap().report().clone();
        assert_eq!(r.restarts, 6);
        assert!(r.converged, "{r:?}");
        assert!(r.lml >= theirs - 1e-6 * theirs.abs(), "{r:?}");
        // Stationary to the optimiser's acceptance threshold (1e-4 per point).
        let (_, g) = log_marginal_likelihood(&x, &y, &r.hyper, Kernel::Se).unwrap();
        assert!(
            g.iter().all(|v| v.abs() < 1e-4 * x.len() as f64),
            "{name}: {g:?}"
        );
    }
}
