//! Cells, metres and lon/lat degrees on the study grid (SPEC.md, "The world").

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Metres per degree of longitude at the study's latitude (34.086 N).
pub const LON_DEG_M: f64 = 92_287.208_0;
/// Metres per degree of latitude at the study's latitude.
pub const LAT_DEG_M: f64 = 110_923.991_2;

/// A grid cell: `col` counts east from the west edge, `row` counts north from the
/// south edge (so the original files' row index is `cols * row + col`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    /// Column, 0 = west edge.
    pub col: usize,
    /// Row, 0 = south edge.
    pub row: usize,
}

impl Cell {
    /// The cell at column `col`, row `row`.
    pub const fn new(col: usize, row: usize) -> Self {
        Cell { col, row }
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "(col {}, row {})", self.col, self.row)
    }
}

/// Which coordinates a computation sees: metres, or the original lon/lat degrees.
/// V4 interpolation depends on this choice (it is not unit-free; SPEC.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum CoordFrame {
    /// Metres east and north of the south-west corner.
    #[default]
    M,
    /// Longitude and latitude in degrees, as in the original files.
    Deg,
}

impl CoordFrame {
    /// The name used on the command line and in outputs (`m` or `deg`).
    pub fn name(self) -> &'static str {
        match self {
            CoordFrame::M => "m",
            CoordFrame::Deg => "deg",
        }
    }
}

impl std::str::FromStr for CoordFrame {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "m" => Ok(CoordFrame::M),
            "deg" => Ok(CoordFrame::Deg),
            other => Err(Error::invalid(
                "coords",
                format!("expected m or deg, got {other:?}"),
            )),
        }
    }
}

/// A regular lon/lat grid with square cells of `spacing_m` metres. Its fields are private so
/// that every grid is valid: at least one cell, a countable number of them, a finite positive
/// spacing and a finite origin ([`Grid::new`] checks; deserialising goes through it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridParts", into = "GridParts")]
pub struct Grid {
    cols: usize,
    rows: usize,
    spacing_m: f64,
    lon0: f64,
    lat0: f64,
}

/// A grid as serialised, before its checks.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct GridParts {
    /// Number of columns (east-west).
    cols: usize,
    /// Number of rows (south-north).
    rows: usize,
    /// Distance between neighbouring cell centres, metres.
    spacing_m: f64,
    /// Longitude of the south-west cell, degrees.
    lon0: f64,
    /// Latitude of the south-west cell, degrees.
    lat0: f64,
}

impl TryFrom<GridParts> for Grid {
    type Error = Error;
    fn try_from(p: GridParts) -> Result<Grid> {
        Grid::new(p.cols, p.rows, p.spacing_m, p.lon0, p.lat0)
    }
}

impl From<Grid> for GridParts {
    fn from(g: Grid) -> GridParts {
        GridParts {
            cols: g.cols,
            rows: g.rows,
            spacing_m: g.spacing_m,
            lon0: g.lon0,
            lat0: g.lat0,
        }
    }
}

/// The most cells a grid may have (far beyond any study; keeps every index and every
/// `cols * rows` product in range).
pub const MAX_CELLS: usize = 1 << 28;

impl Default for Grid {
    fn default() -> Self {
        Grid::paper()
    }
}

impl Grid {
    /// A grid of `cols` x `rows` cells `spacing_m` metres apart whose south-west cell is at
    /// (`lon0`, `lat0`) degrees; errors name the bad value.
    pub fn new(cols: usize, rows: usize, spacing_m: f64, lon0: f64, lat0: f64) -> Result<Grid> {
        if cols == 0 || rows == 0 {
            return Err(Error::invalid(
                "grid",
                format!("{cols} x {rows} cells: cols and rows must be at least 1"),
            ));
        }
        if cols.checked_mul(rows).is_none_or(|n| n > MAX_CELLS) {
            return Err(Error::invalid(
                "grid",
                format!("{cols} x {rows} cells is more than the {MAX_CELLS} a grid may have"),
            ));
        }
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(Error::invalid(
                "grid",
                format!("spacing {spacing_m} m: expected a finite number above 0"),
            ));
        }
        if !(lon0.is_finite() && lat0.is_finite()) {
            return Err(Error::invalid(
                "grid",
                format!("origin ({lon0}, {lat0}): expected finite degrees"),
            ));
        }
        Ok(Grid {
            cols,
            rows,
            spacing_m,
            lon0,
            lat0,
        })
    }

    /// Number of columns (east-west).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of rows (south-north).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Distance between neighbouring cell centres, metres.
    pub fn spacing_m(&self) -> f64 {
        self.spacing_m
    }

    /// Longitude of the south-west cell, degrees.
    pub fn lon0(&self) -> f64 {
        self.lon0
    }

    /// Latitude of the south-west cell, degrees.
    pub fn lat0(&self) -> f64 {
        self.lat0
    }

    /// The paper's grid: 400 m x 200 m, 10 m spacing, 41 x 21 cells near 34.086 N.
    pub fn paper() -> Self {
        Grid {
            cols: 41,
            rows: 21,
            spacing_m: 10.0,
            lon0: -118.5,
            lat0: 34.086,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cols * self.rows
    }

    /// True for a grid without cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The flat index of `cell` (`cols * row + col`, the original files' row order).
    ///
    /// # Panics
    /// When `cell` is off the grid, in every build: a wrong index would read another cell
    /// (`(45, 0)` on a 41-column grid is `(4, 1)`). Use [`Grid::try_index`] for cells that
    /// come from outside.
    pub fn index(&self, cell: Cell) -> usize {
        match self.try_index(cell) {
            Some(i) => i,
            None => panic!("{cell} is off the {} x {} grid", self.cols, self.rows),
        }
    }

    /// The flat index of `cell`, or `None` when it is off the grid.
    pub fn try_index(&self, cell: Cell) -> Option<usize> {
        self.contains(cell).then(|| self.cols * cell.row + cell.col)
    }

    /// The cell at flat index `i`.
    pub fn cell(&self, i: usize) -> Cell {
        Cell::new(i % self.cols, i / self.cols)
    }

    /// True when `cell` lies on the grid.
    pub fn contains(&self, cell: Cell) -> bool {
        cell.col < self.cols && cell.row < self.rows
    }

    /// The cell at (`col`, `row`) given as signed numbers, if on the grid.
    pub fn checked_cell(&self, col: i64, row: i64) -> Option<Cell> {
        let inside = (0..self.cols as i64).contains(&col) && (0..self.rows as i64).contains(&row);
        inside.then(|| Cell::new(col as usize, row as usize))
    }

    /// All cells in flat-index order.
    pub fn cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (0..self.len()).map(|i| self.cell(i))
    }

    /// The top-left cell (west edge, north edge), where every mission starts.
    pub fn top_left(&self) -> Cell {
        Cell::new(0, self.rows - 1)
    }

    /// Metres east and north of the south-west cell.
    pub fn xy_m(&self, cell: Cell) -> [f64; 2] {
        [
            cell.col as f64 * self.spacing_m,
            cell.row as f64 * self.spacing_m,
        ]
    }

    /// Longitude and latitude of the cell centre, degrees.
    pub fn lonlat(&self, cell: Cell) -> [f64; 2] {
        let [x, y] = self.xy_m(cell);
        [self.lon0 + x / LON_DEG_M, self.lat0 + y / LAT_DEG_M]
    }

    /// The coordinates of `cell` in `frame`.
    pub fn coords(&self, cell: Cell, frame: CoordFrame) -> [f64; 2] {
        match frame {
            CoordFrame::M => self.xy_m(cell),
            CoordFrame::Deg => self.lonlat(cell),
        }
    }

    /// Coordinates of every cell in flat-index order.
    pub fn all_coords(&self, frame: CoordFrame) -> Vec<[f64; 2]> {
        self.cells().map(|c| self.coords(c, frame)).collect()
    }

    /// The cell whose centre is within a tenth of a cell of (`lon`, `lat`), if any.
    pub fn cell_at_lonlat(&self, lon: f64, lat: f64) -> Option<Cell> {
        let fc = (lon - self.lon0) * LON_DEG_M / self.spacing_m;
        let fr = (lat - self.lat0) * LAT_DEG_M / self.spacing_m;
        let (c, r) = (fc.round(), fr.round());
        if !fc.is_finite() || !fr.is_finite() || (fc - c).abs() > 0.1 || (fr - r).abs() > 0.1 {
            return None;
        }
        self.checked_cell(c as i64, r as i64)
    }

    /// A grid with the same shape and spacing whose south-west cell is at (`lon0`, `lat0`).
    pub fn with_origin(&self, lon0: f64, lat0: f64) -> Result<Grid> {
        Grid::new(self.cols, self.rows, self.spacing_m, lon0, lat0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_has_861_cells_and_index_round_trips() {
        let g = Grid::paper();
        assert_eq!(g.len(), 861);
        for i in 0..g.len() {
            assert_eq!(g.index(g.cell(i)), i);
        }
        assert_eq!(g.top_left(), Cell::new(0, 20));
        assert_eq!(g.xy_m(Cell::new(40, 20)), [400.0, 200.0]);
    }

    #[test]
    fn an_off_grid_cell_has_no_index_and_reads_no_value() {
        let g = Grid::paper();
        // (45, 0) would alias (4, 1) if the index were computed unchecked.
        assert_eq!(g.try_index(Cell::new(45, 0)), None);
        assert_eq!(g.try_index(Cell::new(4, 1)), Some(45));
        let f = crate::Field::new(g, (0..g.len()).map(|i| i as f64).collect()).unwrap();
        assert_eq!(f.get(Cell::new(45, 0)), None);
        assert_eq!(f.get(Cell::new(4, 1)), Some(45.0));
        let caught = std::panic::catch_unwind(|| g.index(Cell::new(45, 0)));
        assert!(caught.is_err(), "index of an off-grid cell must not return");
        let caught = std::panic::catch_unwind(|| f.at(Cell::new(0, 21)));
        assert!(caught.is_err(), "at() of an off-grid cell must not return");
    }

    #[test]
    fn lonlat_round_trips_and_spacing_matches_spec() {
        let g = Grid::paper();
        for c in g.cells() {
            let [lon, lat] = g.lonlat(c);
            assert_eq!(g.cell_at_lonlat(lon, lat), Some(c));
        }
        let d = g.lonlat(Cell::new(1, 1));
        let o = g.lonlat(Cell::new(0, 0));
        assert!((d[0] - o[0] - 1.08357e-4).abs() < 1e-9);
        assert!((d[1] - o[1] - 9.01518e-5).abs() < 1e-10);
        assert_eq!(g.cell_at_lonlat(o[0] + 0.5e-4, o[1]), None);
        assert_eq!(g.cell_at_lonlat(o[0] - 1.08357e-4, o[1]), None);
    }
}
