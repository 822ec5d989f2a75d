//! Values on the grid: a whole field (truth or estimate) and single samples.

use serde::{Deserialize, Serialize};

use super::{Cell, Grid};
use crate::{Error, Result};

/// One value per grid cell, in flat-index order (`cols * row + col`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Field {
    /// The grid the values live on.
    pub grid: Grid,
    /// The values, `grid.len()` of them, all finite.
    pub values: Vec<f64>,
}

impl Field {
    /// A field from values in flat-index order; errors on a wrong count or a non-finite value.
    pub fn new(grid: Grid, values: Vec<f64>) -> Result<Self> {
        if values.len() != grid.len() {
            return Err(Error::invalid(
                "values",
                format!("{} values for a grid of {} cells", values.len(), grid.len()),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "values",
                format!("value at {} is {}", grid.cell(i), values[i]),
            ));
        }
        Ok(Field { grid, values })
    }

    /// The value at `cell`.
    pub fn at(&self, cell: Cell) -> f64 {
        self.values[self.grid.index(cell)]
    }

    /// Smallest and largest value.
    pub fn range(&self) -> (f64, f64) {
        self.values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }
}

/// A value observed at a cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Where it was taken.
    pub cell: Cell,
    /// What was measured there.
    pub value: f64,
}
