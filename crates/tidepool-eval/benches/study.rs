//! Benchmarks of whole missions and of the whole robot study (compute only, no files).
//! Fixed seeds; run with `cargo bench -p tidepool-eval`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tidepool_core::Grid;
use tidepool_core::path::MissionConfig;
use tidepool_core::planner::{PlannerKind, PlannerOpts};
use tidepool_core::scenario::paper_scenarios;
use tidepool_core::simulate::run_planner;
use tidepool_eval::batch::{BatchConfig, run_missions};
use tidepool_eval::evaluation::{EvalConfig, Truth, evaluate_runs, evaluate_samples};
use tidepool_eval::progress::Silent;

fn missions(c: &mut Criterion) {
    let scenarios = paper_scenarios(1, &Grid::paper()).unwrap();
    let mut g = c.benchmark_group("mission");
    g.sample_size(20);
    use PlannerKind::{Entropy, EntropyMean, Lookahead, Mi, Random, VarianceRate};
    for (name, id) in [
        (Entropy, 1usize),
        (EntropyMean, 1),
        (Entropy, 7),
        (Random, 1),
        (VarianceRate, 1),
        (VarianceRate, 7),
        (Lookahead, 1),
        (Mi, 1),
        (Mi, 7),
    ] {
        let field = &scenarios[id - 1].field;
        g.bench_function(format!("{name}_scenario{id}"), |b| {
            b.iter(|| {
                let mut p = name.build(&PlannerOpts::default());
                black_box(run_planner(field, id, p.as_mut(), MissionConfig::default(), 1).unwrap())
            })
        });
    }
    // Scoring one finished run: V4 (deg and m) and the GP at 20, 40, ..., 190 samples.
    let field = &scenarios[0].field;
    let mut p = Random.build(&PlannerOpts::default());
    let run = run_planner(field, 1, p.as_mut(), MissionConfig::default(), 1).unwrap();
    g.bench_function("evaluate_one_run", |b| {
        b.iter(|| black_box(evaluate_samples(&run.samples, field, &EvalConfig::default()).unwrap()))
    });
    g.finish();
}

fn reproduce(c: &mut Criterion) {
    let mut g = c.benchmark_group("reproduce");
    g.sample_size(10);
    g.bench_function("scenarios_missions_evaluation", |b| {
        b.iter(|| {
            let scenarios = paper_scenarios(1, &Grid::paper()).unwrap();
            let truths: Vec<Truth<'_>> = scenarios.iter().map(Truth::from).collect();
            let runs = run_missions(&truths, &BatchConfig::paper(1), &Silent).unwrap();
            black_box(evaluate_runs(&runs, &truths, &EvalConfig::default(), &Silent).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, missions, reproduce);
criterion_main!(benches);
