//! Scattered points (a survey's `lon,lat,value` rows, in the columns of a vehicle's log)
//! gridded onto a chosen grid: binned to the nearest cells, each the mean of its points
//! ([`parse_log_csv`]), and every cell without a point filled by V4 in grid units through
//! the binned cells (MATLAB's griddata v4, the study's own interpolant).

use std::path::Path;

use super::log_csv::parse_log_csv;
use super::text::{read_text, source_name};
use crate::reconstruct::{Reconstructor, V4Method};
use crate::{CoordFrame, Error, Field, Grid, Result};

/// A field gridded from points, and how much of it the points themselves gave.
#[derive(Debug, Clone, PartialEq)]
pub struct GriddedPoints {
    /// The field on every cell.
    pub field: Field,
    /// Data rows read.
    pub points: usize,
    /// Cells with at least one point (their value is the points' mean); the others are V4's.
    pub cells_with_points: usize,
}

/// Grids the text of a points file onto `grid`; errors name `source_name` and the line (a
/// point outside the grid's area among them), or say that fewer than two cells have points.
pub fn grid_points_csv(text: &str, grid: &Grid, source: &str) -> Result<GriddedPoints> {
    let binned = parse_log_csv(text, grid, source)?;
    let n = binned.samples.len();
    let mut values = if n == grid.len() {
        vec![0.0; grid.len()]
    } else if n >= 2 {
        V4Method {
            coords: CoordFrame::Grid,
        }
        .reconstruct(&binned.samples, grid)?
        .field
        .into_values()
    } else {
        return Err(Error::parse(
            source,
            0,
            format!("the points fall in {n} cell(s) of the grid: at least 2 are needed"),
        ));
    };
    for s in &binned.samples {
        values[grid.index(s.cell)] = s.value;
    }
    Ok(GriddedPoints {
        field: Field::new(*grid, values)?,
        points: binned.rows,
        cells_with_points: n,
    })
}

/// Reads a points file and grids it onto `grid`.
pub fn read_points_csv(path: &Path, grid: &Grid) -> Result<GriddedPoints> {
    grid_points_csv(&read_text(path)?, grid, &source_name(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{CellSize, Window};
    use crate::{Cell, Sample};

    fn grid() -> Grid {
        "-4.5,48.3,-4.4,48.34"
            .parse::<Window>()
            .unwrap()
            .grid(CellSize::Count { cols: 6, rows: 5 })
            .unwrap()
    }

    #[test]
    fn points_on_every_cell_are_the_field_and_sparse_points_are_filled_by_v4() {
        let g = grid();
        let value = |c: Cell| 3.0 + c.col as f64 - 0.5 * c.row as f64;
        let row = |c: Cell| {
            let [lon, lat] = g.lonlat(c);
            format!("{lon},{lat},{}\n", value(c))
        };
        let full: String = std::iter::once("longitude,latitude,depth\n".to_string())
            .chain(g.cells().map(row))
            .collect();
        let f = grid_points_csv(&full, &g, "p.csv").unwrap();
        assert_eq!((f.points, f.cells_with_points), (30, 30));
        assert!(g.cells().all(|c| (f.field.at(c) - value(c)).abs() < 1e-12));
        // Every third cell: those keep their value, the rest are V4 through them.
        let some: Vec<Cell> = g.cells().step_by(3).collect();
        let sparse: String = std::iter::once("lon,lat,v\n".to_string())
            .chain(some.iter().map(|c| row(*c)))
            .collect();
        let f = grid_points_csv(&sparse, &g, "p.csv").unwrap();
        assert_eq!(f.cells_with_points, 10);
        let samples: Vec<Sample> = some
            .iter()
            .map(|&cell| Sample {
                cell,
                value: value(cell),
            })
            .collect();
        let v4 = V4Method {
            coords: CoordFrame::Grid,
        }
        .reconstruct(&samples, &g)
        .unwrap();
        for c in g.cells() {
            let want = if some.contains(&c) {
                value(c)
            } else {
                v4.field.at(c)
            };
            assert_eq!(f.field.at(c), want, "{c}");
        }
        let one = format!("lon,lat,v\n{}", row(Cell::new(1, 1)));
        let e = grid_points_csv(&one, &g, "p.csv").unwrap_err().to_string();
        assert!(e.contains("at least 2 are needed"), "{e}");
    }
}
