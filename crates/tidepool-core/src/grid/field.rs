//! Values on the grid: a whole field (truth or estimate) and single samples.

use serde::{Deserialize, Serialize};

use super::{Cell, Grid};
use crate::{Error, Result};

/// One value per grid cell, in flat-index order (`cols * row + col`), and which cells are
/// land (no data: never visited, revealed or scored). Its fields are private so that every
/// field holds exactly `grid.len()` values, finite on water and NaN on land ([`Field::new`]
/// and [`Field::with_land`] check; deserialising goes through them), and so that a field
/// with land always has at least one water cell.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "FieldParts", into = "FieldParts")]
pub struct Field {
    grid: Grid,
    values: Vec<f64>,
    /// Land flags in flat-index order; `None` when every cell is water.
    land: Option<Vec<bool>>,
}

/// Equal grids, land and water values (land's NaN placeholders compare equal).
impl PartialEq for Field {
    fn eq(&self, other: &Field) -> bool {
        self.grid == other.grid
            && self.land == other.land
            && self
                .values
                .iter()
                .zip(&other.values)
                .all(|(a, b)| a == b || (a.is_nan() && b.is_nan()))
    }
}

/// A field as serialised: land cells are `null` values (JSON has no NaN), so a field
/// without land serialises exactly as before masks existed.
#[derive(Serialize, Deserialize)]
struct FieldParts {
    grid: Grid,
    values: Vec<Option<f64>>,
}

impl TryFrom<FieldParts> for Field {
    type Error = Error;
    fn try_from(p: FieldParts) -> Result<Field> {
        let land: Vec<bool> = p.values.iter().map(Option::is_none).collect();
        let values = p
            .values
            .into_iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect();
        Field::with_land(p.grid, values, land)
    }
}

impl From<Field> for FieldParts {
    fn from(f: Field) -> FieldParts {
        let values = (0..f.values.len())
            .map(|i| (!f.is_land_index(i)).then_some(f.values[i]))
            .collect();
        FieldParts {
            grid: f.grid,
            values,
        }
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
        Ok(Field {
            grid,
            values,
            land: None,
        })
    }

    /// A field with land: `land[i]` marks cell `i` as land (its value is ignored and kept
    /// as NaN). Errors on wrong counts, a non-finite value on water, or no water at all. A
    /// mask with no land cell gives the same field as [`Field::new`].
    pub fn with_land(grid: Grid, mut values: Vec<f64>, land: Vec<bool>) -> Result<Self> {
        if values.len() != grid.len() {
            return Err(Error::invalid(
                "values",
                format!("{} values for a grid of {} cells", values.len(), grid.len()),
            ));
        }
        if land.len() != grid.len() {
            return Err(Error::invalid(
                "land",
                format!(
                    "{} land flags for a grid of {} cells",
                    land.len(),
                    grid.len()
                ),
            ));
        }
        if !land.contains(&true) {
            return Field::new(grid, values);
        }
        if !land.contains(&false) {
            return Err(Error::invalid(
                "land",
                "every cell is land: no water to sample",
            ));
        }
        if let Some(i) = (0..values.len()).find(|&i| !land[i] && !values[i].is_finite()) {
            return Err(Error::invalid(
                "values",
                format!("value at {} is {}", grid.cell(i), values[i]),
            ));
        }
        for (v, &l) in values.iter_mut().zip(&land) {
            if l {
                *v = f64::NAN;
            }
        }
        Ok(Field {
            grid,
            values,
            land: Some(land),
        })
    }

    /// The same values with `other`'s land (an estimate shown and scored over the truth's
    /// water); errors when the grids differ.
    pub fn masked_like(self, other: &Field) -> Result<Field> {
        if self.grid != other.grid {
            return Err(Error::invalid("land", "the fields are on different grids"));
        }
        match &other.land {
            None => Ok(self),
            Some(land) => Field::with_land(self.grid, self.values, land.clone()),
        }
    }

    /// The same field with every cell whose value is above `level` made land as well (a
    /// topography-and-bathymetry raster: land where the elevation is above sea level, 0).
    /// Errors when no water is left.
    pub fn with_land_above(self, level: f64) -> Result<Field> {
        let land: Vec<bool> = (0..self.values.len())
            .map(|i| self.is_land_index(i) || self.values[i] > level)
            .collect();
        if !land.contains(&false) {
            return Err(Error::invalid(
                "land",
                format!("every cell is land: no value is at or below {level}"),
            ));
        }
        Field::with_land(self.grid, self.values, land)
    }

    /// The grid the values live on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The values in flat-index order, `grid().len()` of them: finite on water, NaN on land.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The values, giving up the field.
    pub fn into_values(self) -> Vec<f64> {
        self.values
    }

    /// The land flags in flat-index order, or `None` when every cell is water.
    pub fn land(&self) -> Option<&[bool]> {
        self.land.as_deref()
    }

    /// True when flat index `i` is a land cell.
    pub fn is_land_index(&self, i: usize) -> bool {
        self.land.as_ref().is_some_and(|l| l[i])
    }

    /// True when `cell` is land (false off the grid's water, and for every cell without a mask).
    pub fn is_land(&self, cell: Cell) -> bool {
        self.grid
            .try_index(cell)
            .is_some_and(|i| self.is_land_index(i))
    }

    /// Cells of land (0 without a mask).
    pub fn land_count(&self) -> usize {
        self.values.len() - self.water_count()
    }

    /// Cells of water (every cell when there is no land).
    pub fn water_count(&self) -> usize {
        self.land
            .as_ref()
            .map_or(self.values.len(), |l| l.iter().filter(|&&b| !b).count())
    }

    /// The value at `cell` (NaN on land).
    ///
    /// # Panics
    /// When `cell` is off the grid (see [`Grid::index`]).
    pub fn at(&self, cell: Cell) -> f64 {
        self.values[self.grid.index(cell)]
    }

    /// The value at `cell`, or `None` when it is off the grid or land.
    pub fn get(&self, cell: Cell) -> Option<f64> {
        self.grid
            .try_index(cell)
            .filter(|&i| !self.is_land_index(i))
            .map(|i| self.values[i])
    }

    /// Smallest and largest value over the water.
    pub fn range(&self) -> (f64, f64) {
        self.values
            .iter()
            .filter(|v| !v.is_nan())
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
