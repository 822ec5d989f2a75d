//! Scattered-data interpolation used to reconstruct fields from samples.

mod lattice;
pub mod v4;

pub use v4::{V4, v4};
