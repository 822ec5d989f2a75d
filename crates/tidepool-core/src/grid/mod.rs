//! Grids of cells (the paper's 41 x 21 of 10 m, or any size, shape and latitude), their
//! coordinates, and values on them; and the detector of regular lattices that the GP and
//! V4 fast paths share.

mod field;
mod geometry;
pub(crate) mod lattice;
mod window;

pub use field::{Field, Sample};
pub use geometry::{
    Cell, CoordFrame, GRID_UNITS_PER_CELL, Grid, LAT_DEG_M, LON_DEG_M, Metric, WGS84_A, WGS84_F,
};
pub use window::{CellSize, Window, WindowError};
