//! Values on the grid: a whole field (truth or estimate) and single samples.

use serde::{Deserialize, Serialize};

use super::{Cell, Grid};
use crate::{Error, Result};

/// One value per grid cell, in flat-index order (`cols * row + col`). Its fields are
/// private so that every field holds exactly `grid.len()` finite values ([`Field::new`]
/// checks; deserialising goes through it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FieldParts")]
pub struct Field {
    grid: Grid,
    values: Vec<f64>,
}

/// A field as serialised, before its checks.
#[derive(Deserialize)]
struct FieldParts {
    grid: Grid,
    values: Vec<f64>,
}

impl TryFrom<FieldParts> for Field {
    type Error = Error;
    fn try_from(p: FieldParts) -> Result<Field> {
        Field::new(p.grid, p.values)
    }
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

    /// The grid the values live on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The values in flat-index order, `grid().len()` of them, all finite.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The values, giving up the field.
    pub fn into_values(self) -> Vec<f64> {
        self.values
    }

    /// The value at `cell`.
    ///
    /// # Panics
    /// When `cell` is off the grid (see [`Grid::index`]).
    pub fn at(&self, cell: Cell) -> f64 {
        self.values[self.grid.index(cell)]
    }

    /// The value at `cell`, or `None` when it is off the grid.
    pub fn get(&self, cell: Cell) -> Option<f64> {
        self.grid.try_index(cell).map(|i| self.values[i])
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
