//! Results that do not depend on the unit of length (issue 26): the same field values on the
//! paper's 10 m cells and on cells of another size or shape give every planner the same
//! waypoints and both reconstructions (the GP, and V4 in grid units) the same error, because
//! the models work in grid units (10 per cell) and start from 5.5 cells.

use tidepool_core::gp::GpConfig;
use tidepool_core::metrics::rmse;
use tidepool_core::path::MissionConfig;
use tidepool_core::planner::{PlannerKind, PlannerOpts, Robot};
use tidepool_core::reconstruct::{GpMethod, Reconstructor, V4Method};
use tidepool_core::scenario::{MixtureOverrides, study_specs};
use tidepool_core::simulate::run_robot;
use tidepool_core::{CoordFrame, Field, Grid};

/// Seed 1's first GP field and first mixture on the paper's grid.
fn paper_fields() -> Vec<Field> {
    let specs = study_specs(1, &MixtureOverrides::default()).unwrap();
    tidepool_core::scenario::generate_scenarios(&specs, 1, &Grid::paper())
        .unwrap()
        .into_iter()
        .map(|s| s.field)
        .collect()
}

/// `field`'s values on `grid` (same shape, other cells).
fn on(field: &Field, grid: Grid) -> Field {
    Field::new(grid, field.values().to_vec()).unwrap()
}

/// A short mission: long enough for every planner to refit and choose many times.
fn mission() -> MissionConfig {
    MissionConfig {
        budget: 40,
        max_waypoints: 8,
        start: None,
        budget_m: None,
    }
}

/// The grids the paper's field is moved to: 1 km cells, 3 cm cells, and cells of 700 m x
/// 1 km in the local metric at 60 N.
fn other_grids() -> Vec<Grid> {
    vec![
        Grid::new(41, 21, 1000.0, 10.0, 60.0).unwrap(),
        Grid::new(41, 21, 0.03, -70.0, -40.0).unwrap(),
        Grid::local(41, 21, [700.0, 1000.0], 10.0, 60.0).unwrap(),
    ]
}

#[test]
fn every_robot_takes_the_same_waypoints_and_scores_the_same_whatever_the_cell_size() {
    let opts = PlannerOpts::default();
    let reconstructions: [&dyn Reconstructor; 2] = [
        &GpMethod {
            config: GpConfig::evaluation(),
            with_variance: false,
        },
        &V4Method {
            coords: CoordFrame::Grid,
        },
    ];
    let robots = PlannerKind::ALL
        .into_iter()
        .map(Robot::Planner)
        .chain([Robot::Lattice]);
    let fields = paper_fields();
    for robot in robots {
        for (k, paper) in fields.iter().enumerate() {
            let base = run_robot(
                robot.clone(),
                &opts,
                paper,
                k + 1,
                mission(),
                1,
                Robot::build_built_in,
            )
            .unwrap();
            let base_scores: Vec<f64> = reconstructions
                .iter()
                .map(|r| {
                    let est = r.reconstruct(&base.samples, paper.grid()).unwrap();
                    rmse(&est.field, paper).unwrap()
                })
                .collect();
            for grid in other_grids() {
                let field = on(paper, grid);
                let run = run_robot(
                    robot.clone(),
                    &opts,
                    &field,
                    k + 1,
                    mission(),
                    1,
                    Robot::build_built_in,
                )
                .unwrap();
                assert_eq!(
                    run.waypoints,
                    base.waypoints,
                    "{robot} on field {k}: waypoints at {} m cells",
                    grid.dx_m()
                );
                assert_eq!(run.samples, base.samples, "{robot} on field {k}");
                let fits = |r: &tidepool_core::record::RunRecord| {
                    r.steps.iter().map(|s| s.fit.clone()).collect::<Vec<_>>()
                };
                assert_eq!(
                    fits(&run),
                    fits(&base),
                    "{robot} on field {k}: planner fits"
                );
                for (r, want) in reconstructions.iter().zip(&base_scores) {
                    let est = r.reconstruct(&run.samples, &grid).unwrap();
                    let got = rmse(&est.field, &field).unwrap();
                    assert_eq!(
                        got,
                        *want,
                        "{robot} on field {k}, {}: RMSE at {} m cells",
                        r.name(),
                        grid.dx_m()
                    );
                }
            }
        }
    }
}

#[test]
fn v4_in_metres_depends_on_the_cell_size_and_in_grid_units_does_not() {
    // The reason the unit-free frame exists: MATLAB's V4 has no polynomial term, so scaling
    // the coordinates changes its surface (SPEC.md: V4 in degrees vs metres).
    let paper = &paper_fields()[0];
    let run = run_robot(
        Robot::Planner(PlannerKind::Random),
        &PlannerOpts::default(),
        paper,
        1,
        mission(),
        1,
        Robot::build_built_in,
    )
    .unwrap();
    let grid = other_grids()[0];
    let field = on(paper, grid);
    let score = |frame, f: &Field| {
        let est = V4Method { coords: frame }
            .reconstruct(&run.samples, f.grid())
            .unwrap();
        rmse(&est.field, f).unwrap()
    };
    let (m10, m1k) = (score(CoordFrame::M, paper), score(CoordFrame::M, &field));
    assert!(
        (m10 - m1k).abs() > 1e-6 * m10,
        "V4 in metres: {m10} at 10 m, {m1k} at 1 km"
    );
    assert_eq!(
        score(CoordFrame::Grid, paper),
        score(CoordFrame::Grid, &field)
    );
    // On the paper's own grid, grid units are its metres.
    assert_eq!(score(CoordFrame::Grid, paper), m10);
}
