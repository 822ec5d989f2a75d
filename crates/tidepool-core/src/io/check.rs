//! Consistency checks for samples that arrive without going through a constructor
//! (deserialised JSON, sample lists built by hand). Grids and fields check themselves
//! ([`Grid::new`], [`Field::new`], and their deserialisers).

use crate::{Grid, Sample};

/// Why `samples` do not fit `grid`: a cell off it or a non-finite value.
pub fn samples_problem(grid: &Grid, samples: &[Sample]) -> Option<String> {
    samples.iter().enumerate().find_map(|(i, s)| {
        if !grid.contains(s.cell) {
            Some(format!(
                "sample {i}: {} is off the {} x {} grid",
                s.cell,
                grid.cols(),
                grid.rows()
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
    use crate::{Cell, Error, Field};

    #[test]
    fn bad_grids_and_fields_cannot_be_made_and_each_bad_sample_is_named() {
        let g = Grid::paper();
        for bad in [
            Grid::new(0, 21, 10.0, 0.0, 0.0),
            Grid::new(usize::MAX, 3, 10.0, 0.0, 0.0),
            Grid::new(41, 21, 0.0, 0.0, 0.0),
            Grid::new(41, 21, f64::INFINITY, 0.0, 0.0),
            Grid::new(41, 21, 10.0, 0.0, f64::NAN),
        ] {
            assert!(
                matches!(bad, Err(Error::Invalid { ref field, .. }) if field == "grid"),
                "{bad:?}"
            );
        }
        let mut values = vec![1.0; g.len()];
        values[42] = f64::NAN;
        let e = Field::new(g, values).unwrap_err().to_string();
        assert!(e.contains("(col 1, row 1)") && e.contains("NaN"), "{e}");
        assert!(
            Field::new(g, vec![1.0; 860])
                .unwrap_err()
                .to_string()
                .contains("860 values")
        );
        // Deserialising goes through the same checks.
        let json = serde_json::to_string(&g)
            .unwrap()
            .replace("\"cols\":41", "\"cols\":0");
        assert!(serde_json::from_str::<Grid>(&json).is_err(), "{json}");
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
