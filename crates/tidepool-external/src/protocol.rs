//! The JSON-lines protocol between Tidepool and a planner in another process, version
//! [`PROTOCOL`]. Every message is one JSON object on one line, with a `type`.
//!
//! Tidepool writes, once when the planner starts:
//!
//! ```json
//! {"type":"hello","protocol":1}
//! ```
//!
//! and the planner answers `{"type":"hello","name":"my_planner","version":"0.3",
//! "options":{"radius":3}}` (all three optional, `options` any JSON; they go into the run's
//! record). Then, once per decision:
//!
//! ```json
//! {"type":"view","protocol":1,"grid":{"cols":41,"rows":21,"dx_m":10.0,"dy_m":10.0},
//!  "start":[20,0],"position":[31,7],"budget_left":150,"waypoints_left":37,
//!  "metres_left":null,"waypoints":[[31,7]],"samples":[[20,0,1.25],[21,0,1.31]],
//!  "land":null}
//! ```
//!
//! Cells are `[col, row]` (column 0 the west edge, row 0 the south edge); a sample is
//! `[col, row, value]` in collection order; `land` lists the land cells (`null` without
//! land); `metres_left` is the track length left under a budget in metres (`null`
//! otherwise). The planner answers the next waypoint,
//!
//! ```json
//! {"type":"waypoint","col":12,"row":3}
//! ```
//!
//! or gives up the run with `{"type":"error","message":"why"}`. Anything else it prints on
//! standard output is an error; its standard error is free for its own logging (the last
//! lines are quoted when it fails). Standard input closes when the run ends.

use serde::{Deserialize, Serialize};
use tidepool_core::Cell;
use tidepool_core::path::MissionView;

/// The protocol's version, in every message Tidepool writes.
pub const PROTOCOL: u32 = 1;

/// What Tidepool writes.
#[derive(Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ToPlanner {
    /// Once, before the first view.
    Hello {
        /// [`PROTOCOL`].
        protocol: u32,
    },
    /// The mission as the planner may see it, at each decision.
    View(View),
}

/// The mission's view at a decision (see the module documentation).
#[derive(Debug, Serialize)]
pub struct View {
    /// [`PROTOCOL`].
    pub protocol: u32,
    /// The grid's size and cell.
    pub grid: GridSize,
    /// Where the mission started.
    pub start: [usize; 2],
    /// Where the vehicle is (the last waypoint, or the start).
    pub position: [usize; 2],
    /// Cells that may still be revealed.
    pub budget_left: usize,
    /// Waypoints that may still be set.
    pub waypoints_left: usize,
    /// Track length left under a budget in metres.
    pub metres_left: Option<f64>,
    /// Waypoints so far, in order.
    pub waypoints: Vec<[usize; 2]>,
    /// Samples so far, `[col, row, value]` in collection order.
    pub samples: Vec<(usize, usize, f64)>,
    /// Land cells, when the area has land.
    pub land: Option<Vec<[usize; 2]>>,
}

/// A grid's columns, rows and spacing.
#[derive(Debug, Serialize)]
pub struct GridSize {
    /// Columns (west to east).
    pub cols: usize,
    /// Rows (south to north).
    pub rows: usize,
    /// Metres between neighbouring cell centres east-west.
    pub dx_m: f64,
    /// Metres between neighbouring cell centres north-south.
    pub dy_m: f64,
}

fn at(c: Cell) -> [usize; 2] {
    [c.col, c.row]
}

impl View {
    /// The protocol's view of a mission's view.
    pub fn of(view: &MissionView<'_>) -> View {
        let grid = view.grid;
        let land = view.chart.land().map(|l| {
            (0..grid.len())
                .filter(|&i| l[i])
                .map(|i| at(grid.cell(i)))
                .collect()
        });
        View {
            protocol: PROTOCOL,
            grid: GridSize {
                cols: grid.cols(),
                rows: grid.rows(),
                dx_m: grid.dx_m(),
                dy_m: grid.dy_m(),
            },
            start: at(view.start),
            position: at(view.position),
            budget_left: view.budget_left,
            waypoints_left: view.waypoints_left,
            metres_left: view.metres_left,
            waypoints: view.waypoints.iter().map(|&c| at(c)).collect(),
            samples: view
                .samples
                .iter()
                .map(|s| (s.cell.col, s.cell.row, s.value))
                .collect(),
            land,
        }
    }
}

/// What a planner answers.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum FromPlanner {
    /// Its answer to [`ToPlanner::Hello`].
    Hello {
        /// What it calls itself.
        #[serde(default)]
        name: Option<String>,
        /// Its version.
        #[serde(default)]
        version: Option<String>,
        /// The options it runs with (any JSON), for its run record.
        #[serde(default)]
        options: Option<serde_json::Value>,
    },
    /// The next waypoint.
    Waypoint {
        /// Column.
        col: usize,
        /// Row.
        row: usize,
    },
    /// It gives up the run.
    Error {
        /// Why.
        message: String,
    },
}
