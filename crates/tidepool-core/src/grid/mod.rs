//! The study grid (41 x 21 cells, 10 m apart), its coordinates, and values on it.

mod field;
mod geometry;

pub use field::{Field, Sample};
pub use geometry::{Cell, CoordFrame, Grid, LAT_DEG_M, LON_DEG_M};
