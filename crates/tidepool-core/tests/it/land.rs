//! Land and no-data cells (issue 26, part 4): on a field with land every planner, every
//! agent and the lattice floor keep the Mission's rules over water: no waypoint and no
//! sample on land or on water cut off by land, the whole budget spent, every revealed cell
//! new; the same mission on 1 km and on 10 m cells; a path round land reveals the cells it
//! travels; land is never scored; a field file with land reads back as written.

use tidepool_core::gp::GpConfig;
use tidepool_core::io::{field_csv, field_json, parse_field_csv, parse_field_json};
use tidepool_core::metrics::rmse;
use tidepool_core::path::{Mission, MissionConfig};
use tidepool_core::planner::{PlannerKind, PlannerOpts, Robot};
use tidepool_core::reconstruct::{GpMethod, Reconstructor, V4Method};
use tidepool_core::simulate::run_robot;
use tidepool_core::{Cell, CoordFrame, Field, Grid};

/// A 25 x 13 coast of 1 km cells at 48 N: land in the top-left corner (where the default
/// start is), a peninsula from the north edge down the middle, an island, and a one-cell
/// lake ringed by land that no vehicle can reach.
fn coast() -> Field {
    let g = Grid::local(25, 13, [1000.0, 1000.0], -125.0, 48.0).unwrap();
    let lake = Cell::new(20, 2);
    let land: Vec<bool> = g
        .cells()
        .map(|c| {
            let corner = c.col <= 1 && c.row >= 11;
            let peninsula = (11..=12).contains(&c.col) && c.row >= 4;
            let island = (17..=18).contains(&c.col) && (7..=8).contains(&c.row);
            let ring = c.col.abs_diff(lake.col) <= 1 && c.row.abs_diff(lake.row) <= 1 && c != lake;
            corner || peninsula || island || ring
        })
        .collect();
    let values = g
        .cells()
        .map(|c| (c.col as f64 * 0.35).sin() * 3.0 + (c.row as f64 * 0.5).cos() + 10.0)
        .collect();
    Field::with_land(g, values, land).unwrap()
}

fn rules() -> MissionConfig {
    MissionConfig {
        budget: 60,
        max_waypoints: 12,
        start: None,
        budget_m: None,
    }
}

/// The coast's values and land on the paper's 10 m cells near 34 N.
fn coast_at_10_m() -> Field {
    let f = coast();
    let g = Grid::new(25, 13, 10.0, -118.5, 34.086).unwrap();
    Field::with_land(g, f.values().to_vec(), f.land().unwrap().to_vec()).unwrap()
}

#[test]
fn every_robot_and_agent_keeps_to_reachable_water_and_spends_the_whole_budget() {
    let field = coast();
    let small = coast_at_10_m();
    let g = *field.grid();
    let lake = Cell::new(20, 2);
    let robots = PlannerKind::ALL
        .into_iter()
        .map(Robot::Planner)
        .chain([Robot::Lattice]);
    for robot in robots {
        // Agents click as people do, many short segments: people's waypoint limit.
        let agent = matches!(robot, Robot::Planner(k) if PlannerKind::AGENTS.contains(&k));
        let cfg = MissionConfig {
            max_waypoints: if agent { 1000 } else { 12 },
            ..rules()
        };
        let run = run_robot(
            robot.clone(),
            &PlannerOpts::default(),
            &field,
            1,
            cfg,
            1,
            Robot::build_built_in,
        )
        .unwrap();
        assert_eq!(run.samples.len(), 60, "{robot}: the whole budget");
        // Routes round land, the nearest water and the models are free of the unit of
        // length: 10 m cells give the very same mission.
        let at_10_m = run_robot(
            robot.clone(),
            &PlannerOpts::default(),
            &small,
            1,
            cfg,
            1,
            Robot::build_built_in,
        )
        .unwrap();
        assert_eq!(at_10_m.waypoints, run.waypoints, "{robot}: 1 km vs 10 m");
        assert_eq!(at_10_m.samples, run.samples, "{robot}: 1 km vs 10 m");
        let mut cells: Vec<Cell> = run.samples.iter().map(|s| s.cell).collect();
        cells.sort_by_key(|c| g.index(*c));
        cells.dedup();
        assert_eq!(cells.len(), 60, "{robot}: every revealed cell new");
        for s in &run.samples {
            assert!(
                !field.is_land(s.cell),
                "{robot}: sample on land at {}",
                s.cell
            );
            // The lattice is no path (a floor for the samples alone): any water will do.
            if robot != Robot::Lattice {
                assert_ne!(s.cell, lake, "{robot}: sample in the cut-off lake");
            }
            assert_eq!(s.value, field.at(s.cell), "{robot}");
        }
        for w in &run.waypoints {
            assert!(!field.is_land(*w), "{robot}: waypoint on land at {w}");
            assert_ne!(*w, lake, "{robot}: waypoint in the cut-off lake");
        }
        if robot != Robot::Lattice {
            // The configured start (top-left, (0, 12)) is land: the nearest water, 2 km
            // away at (0, 10) and (2, 12), the lower flat index on the tie.
            assert_eq!(run.start, Cell::new(0, 10), "{robot}");
        }
    }
}

#[test]
fn a_path_round_land_reveals_the_cells_it_travels_and_land_is_never_revealed() {
    let field = coast();
    let cfg = MissionConfig {
        budget: 200,
        max_waypoints: 10,
        start: Some(Cell::new(9, 10)),
        budget_m: None,
    };
    let mut m = Mission::new(field.clone(), cfg).unwrap();
    // Straight east across the peninsula (columns 11-12, rows 4-12) is blocked: the route
    // goes south round its tip at row 3 and back up, every step an 8-neighbour.
    let r = m.tell(Cell::new(14, 10)).unwrap();
    let path: Vec<Cell> = r.samples.iter().map(|s| s.cell).collect();
    assert_eq!(path[0], Cell::new(9, 10));
    assert_eq!(*path.last().unwrap(), Cell::new(14, 10));
    assert!(path.iter().all(|c| !field.is_land(*c)));
    assert!(path.iter().any(|c| c.row == 3), "round the tip: {path:?}");
    for w in path.windows(2) {
        assert!(w[0].col.abs_diff(w[1].col) <= 1 && w[0].row.abs_diff(w[1].row) <= 1);
    }
    // The mission's track is the path travelled (what maps and the browser draw).
    assert_eq!(m.track(), &path[..]);
    assert_eq!(m.leg(0), &path[..]);
    assert!(m.leg(1).is_empty());
    // The budget is counted along the path travelled: 9 columns of detour, not 6 cells.
    assert_eq!(m.budget_left(), 200 - path.len());
    assert!(path.len() > 6, "{}", path.len());
    // Land and cut-off water are refused and change nothing.
    let e = m.tell(Cell::new(11, 8)).unwrap_err().to_string();
    assert!(e.contains("(col 11, row 8) is land"), "{e}");
    let e = m.tell(Cell::new(20, 2)).unwrap_err().to_string();
    assert!(e.contains("cannot be reached over water"), "{e}");
    assert_eq!(m.waypoints().len(), 1);
    assert_eq!(m.budget_left(), 200 - path.len());
}

#[test]
fn a_budget_beyond_the_reachable_water_is_refused() {
    let field = coast();
    let reachable = field.water_count() - 1; // all water but the lake
    let cfg = |budget| MissionConfig {
        budget,
        max_waypoints: 10,
        start: None,
        budget_m: None,
    };
    assert!(Mission::new(field.clone(), cfg(reachable)).is_ok());
    let e = Mission::new(field, cfg(reachable + 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!(
            "is not in 1..={reachable} (the water cells reachable"
        )),
        "{e}"
    );
}

#[test]
fn land_is_never_scored_and_estimates_take_the_truths_land() {
    let field = coast();
    let run = run_robot(
        Robot::Planner(PlannerKind::Random),
        &PlannerOpts::default(),
        &field,
        1,
        rules(),
        1,
        Robot::build_built_in,
    )
    .unwrap();
    let methods: [&dyn Reconstructor; 2] = [
        &GpMethod {
            config: GpConfig::evaluation(),
            with_variance: false,
        },
        &V4Method {
            coords: CoordFrame::Grid,
        },
    ];
    for m in methods {
        let est = m.reconstruct(&run.samples, field.grid()).unwrap().field;
        let by_hand = {
            let mut sse = 0.0;
            let mut n = 0;
            for c in field.grid().cells() {
                if !field.is_land(c) {
                    sse += (est.at(c) - field.at(c)).powi(2);
                    n += 1;
                }
            }
            (sse / n as f64).sqrt()
        };
        assert_eq!(rmse(&est, &field).unwrap(), by_hand);
        let masked = est.masked_like(&field).unwrap();
        assert_eq!(masked.land(), field.land());
        assert_eq!(rmse(&masked, &field).unwrap(), by_hand);
    }
}

#[test]
fn a_field_with_land_round_trips_through_its_csv_and_json_files() {
    let field = coast();
    let text = field_csv(&field);
    let line2 = text.lines().nth(1).unwrap();
    let land = field.grid().len() - field.water_count();
    assert!(line2.ends_with(&format!(",land={land}")), "{line2}");
    // A land row: coordinates and an empty value.
    let [lon, lat] = field.grid().lonlat(Cell::new(0, 12));
    assert!(text.contains(&format!("\n{lon},{lat},\n")));
    assert_eq!(parse_field_csv(&text, "coast.csv").unwrap(), field);
    assert_eq!(
        parse_field_json(&field_json(&field), "coast.json").unwrap(),
        field
    );
    // A blank value without land=N on line 2 is an error naming the line.
    let undeclared = text.replace(&format!(",land={land}"), "");
    let e = parse_field_csv(&undeclared, "coast.csv")
        .unwrap_err()
        .to_string();
    let first_land = (0..field.grid().len())
        .find(|&i| field.is_land_index(i))
        .unwrap();
    assert!(
        e.starts_with(&format!("coast.csv:{}:", first_land + 4)),
        "{e}"
    );
    assert!(e.contains("needs land=N"), "{e}");
    // A count that disagrees with the blank rows is an error naming line 2.
    let wrong = text.replace(&format!(",land={land}"), &format!(",land={}", land + 1));
    let e = parse_field_csv(&wrong, "coast.csv")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("coast.csv:2:"), "{e}");
}
