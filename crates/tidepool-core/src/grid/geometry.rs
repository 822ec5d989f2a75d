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

/// Which coordinates a computation sees: metres, the original lon/lat degrees, or the
/// grid's own lattice. V4 interpolation depends on this choice (it is not unit-free;
/// SPEC.md); the GP models always work on the lattice ([`CoordFrame::Grid`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum CoordFrame {
    /// Metres east and north of the south-west corner.
    #[default]
    M,
    /// Longitude and latitude in degrees, as in the original files.
    Deg,
    /// Grid units: [`GRID_UNITS_PER_CELL`] per cell along both axes, whatever the cells'
    /// size in metres. On the paper's 10 m cells these are its metres, so its runs are the
    /// same; on any other grid a model started at the paper's 55 units (5.5 cells) sees the
    /// same numbers, so results do not depend on the unit of length.
    Grid,
}

/// Grid units per cell (the paper's 10 m cells keep their metres).
pub const GRID_UNITS_PER_CELL: f64 = 10.0;

impl CoordFrame {
    /// Every frame, in the order of the command line's list.
    pub const ALL: [CoordFrame; 3] = [CoordFrame::M, CoordFrame::Deg, CoordFrame::Grid];

    /// The name used on the command line and in outputs (`m`, `deg` or `grid`).
    pub fn name(self) -> &'static str {
        match self {
            CoordFrame::M => "m",
            CoordFrame::Deg => "deg",
            CoordFrame::Grid => "grid",
        }
    }
}

impl std::str::FromStr for CoordFrame {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        CoordFrame::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| Error::invalid("coords", format!("expected m, deg or grid, got {s:?}")))
    }
}

/// Metres per degree of longitude and of latitude: the local metric a grid's lon/lat and
/// metres are converted with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// Metres per degree of longitude.
    pub lon_deg_m: f64,
    /// Metres per degree of latitude.
    pub lat_deg_m: f64,
}

/// WGS84's semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84's flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

impl Metric {
    /// The paper's factors (SPEC.md), fixed at 34.086 N: the metric of every grid written
    /// before grids carried their own, and of the paper's grid.
    pub const PAPER: Metric = Metric {
        lon_deg_m: LON_DEG_M,
        lat_deg_m: LAT_DEG_M,
    };

    /// The WGS84 ellipsoid's local metric at latitude `lat` degrees: a degree of latitude is
    /// pi/180 of the meridian's radius of curvature M, a degree of longitude pi/180 of the
    /// parallel's radius N cos(lat). Errors outside -89..=89 degrees, where a degree of
    /// longitude shrinks to nothing.
    pub fn wgs84_at(lat: f64) -> Result<Metric> {
        if !(lat.is_finite() && lat.abs() <= 89.0) {
            return Err(Error::invalid(
                "latitude",
                format!("{lat} degrees: a local metric needs a latitude within 89 of the equator"),
            ));
        }
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let (sin, cos) = lat.to_radians().sin_cos();
        let w2 = 1.0 - e2 * sin * sin;
        let n = WGS84_A / w2.sqrt();
        let m = WGS84_A * (1.0 - e2) / (w2 * w2.sqrt());
        let per_rad = std::f64::consts::PI / 180.0;
        Ok(Metric {
            lon_deg_m: per_rad * n * cos,
            lat_deg_m: per_rad * m,
        })
    }

    /// Checks that both factors are finite and positive.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [("lon_deg_m", self.lon_deg_m), ("lat_deg_m", self.lat_deg_m)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    "grid",
                    format!("{name} {v}: expected metres per degree above 0"),
                ));
            }
        }
        Ok(())
    }
}

/// A regular lon/lat grid of `cols` x `rows` cells, `dx_m` metres apart east-west and `dy_m`
/// north-south, converted to degrees by its own [`Metric`]. Its fields are private so that
/// every grid is valid: at least one cell, a countable number of them, finite positive cell
/// sizes and metric and a finite origin ([`Grid::with_metric`] checks; deserialising goes
/// through it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridParts", into = "GridParts")]
pub struct Grid {
    cols: usize,
    rows: usize,
    dx_m: f64,
    dy_m: f64,
    lon0: f64,
    lat0: f64,
    metric: Metric,
}

/// A grid as serialised, before its checks. A square grid in the paper's metric is written
/// as it always was (`spacing_m`, no metric), so older readers and files stay as they were.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct GridParts {
    /// Number of columns (east-west).
    cols: usize,
    /// Number of rows (south-north).
    rows: usize,
    /// Distance between neighbouring cell centres of a square grid, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    spacing_m: Option<f64>,
    /// Cell width east-west, metres (with `dy_m`, instead of `spacing_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dx_m: Option<f64>,
    /// Cell height south-north, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dy_m: Option<f64>,
    /// Longitude of the south-west cell, degrees.
    lon0: f64,
    /// Latitude of the south-west cell, degrees.
    lat0: f64,
    /// Metres per degree of longitude (absent: the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lon_deg_m: Option<f64>,
    /// Metres per degree of latitude (absent: the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lat_deg_m: Option<f64>,
}

impl TryFrom<GridParts> for Grid {
    type Error = Error;
    fn try_from(p: GridParts) -> Result<Grid> {
        let cell = match (p.spacing_m, p.dx_m, p.dy_m) {
            (Some(s), None, None) => [s, s],
            (None, Some(dx), Some(dy)) => [dx, dy],
            _ => {
                return Err(Error::invalid(
                    "grid",
                    "give either spacing_m (square cells) or both dx_m and dy_m",
                ));
            }
        };
        let metric = match (p.lon_deg_m, p.lat_deg_m) {
            (None, None) => Metric::PAPER,
            (Some(lon_deg_m), Some(lat_deg_m)) => Metric {
                lon_deg_m,
                lat_deg_m,
            },
            _ => {
                return Err(Error::invalid(
                    "grid",
                    "give both lon_deg_m and lat_deg_m, or neither (the paper's metric)",
                ));
            }
        };
        Grid::with_metric(p.cols, p.rows, cell, p.lon0, p.lat0, metric)
    }
}

impl From<Grid> for GridParts {
    fn from(g: Grid) -> GridParts {
        let classic = g.is_paper_kind();
        let metric = (g.metric != Metric::PAPER).then_some(g.metric);
        GridParts {
            cols: g.cols,
            rows: g.rows,
            spacing_m: classic.then_some(g.dx_m),
            dx_m: (!classic).then_some(g.dx_m),
            dy_m: (!classic).then_some(g.dy_m),
            lon0: g.lon0,
            lat0: g.lat0,
            lon_deg_m: metric.map(|m| m.lon_deg_m),
            lat_deg_m: metric.map(|m| m.lat_deg_m),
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
    /// A grid of `cols` x `rows` square cells `spacing_m` metres apart whose south-west cell
    /// is at (`lon0`, `lat0`) degrees, in the paper's metric (as every grid was before grids
    /// carried their own; [`Grid::local`] for a real area). Errors name the bad value.
    pub fn new(cols: usize, rows: usize, spacing_m: f64, lon0: f64, lat0: f64) -> Result<Grid> {
        Grid::with_metric(
            cols,
            rows,
            [spacing_m, spacing_m],
            lon0,
            lat0,
            Metric::PAPER,
        )
    }

    /// A grid of cells `cell_m` = [east-west, north-south] metres with the WGS84 metric at
    /// its own middle latitude: a real area anywhere.
    pub fn local(cols: usize, rows: usize, cell_m: [f64; 2], lon0: f64, lat0: f64) -> Result<Grid> {
        // Checked first, so a bad size is named as such rather than as a bad latitude.
        Grid::with_metric(cols, rows, cell_m, lon0, lat0, Metric::PAPER)?;
        let half_height = (rows - 1) as f64 * cell_m[1] / 2.0;
        let mid = lat0 + half_height / Metric::wgs84_at(lat0)?.lat_deg_m;
        Grid::with_metric(cols, rows, cell_m, lon0, lat0, Metric::wgs84_at(mid)?)
    }

    /// A grid of cells `cell_deg` = [longitude, latitude] degrees apart, in the WGS84 metric
    /// of its middle latitude (a raster's own lon/lat pixels).
    pub fn in_degrees(
        cols: usize,
        rows: usize,
        cell_deg: [f64; 2],
        lon0: f64,
        lat0: f64,
    ) -> Result<Grid> {
        if cols == 0 || rows == 0 {
            return Grid::with_metric(cols, rows, [1.0, 1.0], lon0, lat0, Metric::PAPER);
        }
        let metric = Metric::wgs84_at(lat0 + (rows - 1) as f64 * cell_deg[1] / 2.0)?;
        let cell = [
            cell_deg[0] * metric.lon_deg_m,
            cell_deg[1] * metric.lat_deg_m,
        ];
        Grid::with_metric(cols, rows, cell, lon0, lat0, metric)
    }

    /// The general grid: `cell_m` = [east-west, north-south] metres, converted to degrees
    /// by `metric`. Errors name the bad value.
    pub fn with_metric(
        cols: usize,
        rows: usize,
        cell_m: [f64; 2],
        lon0: f64,
        lat0: f64,
        metric: Metric,
    ) -> Result<Grid> {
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
        for (axis, d) in [("east-west", cell_m[0]), ("north-south", cell_m[1])] {
            if !(d.is_finite() && d > 0.0) {
                return Err(Error::invalid(
                    "grid",
                    format!("{axis} spacing {d} m: expected a finite number above 0"),
                ));
            }
        }
        if !(lon0.is_finite() && lat0.is_finite()) {
            return Err(Error::invalid(
                "grid",
                format!("origin ({lon0}, {lat0}): expected finite degrees"),
            ));
        }
        metric.check()?;
        Ok(Grid {
            cols,
            rows,
            dx_m: cell_m[0],
            dy_m: cell_m[1],
            lon0,
            lat0,
            metric,
        })
    }

    /// This grid with `cols` x `rows` cells: the same origin, spacing and metric (the
    /// paper's grid grown to a larger area of its 10 m cells, say).
    pub fn with_size(&self, cols: usize, rows: usize) -> Result<Grid> {
        Grid::with_metric(
            cols,
            rows,
            [self.dx_m, self.dy_m],
            self.lon0,
            self.lat0,
            self.metric,
        )
    }

    /// Number of columns (east-west).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of rows (south-north).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Distance between neighbouring cell centres east-west, metres.
    pub fn dx_m(&self) -> f64 {
        self.dx_m
    }

    /// Distance between neighbouring cell centres north-south, metres.
    pub fn dy_m(&self) -> f64 {
        self.dy_m
    }

    /// True when the cells are as tall as they are wide.
    pub fn is_square(&self) -> bool {
        self.dx_m == self.dy_m
    }

    /// True for square cells in the paper's metric: the original world's kind of grid, which
    /// files write in the original form and figures draw in metres.
    pub fn is_paper_kind(&self) -> bool {
        self.is_square() && self.metric == Metric::PAPER
    }

    /// The metric that turns metres into degrees.
    pub fn metric(&self) -> Metric {
        self.metric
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
            dx_m: 10.0,
            dy_m: 10.0,
            lon0: -118.5,
            lat0: 34.086,
            metric: Metric::PAPER,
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
        [cell.col as f64 * self.dx_m, cell.row as f64 * self.dy_m]
    }

    /// Longitude and latitude of the cell centre, degrees.
    pub fn lonlat(&self, cell: Cell) -> [f64; 2] {
        let [x, y] = self.xy_m(cell);
        [
            self.lon0 + x / self.metric.lon_deg_m,
            self.lat0 + y / self.metric.lat_deg_m,
        ]
    }

    /// Grid units east and north of the south-west cell ([`CoordFrame::Grid`]).
    pub fn xy_grid(&self, cell: Cell) -> [f64; 2] {
        [
            cell.col as f64 * GRID_UNITS_PER_CELL,
            cell.row as f64 * GRID_UNITS_PER_CELL,
        ]
    }

    /// The coordinates of `cell` in `frame`.
    pub fn coords(&self, cell: Cell, frame: CoordFrame) -> [f64; 2] {
        match frame {
            CoordFrame::M => self.xy_m(cell),
            CoordFrame::Deg => self.lonlat(cell),
            CoordFrame::Grid => self.xy_grid(cell),
        }
    }

    /// Coordinates of every cell in flat-index order.
    pub fn all_coords(&self, frame: CoordFrame) -> Vec<[f64; 2]> {
        self.cells().map(|c| self.coords(c, frame)).collect()
    }

    /// The cell whose centre is within a tenth of a cell of (`lon`, `lat`), if any.
    pub fn cell_at_lonlat(&self, lon: f64, lat: f64) -> Option<Cell> {
        let [fc, fr] = self.fractional_cell(lon, lat);
        let (c, r) = (fc.round(), fr.round());
        if !fc.is_finite() || !fr.is_finite() || (fc - c).abs() > 0.1 || (fr - r).abs() > 0.1 {
            return None;
        }
        self.checked_cell(c as i64, r as i64)
    }

    /// The cell whose centre is nearest (`lon`, `lat`) and the distance to that centre in
    /// cells; `None` for a point more than half a cell beyond the outer centres.
    pub fn nearest_cell(&self, lon: f64, lat: f64) -> Option<(Cell, f64)> {
        let [fc, fr] = self.fractional_cell(lon, lat);
        let (c, r) = (fc.round(), fr.round());
        if !(c.is_finite() && r.is_finite()) {
            return None;
        }
        let cell = self.checked_cell(c as i64, r as i64)?;
        Some((cell, (fc - c).hypot(fr - r)))
    }

    /// (`lon`, `lat`) in cells east and north of the south-west cell's centre (not rounded):
    /// where an off-grid point such as a vehicle's logged position falls.
    pub fn fractional_cell(&self, lon: f64, lat: f64) -> [f64; 2] {
        [
            (lon - self.lon0) * self.metric.lon_deg_m / self.dx_m,
            (lat - self.lat0) * self.metric.lat_deg_m / self.dy_m,
        ]
    }

    /// A grid with the same shape, cells and metric whose south-west cell is at (`lon0`,
    /// `lat0`).
    pub fn with_origin(&self, lon0: f64, lat0: f64) -> Result<Grid> {
        Grid::with_metric(
            self.cols,
            self.rows,
            [self.dx_m, self.dy_m],
            lon0,
            lat0,
            self.metric,
        )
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

    #[test]
    fn a_grid_of_oblong_cells_in_its_own_metric_converts_and_round_trips() {
        let m = Metric::wgs84_at(49.0).unwrap();
        let g = Grid::with_metric(5, 4, [12.5, 10.0], -4.2, 49.0, m).unwrap();
        assert!(!g.is_square());
        assert_eq!(g.xy_m(Cell::new(4, 3)), [50.0, 30.0]);
        let [lon, lat] = g.lonlat(Cell::new(2, 1));
        assert!((lon - (-4.2 + 25.0 / m.lon_deg_m)).abs() < 1e-15);
        assert!((lat - (49.0 + 10.0 / m.lat_deg_m)).abs() < 1e-15);
        for c in g.cells() {
            let [lon, lat] = g.lonlat(c);
            assert_eq!(g.cell_at_lonlat(lon, lat), Some(c));
        }
        assert_eq!(g.xy_grid(Cell::new(4, 3)), [40.0, 30.0]);
    }

    #[test]
    fn at_49_north_the_papers_degree_of_longitude_is_26_percent_too_long() {
        // The issue's example: the paper's fixed factors are 26% wrong in longitude at 49 N.
        let m = Metric::wgs84_at(49.0).unwrap();
        let wrong = LON_DEG_M / m.lon_deg_m - 1.0;
        assert!((0.25..0.27).contains(&wrong), "{wrong}");
        // Near the paper's latitude the two agree to about 5e-5 (the paper's are not WGS84's).
        let near = Metric::wgs84_at(34.086).unwrap();
        assert!((near.lon_deg_m / LON_DEG_M - 1.0).abs() < 1e-4);
        assert!((near.lat_deg_m / LAT_DEG_M - 1.0).abs() < 1e-5);
        assert!(Metric::wgs84_at(89.5).is_err());
        assert!(Metric::wgs84_at(f64::NAN).is_err());
    }

    #[test]
    fn a_local_grid_takes_the_metric_of_its_middle_latitude() {
        let g = Grid::local(11, 201, [500.0, 500.0], 5.0, 60.0).unwrap();
        let mid = 60.0 + 100.0 * 500.0 / g.metric().lat_deg_m;
        let want = Metric::wgs84_at(mid).unwrap();
        assert!((g.metric().lon_deg_m / want.lon_deg_m - 1.0).abs() < 1e-6);
        assert!(Grid::local(3, 3, [0.0, 1.0], 0.0, 0.0).is_err());
    }

    #[test]
    fn square_paper_metric_grids_serialise_as_before_and_others_carry_cells_and_metric() {
        let json = serde_json::to_string(&Grid::paper()).unwrap();
        assert_eq!(
            json,
            r#"{"cols":41,"rows":21,"spacing_m":10.0,"lon0":-118.5,"lat0":34.086}"#
        );
        let m = Metric {
            lon_deg_m: 70000.0,
            lat_deg_m: 111000.0,
        };
        let g = Grid::with_metric(3, 2, [20.0, 10.0], 1.0, 2.0, m).unwrap();
        let json = serde_json::to_string(&g).unwrap();
        assert_eq!(
            json,
            r#"{"cols":3,"rows":2,"dx_m":20.0,"dy_m":10.0,"lon0":1.0,"lat0":2.0,"lon_deg_m":70000.0,"lat_deg_m":111000.0}"#
        );
        assert_eq!(serde_json::from_str::<Grid>(&json).unwrap(), g);
        for bad in [
            r#"{"cols":3,"rows":2,"spacing_m":1,"dx_m":1,"dy_m":1,"lon0":0,"lat0":0}"#,
            r#"{"cols":3,"rows":2,"dx_m":1,"lon0":0,"lat0":0}"#,
            r#"{"cols":3,"rows":2,"spacing_m":1,"lon0":0,"lat0":0,"lon_deg_m":1}"#,
            r#"{"cols":3,"rows":2,"dx_m":1,"dy_m":-1,"lon0":0,"lat0":0}"#,
        ] {
            assert!(serde_json::from_str::<Grid>(bad).is_err(), "{bad}");
        }
    }
}
