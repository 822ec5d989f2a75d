//! One assisted-condition suggestion (`planner::assisted::Assistant::suggest`: a fresh planner, its GP
//! fit and its choice) late in a participant's mission, at 170-odd of 190 samples, for
//! each planner a study may name as the assistant (lookahead at its defaults, depth 2 and
//! beam 5); and lookahead earlier in the same mission (the first states past 12, 85 and
//! 135 samples: 15, 108 and 137), where long segments make its two-waypoint plans costlier
//! than late.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::Rng as _;
use tidepool_core::path::{HUMAN_RULES, Mission};
use tidepool_core::planner::PlannerKind;
use tidepool_core::planner::assisted::Assistant;
use tidepool_core::rng::stream;
use tidepool_core::{Cell, Field, Grid};

fn bench(c: &mut Criterion) {
    let g = Grid::paper();
    let field = Field::new(
        g,
        g.cells()
            .map(|c| {
                let [x, y] = g.xy_m(c);
                10.0 + 5.0 * (x / 80.0).sin() * (y / 60.0).cos() + 0.01 * x
            })
            .collect(),
    )
    .unwrap();
    let mut m = Mission::new(field, HUMAN_RULES).unwrap();
    let mut rng = stream(3, "bench-assist", 0);
    let mut group = c.benchmark_group("assist");
    group.sample_size(20);
    for target in [12, 85, 135, 170] {
        while m.samples().len() < target {
            let to = Cell {
                col: rng.random_range(0..g.cols()),
                row: rng.random_range(0..g.rows()),
            };
            if to != m.position() && m.view().would_reveal(to).len() <= 190 - m.samples().len() - 10
            {
                m.tell(to).unwrap();
            }
        }
        let view = m.view();
        let planners: &[PlannerKind] = if target == 170 {
            &[
                PlannerKind::Entropy,
                PlannerKind::VarianceRate,
                PlannerKind::Mi,
                PlannerKind::Lookahead,
            ]
        } else {
            &[PlannerKind::Lookahead]
        };
        for &planner in planners {
            group.bench_function(format!("{planner}/{}", view.samples.len()), |b| {
                let assistant = Assistant::built_in(planner);
                b.iter(|| black_box(assistant.suggest(&view, 1, 1).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
