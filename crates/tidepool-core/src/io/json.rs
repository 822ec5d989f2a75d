//! A JSON form of fields and samples (the serde derives of `Field` and `Sample`). A field's
//! deserialiser runs its constructor's checks; a land cell's value is `null`. Samples are
//! checked against their grid here.

use std::path::Path;

use super::check::samples_problem;
use super::text::{read_text, source_name, write_text};
use crate::{Error, Field, Grid, Result, Sample};

/// A field from JSON text; a syntax or consistency error (value count, non-finite value,
/// bad grid) names serde_json's line and column.
pub fn parse_field_json(text: &str, source_name: &str) -> Result<Field> {
    serde_json::from_str(text).map_err(|e| json_error(source_name, &e))
}

/// The JSON text of `field`, pretty-printed (one value per line, so line numbers are useful).
pub fn field_json(field: &Field) -> String {
    // serde_json fails only on non-string map keys or failing Serialize impls; Field has neither.
    serde_json::to_string_pretty(field).expect("a Field always serialises")
}

/// Reads a field JSON file.
pub fn read_field_json(path: &Path) -> Result<Field> {
    parse_field_json(&read_text(path)?, &source_name(path))
}

/// Writes a field JSON file.
pub fn write_field_json(path: &Path, field: &Field) -> Result<()> {
    write_text(path, &field_json(field))
}

/// Samples (a JSON array of `{"cell": {"col", "row"}, "value"}`), checked against `grid`.
pub fn parse_samples_json(text: &str, grid: &Grid, source_name: &str) -> Result<Vec<Sample>> {
    let samples: Vec<Sample> =
        serde_json::from_str(text).map_err(|e| json_error(source_name, &e))?;
    match samples_problem(grid, &samples) {
        Some(p) => Err(Error::parse(source_name, 0, p)),
        None => Ok(samples),
    }
}

/// The JSON text of `samples`, pretty-printed.
pub fn samples_json(samples: &[Sample]) -> String {
    // As for fields: nothing in a Sample can fail to serialise.
    serde_json::to_string_pretty(samples).expect("samples always serialise")
}

/// Reads a samples JSON file, checked against `grid`.
pub fn read_samples_json(path: &Path, grid: &Grid) -> Result<Vec<Sample>> {
    parse_samples_json(&read_text(path)?, grid, &source_name(path))
}

/// Writes a samples JSON file; refuses samples that could not be read back.
pub fn write_samples_json(path: &Path, grid: &Grid, samples: &[Sample]) -> Result<()> {
    if let Some(p) = samples_problem(grid, samples) {
        return Err(Error::invalid("samples", p));
    }
    write_text(path, &samples_json(samples))
}

/// A parse error at serde_json's line, with its column moved from the end of the message
/// to the front (the line is already in the error's own prefix).
pub(super) fn json_error(source_name: &str, e: &serde_json::Error) -> Error {
    let full = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    let message = full.strip_suffix(&suffix).unwrap_or(&full);
    Error::parse(
        source_name,
        e.line(),
        format!("column {}: {message}", e.column()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Cell;

    #[test]
    fn fields_and_samples_round_trip_bit_exactly() {
        let g = Grid::paper();
        let values: Vec<f64> = (0..g.len())
            .map(|i| (i as f64).sqrt() * 0.1 - 1.0 / 3.0)
            .collect();
        let f = Field::new(g, values).unwrap();
        let back = parse_field_json(&field_json(&f), "f.json").unwrap();
        assert_eq!(back, f);
        let s = vec![Sample {
            cell: Cell::new(3, 4),
            value: 0.1 + 0.2,
        }];
        assert_eq!(
            parse_samples_json(&samples_json(&s), &g, "s.json").unwrap(),
            s
        );
    }

    #[test]
    fn syntax_errors_carry_line_and_column() {
        let text = "{\n  \"grid\": {\"cols\": 1, \"rows\": 1, \"spacing_m\": 10,\n  \"lon0\": 0, \"lat0\": 0},\n  \"values\": [1.0,]\n}";
        let e = parse_field_json(text, "f.json").unwrap_err().to_string();
        assert_eq!(e, "f.json:4: column 18: trailing comma");
        let e = parse_field_json("{\"values\": null}", "f.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("f.json:1: column 15: invalid type: null"),
            "{e}"
        );
        let e = parse_samples_json(
            "[{\"cell\": {\"col\": 1}, \"value\": 2}]",
            &Grid::paper(),
            "s.json",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("s.json:1: column "), "{e}");
        assert!(e.contains("missing field `row`"), "{e}");
    }

    #[test]
    fn inconsistent_values_are_rejected() {
        let grid = |cols: usize, spacing: f64| {
            format!(
                "{{\"cols\": {cols}, \"rows\": 1, \"spacing_m\": {spacing}, \"lon0\": 0, \"lat0\": 0}}"
            )
        };
        let field = |g: String, v: &str| format!("{{\"grid\": {g}, \"values\": [{v}]}}");
        let err = |text: String| parse_field_json(&text, "f.json").unwrap_err().to_string();
        // The constructors' checks run while deserialising.
        let e = err(field(grid(2, 10.0), "1"));
        assert!(
            e.starts_with("f.json:") && e.contains("1 values for a grid of 2 cells"),
            "{e}"
        );
        assert!(err(field(grid(0, 10.0), "")).contains("cols and rows must be at least 1"));
        assert!(err(field(grid(1, -1.0), "1")).contains("spacing -1 m"));
        assert!(err(field(grid(1, 10.0), "1e999")).starts_with("f.json:1: column"));
        assert!(parse_field_json(&field(grid(1, 10.0), "1"), "f.json").is_ok());
        let off = "[{\"cell\": {\"col\": 41, \"row\": 0}, \"value\": 2}]";
        let e = parse_samples_json(off, &Grid::paper(), "s.json")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "s.json:0: sample 0: (col 41, row 0) is off the 41 x 21 grid"
        );
    }
}
