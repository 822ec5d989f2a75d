//! The original sample file (human or robot): one header line, then `lon,lat,value` per
//! sampled cell in collection order (SPEC.md, "The world").

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;

use super::check::samples_problem;
use super::text::{numbered_lines, parse_row, quote, read_text, source_name, write_text};
use crate::{Cell, Error, Grid, Result, Sample};

/// The header line of a sample file, exactly as the original study writes it.
pub const SAMPLES_HEADER: &str = "Longitude,Latitude,Total Water Column (m)";

const SAMPLE_NAMES: [&str; 3] = ["longitude", "latitude", "value"];

/// Samples from the text of a sample file, each point mapped to its cell of `grid`;
/// errors name `source_name` and the 1-based line.
pub fn parse_samples_csv(text: &str, grid: &Grid, source_name: &str) -> Result<Vec<Sample>> {
    let lines = numbered_lines(text);
    let Some(&(first_no, first)) = lines.first() else {
        return Err(Error::parse(
            source_name,
            1,
            format!("empty file: expected the header line {SAMPLES_HEADER}"),
        ));
    };
    // Spaces around the commas are tolerated; the names themselves must match exactly.
    let names: Vec<&str> = first.split(',').map(str::trim).collect();
    if names != SAMPLES_HEADER.split(',').collect::<Vec<_>>() {
        return Err(Error::parse(
            source_name,
            first_no,
            format!(
                "expected the header line {SAMPLES_HEADER}, found {}",
                quote(first)
            ),
        ));
    }
    lines[1..]
        .iter()
        .map(|&(no, line)| {
            let [lon, lat, value] = parse_row(source_name, no, line, SAMPLE_NAMES)?;
            let cell = grid.cell_at_lonlat(lon, lat).ok_or_else(|| {
                Error::parse(
                    source_name,
                    no,
                    format!(
                        "longitude {lon}, latitude {lat} is not a cell centre of the \
                         {} x {} grid (within a tenth of a cell)",
                        grid.cols(),
                        grid.rows()
                    ),
                )
            })?;
            Ok(Sample { cell, value })
        })
        .collect()
}

/// The text of a sample file for `samples` on `grid`, in the given order.
pub fn samples_csv(grid: &Grid, samples: &[Sample]) -> String {
    let mut out = format!("{SAMPLES_HEADER}\n");
    for s in samples {
        let [lon, lat] = grid.lonlat(s.cell);
        // Writing to a String cannot fail.
        let _ = writeln!(out, "{lon},{lat},{}", s.value);
    }
    out
}

/// Reads a sample file, mapping its points to cells of `grid`.
pub fn read_samples_csv(path: &Path, grid: &Grid) -> Result<Vec<Sample>> {
    parse_samples_csv(&read_text(path)?, grid, &source_name(path))
}

/// Writes a sample file; refuses samples that could not be read back (off the grid, NaN).
pub fn write_samples_csv(path: &Path, grid: &Grid, samples: &[Sample]) -> Result<()> {
    if let Some(p) = samples_problem(grid, samples) {
        return Err(Error::invalid("samples", p));
    }
    write_text(path, &samples_csv(grid, samples))
}

/// Cells sampled more than once, each listed once, in the order of their second visit
/// (files may repeat a cell; V4 merges repeats, so callers may want to warn about them).
pub fn duplicate_cells(samples: &[Sample]) -> Vec<Cell> {
    let mut seen = HashSet::new();
    let mut reported = HashSet::new();
    samples
        .iter()
        .filter(|s| !seen.insert(s.cell) && reported.insert(s.cell))
        .map(|s| s.cell)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(col: usize, row: usize, value: f64) -> Sample {
        Sample {
            cell: Cell::new(col, row),
            value,
        }
    }

    #[test]
    fn samples_round_trip_in_order_with_duplicates() {
        let g = Grid::paper();
        let s = vec![
            sample(0, 20, 1.25),
            sample(40, 0, -0.0),
            sample(0, 20, 1e-300),
            sample(7, 3, 19.9),
        ];
        let text = samples_csv(&g, &s);
        assert!(text.starts_with("Longitude,Latitude,Total Water Column (m)\n-118.5,"));
        let back = parse_samples_csv(&text, &g, "s.csv").unwrap();
        assert_eq!(back.len(), s.len());
        for (a, b) in back.iter().zip(&s) {
            assert_eq!(a.cell, b.cell);
            assert_eq!(a.value.to_bits(), b.value.to_bits());
        }
        assert_eq!(duplicate_cells(&back), vec![Cell::new(0, 20)]);
        assert!(
            parse_samples_csv(SAMPLES_HEADER, &g, "s")
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn duplicates_are_listed_once_in_order_of_second_visit() {
        let s = [
            sample(1, 1, 0.0),
            sample(2, 2, 0.0),
            sample(2, 2, 1.0),
            sample(1, 1, 2.0),
            sample(2, 2, 3.0),
        ];
        assert_eq!(duplicate_cells(&s), vec![Cell::new(2, 2), Cell::new(1, 1)]);
        assert!(duplicate_cells(&[]).is_empty());
    }

    #[test]
    fn bad_files_name_the_line() {
        let g = Grid::paper();
        let err = |text: &str| {
            parse_samples_csv(text, &g, "s.csv")
                .unwrap_err()
                .to_string()
        };
        assert!(err("").starts_with("s.csv:1: empty file"));
        assert!(
            err("longitude,latitude,Total Water Column (m)\n")
                .starts_with("s.csv:1: expected the header")
        );
        assert!(err("-118.5,34.086,1\n").starts_with("s.csv:1: expected the header"));
        let head = format!("{SAMPLES_HEADER}\n-118.5,34.086,1\n");
        assert!(err(&format!("{head}-118.6,34.086,1\n")).starts_with("s.csv:3: longitude -118.6"));
        assert!(err(&format!("{head}-118.5,34.086,x\n")).starts_with("s.csv:3: column 3 (value)"));
        assert!(
            err(&format!("{head}-118.5,34.086,NaN\n"))
                .contains("s.csv:3: column 3 (value): expected a finite")
        );
        assert!(err(&format!("{head}-118.5,34.086\n")).starts_with("s.csv:3: expected 3 columns"));
        assert!(
            parse_samples_csv(" Longitude , Latitude,Total Water Column (m) \r\n", &g, "s").is_ok()
        );
    }

    #[test]
    fn writing_refuses_what_cannot_be_read_back() {
        let g = Grid::paper();
        let path = std::env::temp_dir().join("tidepool-io-never-written.csv");
        let e = write_samples_csv(&path, &g, &[sample(41, 0, 1.0)]).unwrap_err();
        assert!(matches!(e, Error::Invalid { .. }), "{e}");
        assert!(!path.exists());
    }
}
