//! The exec protocol's cost per decision beyond the planner's own work: one round trip
//! (the view written as JSON, a line back, checked) to a Python planner that answers at
//! once, mid-mission on the paper's grid (100 samples) and on a 201 x 101 area (1,000
//! samples); `parse` adds Python's json.loads of the view, which every real planner pays.
//! Python: TIDEPOOL_TEST_PYTHON (the test command's) or python3.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use tidepool_core::path::{Mission, MissionConfig};
use tidepool_core::planner::Planner;
use tidepool_core::rng::stream;
use tidepool_core::{Cell, Field, Grid};
use tidepool_external::ExecPlanner;

/// A mission on a `cols` x `rows` area swept row by row until `samples` cells are revealed.
fn mission(cols: usize, rows: usize, samples: usize) -> Mission {
    let grid = Grid::paper().with_size(cols, rows).unwrap();
    let values = (0..grid.len()).map(|i| (i as f64 / 13.0).sin()).collect();
    let truth = Field::new(grid, values).unwrap();
    let config = MissionConfig {
        budget: samples + 1,
        max_waypoints: rows + 1,
        ..MissionConfig::default()
    };
    let mut m = Mission::new(truth, config).unwrap();
    let mut row = rows - 1;
    while m.samples().len() < samples {
        let col = if (rows - 1 - row).is_multiple_of(2) {
            cols - 1
        } else {
            0
        };
        m.tell(Cell::new(col, row)).unwrap();
        if m.samples().len() < samples {
            row -= 1;
            m.tell(Cell::new(col, row)).unwrap();
        }
    }
    m
}

fn round_trip(c: &mut Criterion) {
    let py = std::env::var("TIDEPOOL_TEST_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/planners/answer_only.py");
    let mut rng = stream(1, "bench-exec", 0);
    for (cols, rows, n) in [(41, 21, 100), (201, 101, 1000)] {
        let m = mission(cols, rows, n);
        for parse in [false, true] {
            let flag = if parse { " --parse" } else { "" };
            let cmd = format!("{py} {}{flag}", script.display());
            let mut p = ExecPlanner::new(&cmd, Duration::from_secs(10));
            let view = m.view();
            p.next_waypoint(&view, &mut rng)
                .expect("the planner starts");
            let name = format!(
                "exec_{cols}x{rows}_n{n}{}",
                if parse { "_parse" } else { "" }
            );
            c.bench_function(&name, |b| {
                b.iter(|| black_box(p.next_waypoint(&view, &mut rng).unwrap()))
            });
        }
    }
}

criterion_group!(benches, round_trip);
criterion_main!(benches);
