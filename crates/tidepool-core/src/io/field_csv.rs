//! The original field file: a CSV with 3 header lines, then `longitude,latitude,value` per
//! cell, longitude varying fastest and latitude increasing (SPEC.md, "The world").
//!
//! Written header (the reader accepts any 3 header lines that are not data rows):
//! ```text
//! Tidepool field
//! cols=41,rows=21,spacing_m=10,lon0=-118.5,lat0=34.086
//! Longitude,Latitude,Value
//! ```
//! That is the header of a grid of square cells in the paper's metric (the original world);
//! any other grid declares its cells and its metric on line 2:
//! ```text
//! cols=201,rows=101,dx_m=12.5,dy_m=10,lon0=-4.2,lat0=48.3,lon_deg_m=74102.3,lat_deg_m=111219.6
//! ```
//! Without `dx_m`/`dy_m` the grid is inferred from the coordinates alone (square cells, in
//! the paper's metric unless line 2 gives another), so files of the original study read too;
//! when line 2 has the `cols=...` form written here, the shape it declares is checked as well
//! (that catches a file cut short at the end of a latitude row). With them, the declared
//! grid is the grid and every row must sit on its cell.
//!
//! Land (no-data) cells have an empty value (an estimate file: empty mean and variance),
//! and line 2 then says how many there are, `land=N`, so that a blank cell nobody meant as
//! land is an error rather than a hole:
//! ```text
//! cols=3,rows=2,dx_m=1000,dy_m=1000,lon0=-125,lat0=48,lon_deg_m=74600.1,lat_deg_m=111180.3,land=1
//! -125,48,
//! ```
//!
//! Coordinates and values are written with `{}` (shortest exact f64), so a field reads back
//! bit-exactly whenever its spacing is a whole number of micrometres (the reader rounds the
//! inferred spacing to 1e-6 m, which also absorbs the 10-decimal rounding of original files).
//! A one-cell file has no step to infer a spacing from and needs `spacing_m=` on line 2.

use std::fmt::Write as _;
use std::path::Path;

use super::text::{
    looks_like_data, numbered_lines, parse_row, quote, read_text, source_name, write_text,
};
use crate::grid::Metric;
use crate::{Error, Field, Grid, Result};

/// Line 1 of a written field file.
pub const FIELD_TITLE: &str = "Tidepool field";
/// Line 1 of a written estimate file (a field with its variance).
pub const ESTIMATE_TITLE: &str = "Tidepool estimate";
/// Line 3 of a written field file.
pub const FIELD_COLUMNS: &str = "Longitude,Latitude,Value";
/// Line 3 of a written estimate file.
pub const ESTIMATE_COLUMNS: &str = "Longitude,Latitude,Mean,Variance";
/// Number of header lines before the first data row.
pub const FIELD_HEADER_LINES: usize = 3;

const FIELD_NAMES: [&str; 3] = ["longitude", "latitude", "value"];
const ESTIMATE_NAMES: [&str; 4] = ["longitude", "latitude", "mean", "variance"];

/// A field from the text of a field file; errors name `source_name` and the 1-based line.
pub fn parse_field_csv(text: &str, source_name: &str) -> Result<Field> {
    let (grid, rows, land) = parse_layout(text, source_name, FIELD_NAMES)?;
    let values = rows.iter().map(|r| r[2]).collect();
    Field::with_land(grid, values, land).map_err(|e| Error::parse(source_name, 0, e.to_string()))
}

/// The text of a field file for `field` (values and coordinates round-trip exactly).
pub fn field_csv(field: &Field) -> String {
    let mut out = header(FIELD_TITLE, field, FIELD_COLUMNS);
    for (i, (cell, v)) in field.grid().cells().zip(field.values()).enumerate() {
        let [lon, lat] = field.grid().lonlat(cell);
        // Writing to a String cannot fail.
        let _ = if field.is_land_index(i) {
            writeln!(out, "{lon},{lat},")
        } else {
            writeln!(out, "{lon},{lat},{v}")
        };
    }
    out
}

/// Reads a field file.
pub fn read_field_csv(path: &Path) -> Result<Field> {
    parse_field_csv(&read_text(path)?, &source_name(path))
}

/// Writes a field file.
pub fn write_field_csv(path: &Path, field: &Field) -> Result<()> {
    write_text(path, &field_csv(field))
}

/// An estimate (mean field and per-cell variance) from the text of an estimate file.
pub fn parse_field_csv_with_variance(text: &str, source_name: &str) -> Result<(Field, Vec<f64>)> {
    let (grid, rows, land) = parse_layout(text, source_name, ESTIMATE_NAMES)?;
    if let Some(i) = rows.iter().position(|r| r[3] < 0.0) {
        return Err(Error::parse(
            source_name,
            line_of(i),
            format!(
                "column 4 (variance): expected a number >= 0, found {}",
                rows[i][3]
            ),
        ));
    }
    let values = rows.iter().map(|r| r[2]).collect();
    let var = rows.iter().map(|r| r[3]).collect();
    let field = Field::with_land(grid, values, land)
        .map_err(|e| Error::parse(source_name, 0, e.to_string()))?;
    Ok((field, var))
}

/// The text of an estimate file: the field file layout with a fourth column, the variance
/// (`tidepool reconstruct --method gp` writes it); errors when `var` has the wrong length.
pub fn field_csv_with_variance(field: &Field, var: &[f64]) -> Result<String> {
    if var.len() != field.values().len() {
        return Err(Error::invalid(
            "variance",
            format!(
                "{} variances for {} values",
                var.len(),
                field.values().len()
            ),
        ));
    }
    let mut out = header(ESTIMATE_TITLE, field, ESTIMATE_COLUMNS);
    for (i, ((cell, v), s2)) in field
        .grid()
        .cells()
        .zip(field.values())
        .zip(var)
        .enumerate()
    {
        let [lon, lat] = field.grid().lonlat(cell);
        // Writing to a String cannot fail.
        let _ = if field.is_land_index(i) {
            writeln!(out, "{lon},{lat},,")
        } else {
            writeln!(out, "{lon},{lat},{v},{s2}")
        };
    }
    Ok(out)
}

/// Reads an estimate file.
pub fn read_field_csv_with_variance(path: &Path) -> Result<(Field, Vec<f64>)> {
    parse_field_csv_with_variance(&read_text(path)?, &source_name(path))
}

/// Writes an estimate file; refuses values that could not be read back.
pub fn write_field_csv_with_variance(path: &Path, field: &Field, var: &[f64]) -> Result<()> {
    if let Some(i) =
        (0..var.len()).find(|&i| !(field.is_land_index(i) || var[i].is_finite() && var[i] >= 0.0))
    {
        return Err(Error::invalid(
            "variance",
            format!("variance {i} is {}: expected a finite number >= 0", var[i]),
        ));
    }
    write_text(path, &field_csv_with_variance(field, var)?)
}

/// The three header lines: the original world's form for square cells in the paper's
/// metric, else the cells and the metric declared; `land=N` at the end of line 2 when the
/// field has land.
fn header(title: &str, field: &Field, columns: &str) -> String {
    let grid = field.grid();
    let (cols, rows, lon0, lat0) = (grid.cols(), grid.rows(), grid.lon0(), grid.lat0());
    let land = match field.land() {
        Some(_) => format!(",land={}", field.land_count()),
        None => String::new(),
    };
    if grid.is_paper_kind() {
        let spacing = grid.dx_m();
        return format!(
            "{title}\ncols={cols},rows={rows},spacing_m={spacing},lon0={lon0},lat0={lat0}{land}\n\
             {columns}\n"
        );
    }
    let m = grid.metric();
    format!(
        "{title}\ncols={cols},rows={rows},dx_m={},dy_m={},lon0={lon0},lat0={lat0},\
         lon_deg_m={},lat_deg_m={}{land}\n{columns}\n",
        grid.dx_m(),
        grid.dy_m(),
        m.lon_deg_m,
        m.lat_deg_m
    )
}

/// The 1-based line of data row `i`: data rows cannot be blank, so none are skipped.
fn line_of(i: usize) -> usize {
    FIELD_HEADER_LINES + 1 + i
}

/// The grid shape a `cols=...` line 2 declares; all `None` for any other line 2.
#[derive(Debug, Default, PartialEq)]
struct Declared {
    cols: Option<usize>,
    rows: Option<usize>,
    spacing_m: Option<f64>,
    dx_m: Option<f64>,
    dy_m: Option<f64>,
    lon0: Option<f64>,
    lat0: Option<f64>,
    lon_deg_m: Option<f64>,
    lat_deg_m: Option<f64>,
    land: Option<usize>,
}

fn parse_declared(source: &str, line_no: usize, line: &str) -> Result<Declared> {
    let mut d = Declared::default();
    // A header in another style says nothing this reader can check.
    if !line.trim_start().starts_with("cols=") {
        return Ok(d);
    }
    for part in line.split(',') {
        let Some((key, value)) = part.split_once('=') else {
            continue;
        };
        let (key, value) = (key.trim(), value.trim());
        let bad = |what: &str| {
            Error::parse(
                source,
                line_no,
                format!("{key}: expected {what}, found {}", quote(value)),
            )
        };
        match key {
            "cols" => d.cols = Some(value.parse().map_err(|_| bad("a whole number"))?),
            "rows" => d.rows = Some(value.parse().map_err(|_| bad("a whole number"))?),
            "land" => d.land = Some(value.parse().map_err(|_| bad("a whole number"))?),
            "spacing_m" | "dx_m" | "dy_m" | "lon0" | "lat0" | "lon_deg_m" | "lat_deg_m" => {
                let v: f64 = value.parse().map_err(|_| bad("a number"))?;
                let slot = match key {
                    "spacing_m" => &mut d.spacing_m,
                    "dx_m" => &mut d.dx_m,
                    "dy_m" => &mut d.dy_m,
                    "lon0" => &mut d.lon0,
                    "lat0" => &mut d.lat0,
                    "lon_deg_m" => &mut d.lon_deg_m,
                    _ => &mut d.lat_deg_m,
                };
                *slot = Some(v);
            }
            _ => {}
        }
    }
    Ok(d)
}

impl Declared {
    /// The metric line 2 declares (the paper's when it declares none).
    fn metric(&self, source: &str, line_no: usize) -> Result<Metric> {
        let m = match (self.lon_deg_m, self.lat_deg_m) {
            (None, None) => return Ok(Metric::PAPER),
            (Some(lon_deg_m), Some(lat_deg_m)) => Metric {
                lon_deg_m,
                lat_deg_m,
            },
            _ => {
                return Err(Error::parse(
                    source,
                    line_no,
                    "give both lon_deg_m and lat_deg_m, or neither (the paper's metric)",
                ));
            }
        };
        m.check()
            .map_err(|e| Error::parse(source, line_no, e.to_string()))?;
        Ok(m)
    }

    /// The grid line 2 declares in full (`dx_m` and `dy_m` with the shape), if it does; the
    /// origin, when not declared, is the first row's point.
    fn grid(&self, source: &str, line_no: usize, first: [f64; 2]) -> Result<Option<Grid>> {
        let bad = |m: &str| Err(Error::parse(source, line_no, m.to_string()));
        let (dx, dy) = match (self.dx_m, self.dy_m) {
            (None, None) => return Ok(None),
            (Some(dx), Some(dy)) => (dx, dy),
            _ => return bad("give both dx_m and dy_m, or spacing_m for square cells"),
        };
        if self.spacing_m.is_some() {
            return bad("give spacing_m or dx_m and dy_m, not both");
        }
        let (Some(cols), Some(rows)) = (self.cols, self.rows) else {
            return bad("a grid declared with dx_m and dy_m also needs cols and rows");
        };
        let metric = self.metric(source, line_no)?;
        let (lon0, lat0) = (self.lon0.unwrap_or(first[0]), self.lat0.unwrap_or(first[1]));
        Grid::with_metric(cols, rows, [dx, dy], lon0, lat0, metric)
            .map(Some)
            .map_err(|e| Error::parse(source, line_no, e.to_string()))
    }
}

/// The grid, the data rows and the land flags of a field-layout file with `N` columns
/// called `names` (a land row has its coordinates and every other column empty; its values
/// are NaN here).
fn parse_layout<const N: usize>(
    text: &str,
    source: &str,
    names: [&str; N],
) -> Result<(Grid, Vec<[f64; N]>, Vec<bool>)> {
    let lines = numbered_lines(text);
    if lines.is_empty() {
        return Err(Error::parse(
            source,
            1,
            "empty file: expected 3 header lines, then one row per cell",
        ));
    }
    for &(no, line) in lines.iter().take(FIELD_HEADER_LINES) {
        if looks_like_data(line) {
            return Err(Error::parse(
                source,
                no,
                format!("expected 3 header lines, but line {no} is a data row"),
            ));
        }
    }
    if lines.len() <= FIELD_HEADER_LINES {
        return Err(Error::parse(
            source,
            lines.len() + 1,
            format!(
                "file ends after {} lines: expected 3 header lines, then one row per cell",
                lines.len()
            ),
        ));
    }
    let declared = parse_declared(source, lines[1].0, lines[1].1)?;
    let mut land = Vec::new();
    let rows = lines[FIELD_HEADER_LINES..]
        .iter()
        .map(|&(no, line)| {
            let is_land = is_land_row(line, N);
            land.push(is_land);
            if !is_land {
                return parse_row(source, no, line, names);
            }
            if declared.land.is_none() {
                return Err(Error::parse(
                    source,
                    no,
                    format!(
                        "column 3 ({}) is empty: a land cell needs land=N (the number of land \
                         cells) on line 2",
                        names[2]
                    ),
                ));
            }
            // The coordinates with placeholders for the empty columns.
            let head: Vec<&str> = line.split(',').take(2).collect();
            let filled = format!("{},{}{}", head[0], head[1], ",0".repeat(N - 2));
            let mut row = parse_row(source, no, &filled, names)?;
            row[2..].fill(f64::NAN);
            Ok(row)
        })
        .collect::<Result<Vec<_>>>()?;
    let found_land = land.iter().filter(|&&l| l).count();
    if let Some(want) = declared.land.filter(|&n| n != found_land) {
        return Err(Error::parse(
            source,
            lines[1].0,
            format!("line 2 says land={want}, but {found_land} rows have no value"),
        ));
    }
    let first = [rows[0][0], rows[0][1]];
    let (grid, inferred) = match declared.grid(source, lines[1].0, first)? {
        Some(g) => (g, false),
        None => {
            let metric = declared.metric(source, lines[1].0)?;
            (infer_grid(source, &rows, declared.spacing_m, metric)?, true)
        }
    };
    let n = rows.len();

    if let Some(cols) = declared.cols.filter(|&c| c != grid.cols()) {
        return Err(Error::parse(
            source,
            line_of(cols.min(grid.cols()).min(n)),
            format!(
                "line 2 says cols={cols}, but latitude changes after {} longitudes",
                grid.cols()
            ),
        ));
    }
    for (i, r) in rows.iter().enumerate() {
        let want = grid.cell(i);
        let got = grid.cell_at_lonlat(r[0], r[1]);
        if got != Some(want) {
            let [lon, lat] = grid.lonlat(want);
            let found = match got {
                Some(c) => format!("the point of cell {c}"),
                None => "a point off the grid".to_string(),
            };
            return Err(Error::parse(
                source,
                line_of(i),
                format!(
                    "expected cell {want} at longitude {lon}, latitude {lat} (longitude \
                     varying fastest, latitude increasing), found {found} \
                     (longitude {}, latitude {})",
                    r[0], r[1]
                ),
            ));
        }
    }
    let partial = n % grid.cols();
    if partial != 0 {
        return Err(Error::parse(
            source,
            line_of(n),
            format!(
                "file ends part-way through latitude row {} ({partial} of {} cells): \
                 expected {} more rows",
                grid.rows() - 1,
                grid.cols(),
                grid.cols() - partial
            ),
        ));
    }
    let found_rows = n / grid.cols();
    if let Some(want) = declared.rows.filter(|&r| r != found_rows) {
        return Err(Error::parse(
            source,
            line_of(want.min(found_rows) * grid.cols()),
            format!(
                "line 2 says rows={want}, found {found_rows} latitude rows of {} cells",
                grid.cols()
            ),
        ));
    }
    let off = |s: &f64| !s.is_finite() || (s - grid.dx_m()).abs() > 1e-6;
    if let Some(s) = declared.spacing_m.filter(off).filter(|_| inferred) {
        return Err(Error::parse(
            source,
            lines[1].0,
            format!(
                "line 2 says spacing_m={s}, but the cells are {} m apart",
                grid.dx_m()
            ),
        ));
    }
    Ok((grid, rows, land))
}

/// True when `line` is a land row: `N` columns, the two coordinates given and the rest empty.
fn is_land_row(line: &str, n: usize) -> bool {
    let parts: Vec<&str> = line.split(',').map(str::trim).collect();
    parts.len() == n
        && !parts[0].is_empty()
        && !parts[1].is_empty()
        && parts[2..].iter().all(|p| p.is_empty())
}

/// The grid the coordinates describe: origin from the first row, columns from where the
/// latitude first changes, spacing (rounded to 1e-6 m) from the longitude steps.
fn infer_grid<const N: usize>(
    source: &str,
    rows: &[[f64; N]],
    declared_spacing: Option<f64>,
    metric: Metric,
) -> Result<Grid> {
    let (lon0, lat0) = (rows[0][0], rows[0][1]);
    let (raw, cols) = match rows.get(1) {
        None => {
            let s = declared_spacing.ok_or_else(|| {
                Error::parse(
                    source,
                    line_of(1),
                    "only one data row: the grid spacing needs a second cell \
                     (or spacing_m= on line 2)",
                )
            })?;
            (s, 1)
        }
        Some(second) => {
            let east = (second[0] - lon0) * metric.lon_deg_m;
            let north = (second[1] - lat0) * metric.lat_deg_m;
            let step = if east.abs() >= north.abs() {
                east
            } else {
                north
            };
            if !(step.is_finite() && step > 0.0) {
                return Err(Error::parse(
                    source,
                    line_of(1),
                    "expected the second cell east of the first (longitude increasing \
                     along a latitude row) or, on a one-column grid, north of it",
                ));
            }
            let cols = count_first_row(rows, step, metric);
            // The span of many cells averages away the rounding of printed coordinates
            // (10 decimals in the original files), unless a bad row makes it disagree.
            let span = if cols >= 2 {
                (rows[cols - 1][0] - lon0) * metric.lon_deg_m / (cols - 1) as f64
            } else {
                (rows[rows.len() - 1][1] - lat0) * metric.lat_deg_m / (rows.len() - 1) as f64
            };
            let raw = if (span - step).abs() <= step * 1e-3 {
                span
            } else {
                step
            };
            (raw, cols)
        }
    };
    let spacing_m = (raw * 1e6).round() / 1e6;
    if !(spacing_m.is_finite() && spacing_m > 0.0) {
        return Err(Error::parse(
            source,
            line_of(1),
            format!("grid spacing {raw} m: expected a finite number above 0 at 1e-6 m"),
        ));
    }
    let cell = [spacing_m, spacing_m];
    Grid::with_metric(cols, rows.len().div_ceil(cols), cell, lon0, lat0, metric)
        .map_err(|e| Error::parse(source, line_of(1), e.to_string()))
}

/// How many leading rows share the first latitude (within half a cell of `step` metres).
fn count_first_row<const N: usize>(rows: &[[f64; N]], step: f64, metric: Metric) -> usize {
    let lat0 = rows[0][1];
    rows.iter()
        .take_while(|r| ((r[1] - lat0) * metric.lat_deg_m).abs() < step / 2.0)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;
    use rand::Rng as _;

    fn random_field(grid: Grid, seed: u64) -> Field {
        let mut rng = stream(seed, "io-test", 0);
        let values = (0..grid.len())
            .map(|_| rng.random_range(-5.0..25.0))
            .collect();
        Field::new(grid, values).unwrap()
    }

    fn err(text: &str) -> String {
        parse_field_csv(text, "f.csv").unwrap_err().to_string()
    }

    /// A 3 x 2 field file in the original style: a foreign header, 10-decimal coordinates.
    const ORIGINAL_STYLE: &str = "Scenario 1\nsynthetic, 3 x 2\nLongitude,Latitude,Value\n\
        -118.5000000000,34.0860000000,1\n-118.4998916426,34.0860000000,2\n\
        -118.4997832852,34.0860000000,3\n-118.5000000000,34.0860901518,4\n\
        -118.4998916426,34.0860901518,5\n-118.4997832852,34.0860901518,6\n";

    #[test]
    fn paper_field_round_trips_bit_exactly_with_the_documented_header() {
        let f = random_field(Grid::paper(), 1);
        let text = field_csv(&f);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("Tidepool field"));
        assert_eq!(
            lines.next(),
            Some("cols=41,rows=21,spacing_m=10,lon0=-118.5,lat0=34.086")
        );
        assert_eq!(lines.next(), Some("Longitude,Latitude,Value"));
        assert_eq!(text.lines().count(), 3 + 861);
        let back = parse_field_csv(&text, "f.csv").unwrap();
        assert_eq!(*back.grid(), Grid::paper());
        let bits = |f: &Field| f.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&f));
    }

    #[test]
    fn original_style_files_read_and_a_wide_one_gets_the_exact_spacing() {
        let f = parse_field_csv(ORIGINAL_STYLE, "o.csv").unwrap();
        assert_eq!(
            (
                f.grid().cols(),
                f.grid().rows(),
                f.grid().lon0(),
                f.grid().lat0()
            ),
            (3, 2, -118.5, 34.086)
        );
        // Three 10-decimal longitudes only pin the spacing to a few micrometres.
        assert!((f.grid().dx_m() - 10.0).abs() < 5e-6, "{}", f.grid().dx_m());
        assert_eq!(f.values(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let spaced = ORIGINAL_STYLE.replace(',', " , ").replace('\n', " \r\n") + "\n\n";
        assert_eq!(parse_field_csv(&spaced, "o.csv").unwrap(), f);
        // Across the paper grid's 41 columns the rounding averages out below 1e-6 m.
        let g = Grid::paper();
        let mut text = String::from("Scenario 1\n41 x 21\nLongitude,Latitude,Value\n");
        for c in g.cells() {
            let [lon, lat] = g.lonlat(c);
            text += &format!("{lon:.10},{lat:.10},{}\n", g.index(c));
        }
        let f = parse_field_csv(&text, "o.csv").unwrap();
        assert_eq!(*f.grid(), g);
        assert_eq!(f.values()[860], 860.0);
    }

    #[test]
    fn one_column_and_one_cell_grids_read() {
        let g = Grid::new(1, 4, 2.5, -118.5, 34.086).unwrap();
        let f = random_field(g, 2);
        assert_eq!(parse_field_csv(&field_csv(&f), "f").unwrap(), f);
        let one = Field::new(Grid::new(1, 1, 2.5, -118.5, 34.086).unwrap(), vec![7.0]).unwrap();
        assert_eq!(parse_field_csv(&field_csv(&one), "f").unwrap(), one);
        let no_spacing = field_csv(&one).replace("cols=1,rows=1,spacing_m=2.5,", "");
        assert!(err_of(&no_spacing).starts_with("f:5: only one data row"));
    }

    fn err_of(text: &str) -> String {
        parse_field_csv(text, "f").unwrap_err().to_string()
    }

    #[test]
    fn a_grid_of_oblong_cells_in_its_own_metric_round_trips_with_its_declared_header() {
        let g = Grid::local(7, 5, [12.5, 10.0], -4.2, 48.3).unwrap();
        let f = random_field(g, 3);
        let text = field_csv(&f);
        let m = g.metric();
        assert_eq!(
            text.lines().nth(1).unwrap(),
            format!(
                "cols=7,rows=5,dx_m=12.5,dy_m=10,lon0=-4.2,lat0=48.3,lon_deg_m={},lat_deg_m={}",
                m.lon_deg_m, m.lat_deg_m
            )
        );
        let back = parse_field_csv(&text, "f.csv").unwrap();
        assert_eq!(*back.grid(), g);
        assert_eq!(back, f);
        // A square grid in a metric of its own keeps the metric too.
        let sq = Grid::local(3, 2, [10.0, 10.0], 140.0, -33.0).unwrap();
        let f = random_field(sq, 4);
        assert_eq!(*parse_field_csv(&field_csv(&f), "f").unwrap().grid(), sq);
    }

    #[test]
    fn a_declared_grid_is_checked_against_its_rows() {
        let g = Grid::local(3, 2, [20.0, 10.0], 2.0, 50.0).unwrap();
        let text = field_csv(&random_field(g, 5));
        let line2 = text.lines().nth(1).unwrap().to_string();
        let with2 = |l: &str| text.replacen(&line2, l, 1);
        assert!(
            err_of(&with2(&line2.replace("dy_m=10,", "")))
                .starts_with("f:2: give both dx_m and dy_m")
        );
        assert!(
            err_of(&with2(&line2.replace(",lat_deg_m=", ",x=")))
                .starts_with("f:2: give both lon_deg_m and lat_deg_m")
        );
        assert!(
            err_of(&with2(&line2.replace("rows=2,", "")))
                .starts_with("f:2: a grid declared with dx_m and dy_m also needs cols and rows")
        );
        // The rows sit 20 m apart east-west: declared as 10 m, the second cell is off the grid.
        let e = err_of(&with2(&line2.replace("dx_m=20", "dx_m=10")));
        assert!(e.starts_with("f:5: expected cell (col 1, row 0)"), "{e}");
        let e = err_of(&with2(&line2.replace("rows=2", "rows=3")));
        assert!(
            e.contains("line 2 says rows=3, found 2 latitude rows"),
            "{e}"
        );
    }

    #[test]
    fn headers_must_be_three_non_data_lines() {
        assert!(err("").starts_with("f.csv:1: empty file"));
        assert!(err("\n \n").starts_with("f.csv:1: empty file"));
        let two = ORIGINAL_STYLE.split_once('\n').unwrap().1;
        assert_eq!(
            err(two),
            "f.csv:3: expected 3 header lines, but line 3 is a data row"
        );
        assert!(err("a\nb\n").starts_with("f.csv:3: file ends after 2 lines"));
        assert!(err("a\nb\nc\n").starts_with("f.csv:4: file ends after 3 lines"));
    }

    #[test]
    fn bad_rows_name_their_line() {
        let lines: Vec<&str> = ORIGINAL_STYLE.lines().collect();
        let with = |i: usize, row: &str| {
            let mut l = lines.clone();
            l[i] = row;
            l.join("\n")
        };
        assert!(
            err(&with(6, "-118.5000000000,34.0860901518,abc"))
                .starts_with("f.csv:7: column 3 (value): expected a number, found \"abc\"")
        );
        assert!(
            err(&with(4, "-118.4998916426,34.0860000000,NaN"))
                .starts_with("f.csv:5: column 3 (value): expected a finite")
        );
        assert!(
            err(&with(4, "-118.4998916426,34.0860000000,2,9"))
                .starts_with("f.csv:5: expected 3 columns")
        );
        assert!(
            err(&with(5, "-118.4997,34.0860000000,3"))
                .starts_with("f.csv:6: expected cell (col 2, row 0)")
        );
        assert!(err(&with(5, "")).starts_with("f.csv:6: empty line"));
        let mut out_of_order = lines.clone();
        out_of_order.swap(7, 8);
        assert!(err(&out_of_order.join("\n")).starts_with("f.csv:8: expected cell (col 1, row 1)"));
        let mut missing = lines.clone();
        missing.remove(7);
        assert!(err(&missing.join("\n")).starts_with("f.csv:8: expected cell (col 1, row 1)"));
        let truncated = lines[..8].join("\n");
        assert!(err(&truncated).starts_with("f.csv:9: file ends part-way through latitude row 1 (2 of 3 cells): expected 1 more rows"));
        let mut extra = lines.clone();
        extra.push(lines[8]);
        assert!(err(&extra.join("\n")).starts_with("f.csv:10: expected cell (col 0, row 2)"));
        assert!(
            err(&with(4, "-118.5000000000,34.0860000000,2"))
                .starts_with("f.csv:5: expected the second cell east")
        );
    }

    #[test]
    fn a_declared_shape_is_checked() {
        let f = random_field(Grid::new(3, 3, 10.0, -118.5, 34.086).unwrap(), 3);
        let text = field_csv(&f);
        let lines: Vec<&str> = text.lines().collect();
        let cut = lines[..9].join("\n");
        assert_eq!(
            err(&cut),
            "f.csv:10: line 2 says rows=3, found 2 latitude rows of 3 cells"
        );
        let wide = text.replace("cols=3", "cols=4");
        assert!(
            err(&wide).starts_with("f.csv:7: line 2 says cols=4, but latitude changes after 3")
        );
        let spaced = text.replace("spacing_m=10", "spacing_m=5");
        assert!(err(&spaced).starts_with("f.csv:2: line 2 says spacing_m=5"));
        let junk = text.replace("rows=3", "rows=three");
        assert!(err(&junk).starts_with("f.csv:2: rows: expected a whole number, found \"three\""));
    }

    #[test]
    fn estimates_carry_a_variance_column() {
        let g = Grid::new(4, 2, 10.0, -118.5, 34.086).unwrap();
        let f = random_field(g, 4);
        let var: Vec<f64> = (0..g.len()).map(|i| i as f64 * 0.125).collect();
        let text = field_csv_with_variance(&f, &var).unwrap();
        assert!(text.starts_with("Tidepool estimate\ncols=4,rows=2,"));
        assert_eq!(
            text.lines().nth(2),
            Some("Longitude,Latitude,Mean,Variance")
        );
        assert_eq!(
            parse_field_csv_with_variance(&text, "e").unwrap(),
            (f.clone(), var.clone())
        );
        assert!(err(&text).starts_with("f.csv:4: expected 3 columns"));
        let neg = text.replace(",0.25\n", ",-0.25\n");
        let e = parse_field_csv_with_variance(&neg, "e")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("e:6: column 4 (variance): expected a number >= 0"),
            "{e}"
        );
        assert!(field_csv_with_variance(&f, &var[1..]).is_err());
    }
}
