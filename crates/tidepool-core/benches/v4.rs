//! V4 fit + evaluation on all 861 cells of the paper grid at n = 20, 80 and 190 (fixed seed),
//! in metres and degrees; fit and evaluation alone at n = 190.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::Rng as _;
use rand::seq::index::sample;
use std::hint::black_box;
use tidepool_core::interp::V4;
use tidepool_core::rng::stream;
use tidepool_core::{CoordFrame, Grid};

fn bench_v4(c: &mut Criterion) {
    let grid = Grid::paper();
    for n in [20, 80, 190] {
        let mut rng = stream(7, "v4-bench", n as u64);
        let idx = sample(&mut rng, grid.len(), n);
        let vals: Vec<f64> = idx.iter().map(|_| rng.random_range(-1.0..1.0)).collect();
        for frame in [CoordFrame::M, CoordFrame::Deg] {
            let pts: Vec<[f64; 2]> = idx
                .iter()
                .map(|i| grid.coords(grid.cell(i), frame))
                .collect();
            let queries = grid.all_coords(frame);
            let mut out = vec![0.0; queries.len()];
            c.bench_function(&format!("v4_fit_eval_n{n}_861_{}", frame.name()), |b| {
                b.iter(|| {
                    let fit = V4::fit(black_box(&pts), black_box(&vals)).unwrap();
                    fit.evaluate_into(black_box(&queries), &mut out).unwrap();
                    black_box(&out);
                })
            });
            if n == 190 {
                let fit = V4::fit(&pts, &vals).unwrap();
                c.bench_function(&format!("v4_fit_n{n}_{}", frame.name()), |b| {
                    b.iter(|| V4::fit(black_box(&pts), black_box(&vals)).unwrap())
                });
                c.bench_function(&format!("v4_eval_n{n}_861_{}", frame.name()), |b| {
                    b.iter(|| fit.evaluate_into(black_box(&queries), &mut out).unwrap())
                });
            }
        }
    }
}

criterion_group!(benches, bench_v4);
criterion_main!(benches);
