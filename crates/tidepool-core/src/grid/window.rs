//! An area in WGS84 degrees and the grids made over it: what `tidepool import` cuts out of
//! a raster or grids scattered points onto.

use crate::grid::{Grid, Metric};
use crate::{Error, Result};

/// An area in WGS84 degrees: the centres of the outer cells (west, south, east, north).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Longitude of the west column.
    pub west: f64,
    /// Latitude of the south row.
    pub south: f64,
    /// Longitude of the east column.
    pub east: f64,
    /// Latitude of the north row.
    pub north: f64,
}

impl std::fmt::Display for Window {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{},{},{},{}",
            self.west, self.south, self.east, self.north
        )
    }
}

/// A window written other than `lon0,lat0,lon1,lat1` with west < east and south < north.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{text:?}: {problem}")]
pub struct WindowError {
    /// What was written.
    pub text: String,
    /// What is wrong with it.
    pub problem: &'static str,
}

impl std::str::FromStr for Window {
    type Err = WindowError;

    /// `lon0,lat0,lon1,lat1`: west, south, east, north.
    fn from_str(s: &str) -> Result<Window, WindowError> {
        let bad = |problem| WindowError {
            text: s.to_string(),
            problem,
        };
        let v: Vec<f64> = s
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad("expected four numbers lon0,lat0,lon1,lat1"))?;
        let [west, south, east, north] = v[..] else {
            return Err(bad("expected four numbers lon0,lat0,lon1,lat1"));
        };
        if !(west < east && south < north) || v.iter().any(|x| !x.is_finite()) {
            return Err(bad("expected west < east and south < north, in degrees"));
        }
        Ok(Window {
            west,
            south,
            east,
            north,
        })
    }
}

/// The cells of a grid over a window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CellSize {
    /// `cols` x `rows` cells from edge to edge of the window.
    Count {
        /// Columns.
        cols: usize,
        /// Rows.
        rows: usize,
    },
    /// Square cells of this many metres, from the window's south-west corner.
    Spacing(f64),
}

impl Window {
    /// The grid of `cells` over the window, in the local metric of its middle latitude.
    pub fn grid(&self, cells: CellSize) -> Result<Grid> {
        let bad = |m: String| Err(Error::invalid("cells", m));
        match cells {
            CellSize::Count { cols, rows } => {
                if cols < 2 || rows < 2 {
                    return bad(format!(
                        "{cols} x {rows} cells: at least 2 x 2 to span a window"
                    ));
                }
                let dlon = (self.east - self.west) / (cols - 1) as f64;
                let dlat = (self.north - self.south) / (rows - 1) as f64;
                Grid::in_degrees(cols, rows, [dlon, dlat], self.west, self.south)
            }
            CellSize::Spacing(m) => {
                if !(m.is_finite() && m > 0.0) {
                    return bad(format!("spacing {m} m: expected a number above 0"));
                }
                let metric = Metric::wgs84_at((self.south + self.north) / 2.0)?;
                let across = (self.east - self.west) * metric.lon_deg_m / m;
                let up = (self.north - self.south) * metric.lat_deg_m / m;
                let (cols, rows) = (
                    (across + 1e-9).floor() as usize + 1,
                    (up + 1e-9).floor() as usize + 1,
                );
                if cols < 2 || rows < 2 {
                    return bad(format!(
                        "{m} m cells: the window {self} is narrower than two cells"
                    ));
                }
                Grid::with_metric(cols, rows, [m, m], self.west, self.south, metric)
            }
        }
    }
}
