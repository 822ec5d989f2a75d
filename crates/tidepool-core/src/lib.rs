//! Tidepool core: the grid and its fields, the path rule and the Mission, scenarios,
//! GP regression, V4 interpolation, planners and metrics. No I/O beyond the formats
//! of its own types.

pub mod error;
pub mod gp;
pub mod grid;
pub mod rng;

pub use error::{Error, Result};
pub use grid::{Cell, CoordFrame, Field, Grid, Sample};
