//! The study grid (41 x 21 cells, 10 m apart), its coordinates, and values on it; and the
//! detector of regular lattices that the GP and V4 fast paths share.

mod field;
mod geometry;
pub(crate) mod lattice;

pub use field::{Field, Sample};
pub use geometry::{Cell, CoordFrame, Grid, LAT_DEG_M, LON_DEG_M};
