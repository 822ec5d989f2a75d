//! GP cost on the paper grid (fixed seeds): one fit + prediction (mean and variance) on
//! all 861 cells at n = 20, 80, 190, and the pieces (one likelihood evaluation, predict);
//! and on a 201 x 101 grid (20,301 cells) at n = 1,000 and 2,000, a larger area's mission.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::Rng as _;
use rand_distr::StandardNormal;
use tidepool_core::gp::{Gp, GpConfig, Hyper, Kernel, Tuning, log_marginal_likelihood};
use tidepool_core::rng::stream;

/// The cells of a `cols` x `rows` grid of 10 m cells.
fn cells(cols: usize, rows: usize) -> Vec<[f64; 2]> {
    (0..cols * rows)
        .map(|i| [(i % cols) as f64 * 10.0, (i / cols) as f64 * 10.0])
        .collect()
}

fn grid() -> Vec<[f64; 2]> {
    cells(41, 21)
}

/// `n` distinct random cells of the paper's grid with a smooth field (a few bumps) plus
/// noise, seeded.
fn data(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
    data_on(&grid(), n, seed)
}

/// `n` distinct random cells of `g` with bumps across its extent plus noise, seeded.
fn data_on(g: &[[f64; 2]], n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut rng = stream(seed, "bench-gp", n as u64);
    let (w, h) = (
        g.iter().map(|p| p[0]).fold(0.0, f64::max),
        g.iter().map(|p| p[1]).fold(0.0, f64::max),
    );
    let bumps: Vec<[f64; 4]> = (0..4)
        .map(|_| {
            [
                rng.random_range(0.0..w),
                rng.random_range(0.0..h),
                rng.random_range(40.0..90.0),
                rng.random_range(4.0..12.0),
            ]
        })
        .collect();
    let mut order: Vec<usize> = (0..g.len()).collect();
    for i in 0..n {
        let j = rng.random_range(i..g.len());
        order.swap(i, j);
    }
    let x: Vec<[f64; 2]> = order[..n].iter().map(|&c| g[c]).collect();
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

/// One planner fit + prediction on all 20,301 cells of a 201 x 101 grid: what a refit at
/// every waypoint costs late in a 1,000- or 2,000-sample mission.
fn large(c: &mut Criterion) {
    let g = cells(201, 101);
    let mut group = c.benchmark_group("gp_201x101");
    group.sample_size(10);
    for n in [1000, 2000] {
        let (x, y) = data_on(&g, n, 7);
        let cfg = GpConfig::planner();
        let r = Gp::fit(&x, &y, &cfg).unwrap().report().clone();
        eprintln!("n={n}: {} evaluations, {:?}", r.evaluations, r.hyper);
        group.bench_function(format!("fit_predict_planner/{n}"), |b| {
            b.iter(|| {
                let gp = Gp::fit(black_box(&x), black_box(&y), &cfg).unwrap();
                black_box(gp.predict(&g))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, large);
criterion_main!(benches);
