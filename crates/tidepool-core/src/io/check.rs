//! Consistency checks for values that arrive without going through their constructors
//! (deserialised JSON, or public fields set by hand before writing a file).

use crate::{Field, Grid, Sample};

/// Why `grid` cannot hold a field: no cells, too many to count, or a bad spacing or origin.
pub(super) fn grid_problem(grid: &Grid) -> Option<String> {
    if grid.cols == 0 || grid.rows == 0 {
        return Some(format!(
            "grid of {} x {} cells: cols and rows must be at least 1",
            grid.cols, grid.rows
        ));
    }
    if grid.cols.checked_mul(grid.rows).is_none() {
        return Some(format!(
            "grid of {} x {} cells is too large",
            grid.cols, grid.rows
        ));
    }
    if !(grid.spacing_m.is_finite() && grid.spacing_m > 0.0) {
        return Some(format!(
            "grid spacing {} m: expected a finite number above 0",
            grid.spacing_m
        ));
    }
    if !(grid.lon0.is_finite() && grid.lat0.is_finite()) {
        return Some(format!(
            "grid origin ({}, {}): expected finite degrees",
            grid.lon0, grid.lat0
        ));
    }
    None
}

/// Why `field` is inconsistent: a bad grid, a wrong value count or a non-finite value.
pub(super) fn field_problem(field: &Field) -> Option<String> {
    if let Some(p) = grid_problem(&field.grid) {
        return Some(p);
    }
    let grid = &field.grid;
    if field.values.len() != grid.len() {
        return Some(format!(
            "{} values for a grid of {} x {} = {} cells",
            field.values.len(),
            grid.cols,
            grid.rows,
            grid.len()
        ));
    }
    let i = field.values.iter().position(|v| !v.is_finite())?;
    Some(format!(
        "value {} at {} is {}: expected a finite number",
        i,
        grid.cell(i),
        field.values[i]
    ))
}

/// Why `samples` do not fit `grid`: a bad grid, a cell off it or a non-finite value.
pub fn samples_problem(grid: &Grid, samples: &[Sample]) -> Option<String> {
    if let Some(p) = grid_problem(grid) {
        return Some(p);
    }
    samples.iter().enumerate().find_map(|(i, s)| {
        if !grid.contains(s.cell) {
            Some(format!(
                "sample {i}: {} is off the {} x {} grid",
                s.cell, grid.cols, grid.rows
            ))
        } else if !s.value.is_finite() {
            Some(format!(
                "sample {i}: value {} is not a finite number",
                s.value
            ))
        } else {
            None
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Cell;

    #[test]
    fn good_values_pass_and_each_bad_one_is_named() {
        let g = Grid::paper();
        let f = Field::new(g, vec![1.0; g.len()]).unwrap();
        assert_eq!(field_problem(&f), None);
        let mut bad = f.clone();
        bad.values[42] = f64::NAN;
        assert_eq!(
            field_problem(&bad).unwrap(),
            "value 42 at (col 1, row 1) is NaN: expected a finite number"
        );
        bad.values.pop();
        assert!(field_problem(&bad).unwrap().starts_with("860 values"));
        for g in [
            Grid { cols: 0, ..g },
            Grid {
                rows: usize::MAX,
                cols: 3,
                ..g
            },
            Grid {
                spacing_m: 0.0,
                ..g
            },
            Grid {
                spacing_m: f64::INFINITY,
                ..g
            },
            Grid {
                lat0: f64::NAN,
                ..g
            },
        ] {
            assert!(grid_problem(&g).is_some(), "{g:?}");
        }
        let ok = [Sample {
            cell: Cell::new(40, 20),
            value: 3.0,
        }];
        assert_eq!(samples_problem(&g, &ok), None);
        let off = [Sample {
            cell: Cell::new(41, 0),
            value: 3.0,
        }];
        assert_eq!(
            samples_problem(&g, &off).unwrap(),
            "sample 0: (col 41, row 0) is off the 41 x 21 grid"
        );
        let inf = [Sample {
            cell: Cell::new(0, 0),
            value: f64::INFINITY,
        }];
        assert!(samples_problem(&g, &inf).unwrap().contains("not a finite"));
    }
}
