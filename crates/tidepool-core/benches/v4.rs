//! V4 fit + evaluation on all 861 cells of the paper grid at n = 190 (fixed seed).

use criterion::{Criterion, criterion_group, criterion_main};
use rand::Rng as _;
use rand::seq::index::sample;
use std::hint::black_box;
use tidepool_core::interp::V4;
use tidepool_core::rng::stream;
use tidepool_core::{CoordFrame, Grid};

fn bench_v4(c: &mut Criterion) {
    let grid = Grid::paper();
    let mut rng = stream(7, "v4-bench", 0);
    let idx = sample(&mut rng, grid.len(), 190);
    for frame in [CoordFrame::M, CoordFrame::Deg] {
        let pts: Vec<[f64; 2]> = idx
            .iter()
            .map(|i| grid.coords(grid.cell(i), frame))
            .collect();
        let vals: Vec<f64> = idx.iter().map(|_| rng.random_range(-1.0..1.0)).collect();
        let queries = grid.all_coords(frame);
        let mut out = vec![0.0; queries.len()];
        c.bench_function(&format!("v4_fit_eval_n190_861_{}", frame.name()), |b| {
            b.iter(|| {
                let fit = V4::fit(black_box(&pts), black_box(&vals)).unwrap();
                fit.evaluate_into(black_box(&queries), &mut out).unwrap();
                black_box(&out);
            })
        });
        let fit = V4::fit(&pts, &vals).unwrap();
        c.bench_function(&format!("v4_fit_n190_{}", frame.name()), |b| {
            b.iter(|| V4::fit(black_box(&pts), black_box(&vals)).unwrap())
        });
        c.bench_function(&format!("v4_eval_861_{}", frame.name()), |b| {
            b.iter(|| fit.evaluate_into(black_box(&queries), &mut out).unwrap())
        });
    }
}

criterion_group!(benches, bench_v4);
criterion_main!(benches);
