//! GP cost on the paper grid (fixed seeds): one fit + prediction (mean and variance) on
//! all 861 cells at n = 20, 80, 190, and the pieces (one likelihood evaluation, predict).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::Rng as _;
use rand_distr::StandardNormal;
use tidepool_core::gp::{Gp, GpConfig, Hyper, Kernel, Tuning, log_marginal_likelihood};
use tidepool_core::rng::stream;

fn grid() -> Vec<[f64; 2]> {
    (0..861)
        .map(|i| [(i % 41) as f64 * 10.0, (i / 41) as f64 * 10.0])
        .collect()
}

/// `n` distinct random cells with a smooth field (a few bumps) plus noise, seeded.
fn data(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut rng = stream(seed, "bench-gp", n as u64);
    let bumps: Vec<[f64; 4]> = (0..4)
        .map(|_| {
            [
                rng.random_range(0.0..400.0),
                rng.random_range(0.0..200.0),
                rng.random_range(40.0..90.0),
                rng.random_range(4.0..12.0),
            ]
        })
        .collect();
    let g = grid();
    let mut cells: Vec<usize> = (0..g.len()).collect();
    for i in 0..n {
        let j = rng.random_range(i..g.len());
        cells.swap(i, j);
    }
    let x: Vec<[f64; 2]> = cells[..n].iter().map(|&c| g[c]).collect();
    let y = x
        .iter()
        .map(|p| {
            let f: f64 = bumps
                .iter()
                .map(|b| {
                    let d2 = (p[0] - b[0]).powi(2) + (p[1] - b[1]).powi(2);
                    b[3] * (-d2 / (2.0 * b[2] * b[2])).exp()
                })
                .sum();
            let e: f64 = rng.sample(StandardNormal);
            f + 0.01 * p[0] + 0.5 * e
        })
        .collect();
    (x, y)
}

fn bench(c: &mut Criterion) {
    let g = grid();
    let mut group = c.benchmark_group("gp");
    for n in [20, 80, 190] {
        let (x, y) = data(n, 7);
        for (label, cfg) in [
            ("planner", GpConfig::planner()),
            ("evaluation_restarts2", GpConfig::evaluation()),
        ] {
            let r = Gp::fit(&x, &y, &cfg).unwrap().report().clone();
            eprintln!(
                "n={n} {label}: {} evaluations, lml {:.4}, {:?}, notes {:?}",
                r.evaluations, r.lml, r.hyper, r.notes
            );
            group.bench_function(format!("fit_predict_{label}/{n}"), |b| {
                b.iter(|| {
                    let gp = Gp::fit(black_box(&x), black_box(&y), &cfg).unwrap();
                    black_box(gp.predict(&g))
                })
            });
        }
        let h = Hyper {
            ell: 55.0,
            sf2: 20.0,
            sn2: 0.3,
        };
        group.bench_function(format!("lml_grad/{n}"), |b| {
            b.iter(|| {
                log_marginal_likelihood(black_box(&x), black_box(&y), &h, Kernel::Se).unwrap()
            })
        });
        let fixed = GpConfig {
            tuning: Tuning::Fixed,
            init: h,
            ..GpConfig::planner()
        };
        let gp = Gp::fit(&x, &y, &fixed).unwrap();
        group.bench_function(format!("predict/{n}"), |b| {
            b.iter(|| black_box(gp.predict(&g)))
        });
        group.bench_function(format!("predict_mean/{n}"), |b| {
            b.iter(|| black_box(gp.predict_mean(&g)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
