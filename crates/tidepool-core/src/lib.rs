//! Tidepool core: the grid and its fields, the path rule and the Mission, scenarios,
//! GP regression, V4 interpolation, planners and metrics. No I/O beyond the formats
//! of its own types.

pub mod error;
pub mod gp;
pub mod grid;
pub mod interp;
pub mod io;
mod linalg;
pub mod metrics;
mod note_text;
pub mod path;
pub mod pilot;
pub mod planner;
pub mod reconstruct;
pub mod record;
pub mod rng;
pub mod scenario;
pub mod simulate;

pub use error::{Error, Result};
pub use grid::{Cell, CoordFrame, Field, GRID_UNITS_PER_CELL, Grid, Metric, Sample};
