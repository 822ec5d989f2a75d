//! A vehicle's log: samples anywhere in the area, off the cell centres, at sensor rate. A CSV
//! with a header naming its columns: `lon` (or `longitude`), `lat` (or `latitude`), the value
//! (any other name, e.g. `chl`), and optionally `time` (seconds, never going backwards).
//!
//! The models work on cells, so a log is **binned**: every row goes to the cell whose centre
//! is nearest, and each cell visited is one sample, the mean of its rows, in the order the
//! cells were first visited (the binning of a vehicle's batches too, [`crate::path::Bins`]). [`BinnedLog`] says how many rows went into how many cells and
//! how far the farthest row lay from its cell's centre, so a caller can say what was done.

use std::path::Path;

use super::text::{numbered_lines, quote, read_text, source_name};
use crate::path::{Bins, Fix, outside_area};
use crate::{Error, Grid, Result, Sample};

/// A log binned onto a grid's cells.
#[derive(Debug, Clone, PartialEq)]
pub struct BinnedLog {
    /// One sample per cell visited, the mean of its rows, in order of first visit.
    pub samples: Vec<Sample>,
    /// Data rows read.
    pub rows: usize,
    /// The farthest any row lay from its cell's centre, in cells (at most about 0.71).
    pub farthest_cells: f64,
}

impl BinnedLog {
    /// What the binning did, in a sentence for the output: rows, cells, the farthest row.
    pub fn summary(&self) -> String {
        format!(
            "{} rows binned into {} cells (the mean of each cell's rows; the farthest row {:.2} \
             cells from its cell's centre)",
            self.rows,
            self.samples.len(),
            self.farthest_cells
        )
    }
}

/// Which column holds what.
struct Columns {
    lon: usize,
    lat: usize,
    value: usize,
    time: Option<usize>,
    /// The batch a row was sent in (`seq`, written by `tidepool pilot`).
    seq: Option<usize>,
    count: usize,
}

fn columns(header: &str, source: &str, line_no: usize) -> Result<Columns> {
    let names: Vec<String> = header
        .split(',')
        .map(|n| n.trim().to_ascii_lowercase())
        .collect();
    let find = |want: &[&str]| names.iter().position(|n| want.contains(&n.as_str()));
    let (Some(lon), Some(lat)) = (find(&["lon", "longitude"]), find(&["lat", "latitude"])) else {
        return Err(Error::parse(
            source,
            line_no,
            format!(
                "expected a header naming lon (or longitude), lat (or latitude), the value and \
                 optionally time; found {}",
                quote(header)
            ),
        ));
    };
    let time = find(&["time", "t", "seconds"]);
    let seq = find(&["seq", "batch"]);
    let others: Vec<usize> = (0..names.len())
        .filter(|i| ![Some(lon), Some(lat), time, seq].contains(&Some(*i)))
        .collect();
    let [value] = others[..] else {
        return Err(Error::parse(
            source,
            line_no,
            format!(
                "expected exactly one value column beside lon, lat, time and seq; found {}",
                quote(header)
            ),
        ));
    };
    Ok(Columns {
        lon,
        lat,
        value,
        time,
        seq,
        count: names.len(),
    })
}

/// One data row of a log: its 1-based line, its batch (`seq` column) and what it says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRow {
    /// The row's 1-based line in the file.
    pub line: usize,
    /// Its batch number, when the log has a `seq` column.
    pub seq: Option<u64>,
    /// Its time (`NEG_INFINITY` when the log has no time column), position and value.
    pub fix: Fix,
}

/// The data rows of a log, checked as numbers: finite positions, values and times, times
/// never going backwards, batch numbers (`seq`) whole and never going backwards. With
/// `need_time` a log without a time column is refused. Errors name the file and line.
pub fn parse_log_rows(text: &str, source_name: &str, need_time: bool) -> Result<Vec<LogRow>> {
    let lines = numbered_lines(text);
    let Some(&(head_no, head)) = lines.first() else {
        return Err(Error::parse(
            source_name,
            1,
            "empty file: expected a header line",
        ));
    };
    let c = columns(head, source_name, head_no)?;
    if need_time && c.time.is_none() {
        return Err(Error::parse(
            source_name,
            head_no,
            format!("expected a time column (seconds); found {}", quote(head)),
        ));
    }
    let mut out = Vec::with_capacity(lines.len() - 1);
    let mut last_time = f64::NEG_INFINITY;
    let mut last_seq = 0;
    for &(no, line) in &lines[1..] {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != c.count {
            return Err(Error::parse(
                source_name,
                no,
                format!("expected {} columns, found {}", c.count, fields.len()),
            ));
        }
        let number = |i: usize, what: &str| -> Result<f64> {
            fields[i]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::parse(
                        source_name,
                        no,
                        format!(
                            "{what}: expected a finite number, found {}",
                            quote(fields[i])
                        ),
                    )
                })
        };
        let mut fix = Fix {
            t: f64::NEG_INFINITY,
            lon: number(c.lon, "lon")?,
            lat: number(c.lat, "lat")?,
            value: number(c.value, "value")?,
        };
        if let Some(t) = c.time {
            let t = number(t, "time")?;
            if t < last_time {
                return Err(Error::parse(
                    source_name,
                    no,
                    format!("time {t} goes backwards (the row before: {last_time})"),
                ));
            }
            last_time = t;
            fix.t = t;
        }
        let seq = match c.seq {
            None => None,
            Some(i) => {
                let Some(k) = fields[i].parse::<u64>().ok().filter(|&k| k >= 1) else {
                    return Err(Error::parse(
                        source_name,
                        no,
                        format!(
                            "seq: expected a batch number 1, 2, ..., found {}",
                            quote(fields[i])
                        ),
                    ));
                };
                if k < last_seq {
                    return Err(Error::parse(
                        source_name,
                        no,
                        format!("seq {k} goes backwards (the row before: {last_seq})"),
                    ));
                }
                last_seq = k;
                Some(k)
            }
        };
        out.push(LogRow { line: no, seq, fix });
    }
    Ok(out)
}

/// Bins the text of a log onto `grid`; errors name `source_name` and the 1-based line: a
/// row outside the area, a value or position that is not a finite number, a time that goes
/// backwards.
pub fn parse_log_csv(text: &str, grid: &Grid, source_name: &str) -> Result<BinnedLog> {
    let rows = parse_log_rows(text, source_name, false)?;
    if rows.is_empty() {
        let header = numbered_lines(text).first().map_or(1, |&(no, _)| no);
        return Err(Error::parse(
            source_name,
            header + 1,
            "no data rows after the header",
        ));
    }
    let mut bins = Bins::new(grid.len());
    let mut farthest: f64 = 0.0;
    for r in &rows {
        let Fix {
            lon, lat, value, ..
        } = r.fix;
        let (cell, off) = grid
            .nearest_cell(lon, lat)
            .ok_or_else(|| Error::parse(source_name, r.line, outside_area(grid, lon, lat)))?;
        farthest = farthest.max(off);
        bins.add(grid.index(cell), cell, value);
    }
    let samples = bins
        .order()
        .iter()
        .map(|&cell| Sample {
            cell,
            value: bins.mean(grid.index(cell)),
        })
        .collect();
    Ok(BinnedLog {
        samples,
        rows: rows.len(),
        farthest_cells: farthest,
    })
}

/// Reads a log file and bins it onto `grid`.
pub fn read_log_csv(path: &Path, grid: &Grid) -> Result<BinnedLog> {
    parse_log_csv(&read_text(path)?, grid, &source_name(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Cell;

    fn grid() -> Grid {
        Grid::local(5, 4, [20.0, 10.0], -4.5, 48.3).unwrap()
    }

    /// The lon/lat `dc`, `dr` cells from cell (`c`, `r`)'s centre.
    fn at(g: &Grid, c: f64, r: f64) -> (f64, f64) {
        let m = g.metric();
        (
            g.lon0() + c * g.dx_m() / m.lon_deg_m,
            g.lat0() + r * g.dy_m() / m.lat_deg_m,
        )
    }

    #[test]
    fn rows_off_the_centres_bin_to_the_nearest_cell_as_means_in_order_of_first_visit() {
        let g = grid();
        let mut text = String::from("time,Latitude,Longitude,chl\n");
        for (t, (c, r, v)) in [
            (1.2, 0.9, 1.0),  // cell (1, 1)
            (0.8, 1.3, 3.0),  // cell (1, 1)
            (3.4, 2.6, 10.0), // cell (3, 3)
            (1.0, 1.0, 5.0),  // cell (1, 1)
        ]
        .into_iter()
        .enumerate()
        {
            let (lon, lat) = at(&g, c, r);
            text += &format!("{t},{lat},{lon},{v}\n");
        }
        let b = parse_log_csv(&text, &g, "log.csv").unwrap();
        assert_eq!(b.rows, 4);
        assert_eq!(
            b.samples,
            vec![
                Sample {
                    cell: Cell::new(1, 1),
                    value: 3.0
                },
                Sample {
                    cell: Cell::new(3, 3),
                    value: 10.0
                }
            ]
        );
        let far = (0.4f64).hypot(0.4);
        assert!(
            (b.farthest_cells - far).abs() < 1e-9,
            "{}",
            b.farthest_cells
        );
    }

    #[test]
    fn a_bad_log_names_its_line() {
        let g = grid();
        let (lon, lat) = at(&g, 1.0, 1.0);
        let (out_lon, out_lat) = at(&g, 5.6, 1.0);
        let err = |text: String| parse_log_csv(&text, &g, "log.csv").unwrap_err().to_string();
        let e = err(format!("lon,lat,v\n{lon},{lat},1\n{out_lon},{out_lat},2\n"));
        assert!(
            e.starts_with("log.csv:3: longitude") && e.contains("outside the area"),
            "{e}"
        );
        let e = err(format!(
            "lon,lat,v,time\n{lon},{lat},1,5\n{lon},{lat},1,4\n"
        ));
        assert!(e.starts_with("log.csv:3: time 4 goes backwards"), "{e}");
        let e = err(format!("lon,lat,v\n{lon},{lat},NaN\n"));
        assert!(
            e.starts_with("log.csv:2: value: expected a finite number"),
            "{e}"
        );
        let e = err(format!("x,y,v\n{lon},{lat},1\n"));
        assert!(
            e.starts_with("log.csv:1: expected a header naming lon"),
            "{e}"
        );
        let e = err(format!("lon,lat,a,b\n{lon},{lat},1,2\n"));
        assert!(e.contains("exactly one value column"), "{e}");
        let e = err("lon,lat,v\n".into());
        assert!(e.contains("no data rows"), "{e}");
    }
}
