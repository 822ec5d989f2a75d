//! The Mission (core's ask/tell state machine, its budget and path rule) and the View a
//! planner is given, built in-process from a mission or from one `view` line of the exec
//! protocol, so a Python planner sees the same object either way.

use std::time::Instant;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use serde::Deserialize;
use tidepool_core::grid::{Cell, Grid, Metric};
use tidepool_core::path::{Chart, Mission, MissionConfig, MissionView, Routes, reachable_from};
use tidepool_core::record::StepRecord;
use tidepool_core::simulate::{RunIdentity, mission_record};
use tidepool_core::{Error, Sample};
use tidepool_external::protocol::{self, ToPlanner};

use crate::arrays::{self, checked_cell};
use crate::error::{IntoPy, invalid, to_py};
use crate::field::PyField;
use crate::records::{self, PyRunRecord};

/// What a planner may see before choosing the next waypoint: the grid's size, the start
/// and position, what is left of the budget, the waypoints and samples so far and the
/// land; never the truth. A snapshot: it does not change when the mission moves on.
#[pyclass(frozen, module = "tidepool", name = "View")]
pub struct PyView {
    grid: Grid,
    land: Option<Vec<bool>>,
    /// Water reachable from the start (empty without land).
    reachable: Vec<bool>,
    routes: Routes,
    start: Cell,
    position: Cell,
    samples: Vec<Sample>,
    revealed: Vec<bool>,
    waypoints: Vec<Cell>,
    budget_left: usize,
    waypoints_left: usize,
    metres_left: Option<f64>,
    cache_waypoints: PyOnceLock<Py<PyArray2<i64>>>,
    cache_cells: PyOnceLock<Py<PyArray2<i64>>>,
    cache_values: PyOnceLock<Py<PyArray1<f64>>>,
    cache_land: PyOnceLock<Option<Py<PyArray2<bool>>>>,
}

/// One `view` message of the exec protocol (tidepool-external's `protocol::View`).
#[derive(Deserialize)]
struct ViewLine {
    #[serde(rename = "type")]
    kind: String,
    protocol: u32,
    grid: GridLine,
    start: [usize; 2],
    position: [usize; 2],
    budget_left: usize,
    waypoints_left: usize,
    metres_left: Option<f64>,
    waypoints: Vec<[usize; 2]>,
    samples: Vec<(usize, usize, f64)>,
    land: Option<Vec<[usize; 2]>>,
}

#[derive(Deserialize)]
struct GridLine {
    cols: usize,
    rows: usize,
    dx_m: f64,
    dy_m: f64,
}

impl PyView {
    /// A snapshot of a mission's view.
    pub fn of(view: &MissionView<'_>) -> PyView {
        let grid = *view.grid;
        let land = view.chart.land().map(<[bool]>::to_vec);
        let reachable = match land {
            Some(_) => (0..grid.len())
                .map(|i| view.chart.can_visit_index(i))
                .collect(),
            None => Vec::new(),
        };
        PyView::new(
            grid,
            land,
            reachable,
            view.routes.clone(),
            view.start,
            view.position,
            view.samples.to_vec(),
            view.revealed.to_vec(),
            view.waypoints.to_vec(),
            (view.budget_left, view.waypoints_left, view.metres_left),
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn new(
        grid: Grid,
        land: Option<Vec<bool>>,
        reachable: Vec<bool>,
        routes: Routes,
        start: Cell,
        position: Cell,
        samples: Vec<Sample>,
        revealed: Vec<bool>,
        waypoints: Vec<Cell>,
        (budget_left, waypoints_left, metres_left): (usize, usize, Option<f64>),
    ) -> PyView {
        PyView {
            grid,
            land,
            reachable,
            routes,
            start,
            position,
            samples,
            revealed,
            waypoints,
            budget_left,
            waypoints_left,
            metres_left,
            cache_waypoints: PyOnceLock::new(),
            cache_cells: PyOnceLock::new(),
            cache_values: PyOnceLock::new(),
            cache_land: PyOnceLock::new(),
        }
    }

    /// The core's view of this snapshot, for its path rule.
    pub fn mission_view(&self) -> MissionView<'_> {
        let chart = match &self.land {
            Some(l) => Chart::with_land(&self.grid, l, &self.reachable),
            None => Chart::open(&self.grid),
        };
        MissionView {
            grid: &self.grid,
            chart,
            routes: &self.routes,
            start: self.start,
            position: self.position,
            samples: &self.samples,
            revealed: &self.revealed,
            waypoints: &self.waypoints,
            budget_left: self.budget_left,
            waypoints_left: self.waypoints_left,
            metres_left: self.metres_left,
        }
    }

    fn parse(line: &str) -> tidepool_core::Result<PyView> {
        let bad = |m: String| Error::invalid("line", m);
        let v: ViewLine = serde_json::from_str(line.trim())
            .map_err(|e| bad(format!("not a view message of the exec protocol: {e}")))?;
        if v.kind != "view" {
            return Err(bad(format!("a {:?} message, not a view", v.kind)));
        }
        if v.protocol != protocol::PROTOCOL {
            return Err(bad(format!(
                "protocol {}, this package speaks {}",
                v.protocol,
                protocol::PROTOCOL
            )));
        }
        let paper = Grid::paper();
        let grid = Grid::with_metric(
            v.grid.cols,
            v.grid.rows,
            [v.grid.dx_m, v.grid.dy_m],
            paper.lon0(),
            paper.lat0(),
            Metric::PAPER,
        )?;
        let cell = |c: [usize; 2], what: &str| -> tidepool_core::Result<Cell> {
            let cell = Cell::new(c[0], c[1]);
            if grid.contains(cell) {
                Ok(cell)
            } else {
                Err(Error::invalid(
                    what,
                    format!("{cell} is off the {} x {} grid", grid.cols(), grid.rows()),
                ))
            }
        };
        let start = cell(v.start, "start")?;
        let position = cell(v.position, "position")?;
        let waypoints = v
            .waypoints
            .iter()
            .map(|&c| cell(c, "waypoints"))
            .collect::<tidepool_core::Result<Vec<_>>>()?;
        let mut revealed = vec![false; grid.len()];
        let mut samples = Vec::with_capacity(v.samples.len());
        for &(c, r, value) in &v.samples {
            let at = cell([c, r], "samples")?;
            let i = grid.index(at);
            if revealed[i] {
                return Err(Error::invalid("samples", format!("{at} is sampled twice")));
            }
            revealed[i] = true;
            samples.push(Sample { cell: at, value });
        }
        let land = match &v.land {
            None => None,
            Some(cells) => {
                let mut flags = vec![false; grid.len()];
                for &c in cells {
                    flags[grid.index(cell(c, "land")?)] = true;
                }
                for (what, at) in [("start", start), ("position", position)] {
                    if flags[grid.index(at)] {
                        return Err(Error::invalid(what, format!("{at} is land")));
                    }
                }
                flags.contains(&true).then_some(flags)
            }
        };
        let reachable = match &land {
            Some(l) => reachable_from(&grid, l, start),
            None => Vec::new(),
        };
        let routes = match &land {
            Some(l) => Chart::with_land(&grid, l, &reachable).routes_from(position),
            None => Chart::open(&grid).routes_from(position),
        };
        Ok(PyView::new(
            grid,
            land,
            reachable,
            routes,
            start,
            position,
            samples,
            revealed,
            waypoints,
            (v.budget_left, v.waypoints_left, v.metres_left),
        ))
    }
}

#[pymethods]
impl PyView {
    /// The same View from one `view` line of the exec protocol (what a planner behind
    /// `--planner exec:` or `py:` reads on its standard input).
    #[staticmethod]
    fn from_json(line: &str) -> PyResult<PyView> {
        PyView::parse(line).py_err()
    }

    /// This view as the exec protocol's `view` line (one JSON object, no newline).
    fn to_json(&self) -> PyResult<String> {
        let msg = ToPlanner::View(protocol::View::of(&self.mission_view()));
        serde_json::to_string(&msg).map_err(|e| invalid("view", e))
    }

    /// Columns of the grid.
    #[getter]
    fn cols(&self) -> usize {
        self.grid.cols()
    }

    /// Rows of the grid.
    #[getter]
    fn rows(&self) -> usize {
        self.grid.rows()
    }

    /// Metres between cell centres east-west.
    #[getter]
    fn dx_m(&self) -> f64 {
        self.grid.dx_m()
    }

    /// Metres between cell centres north-south.
    #[getter]
    fn dy_m(&self) -> f64 {
        self.grid.dy_m()
    }

    /// The start cell, `(col, row)`.
    #[getter]
    fn start(&self) -> (usize, usize) {
        (self.start.col, self.start.row)
    }

    /// Where the vehicle is: the last waypoint (or where a budget in metres stopped it),
    /// or the start.
    #[getter]
    fn position(&self) -> (usize, usize) {
        (self.position.col, self.position.row)
    }

    /// Cells that may still be revealed.
    #[getter]
    fn budget_left(&self) -> usize {
        self.budget_left
    }

    /// Waypoints that may still be set.
    #[getter]
    fn waypoints_left(&self) -> usize {
        self.waypoints_left
    }

    /// Track length left, metres, under a budget in metres; None otherwise.
    #[getter]
    fn metres_left(&self) -> Option<f64> {
        self.metres_left
    }

    /// Waypoints so far, int64 `(k, 2)` of `(col, row)` (read-only).
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        cached(py, &self.cache_waypoints, || {
            arrays::cells(py, self.waypoints.iter().copied())
        })
    }

    /// Cells sampled so far in collection order, int64 `(n, 2)` of `(col, row)`.
    #[getter]
    fn sample_cells<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        cached(py, &self.cache_cells, || {
            arrays::cells(py, self.samples.iter().map(|s| s.cell))
        })
    }

    /// The values sampled, float64 `(n,)`, in the order of `sample_cells`.
    #[getter]
    fn sample_values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        cached(py, &self.cache_values, || {
            arrays::values(py, self.samples.iter().map(|s| s.value).collect())
        })
    }

    /// Land flags, bool `(rows, cols)`, or None when the area has no land.
    #[getter]
    fn land<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<bool>>>> {
        let a = self.cache_land.get_or_try_init(py, || -> PyResult<_> {
            self.land
                .as_ref()
                .map(|l| readonly(arrays::grid_flags(py, &self.grid, l)).map(Bound::unbind))
                .transpose()
        })?;
        Ok(a.as_ref().map(|a| a.bind(py).clone()))
    }

    /// Revealed flags, bool `(rows, cols)` (a new array each time).
    #[getter]
    fn revealed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        arrays::grid_flags(py, &self.grid, &self.revealed)
    }

    /// True when `(col, row)` may be the next waypoint: on the grid, water, reachable.
    fn can_visit(&self, col: i64, row: i64) -> bool {
        self.grid
            .checked_cell(col, row)
            .is_some_and(|c| self.mission_view().can_visit(c))
    }

    /// The cells setting `(col, row)` next would reveal, in travel order, int64 `(k, 2)`
    /// (core's path rule and the budget left); empty for a cell that cannot be visited.
    fn would_reveal<'py>(&self, py: Python<'py>, col: i64, row: i64) -> Bound<'py, PyArray2<i64>> {
        let cells = match self.grid.checked_cell(col, row) {
            Some(c) => self.mission_view().would_reveal(c),
            None => Vec::new(),
        };
        arrays::cells(py, cells.into_iter())
    }

    /// The cells travelled from the position to `(col, row)`, int64 `(k, 2)` (the straight
    /// segment, or round land), or None when it cannot be reached.
    fn route<'py>(&self, py: Python<'py>, col: i64, row: i64) -> Option<Bound<'py, PyArray2<i64>>> {
        let c = self.grid.checked_cell(col, row)?;
        self.mission_view()
            .route(c)
            .map(|r| arrays::cells(py, r.into_iter()))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        let Ok(o) = other.cast::<PyView>() else {
            return false;
        };
        let o = o.get();
        self.grid.cols() == o.grid.cols()
            && self.grid.rows() == o.grid.rows()
            && self.grid.dx_m() == o.grid.dx_m()
            && self.grid.dy_m() == o.grid.dy_m()
            && self.land == o.land
            && self.reachable == o.reachable
            && self.start == o.start
            && self.position == o.position
            && self.samples == o.samples
            && self.revealed == o.revealed
            && self.waypoints == o.waypoints
            && self.budget_left == o.budget_left
            && self.waypoints_left == o.waypoints_left
            && self.metres_left == o.metres_left
    }

    fn __repr__(&self) -> String {
        format!(
            "View(cols={}, rows={}, position={:?}, samples={}, budget_left={}, waypoints_left={})",
            self.grid.cols(),
            self.grid.rows(),
            self.position(),
            self.samples.len(),
            self.budget_left,
            self.waypoints_left
        )
    }
}

/// `a` made read-only.
fn readonly<T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: Bound<'_, numpy::PyArray<T, D>>,
) -> PyResult<Bound<'_, numpy::PyArray<T, D>>> {
    use numpy::PyArrayMethods;
    let ro = a.readwrite().make_nonwriteable();
    Ok(ro.as_borrowed().to_owned())
}

/// The array in `cell`, made (read-only) on first use.
fn cached<'py, T: numpy::Element, D: numpy::ndarray::Dimension>(
    py: Python<'py>,
    cell: &PyOnceLock<Py<numpy::PyArray<T, D>>>,
    make: impl FnOnce() -> Bound<'py, numpy::PyArray<T, D>>,
) -> PyResult<Bound<'py, numpy::PyArray<T, D>>> {
    let a = cell.get_or_try_init(py, || readonly(make()).map(Bound::unbind))?;
    Ok(a.bind(py).clone())
}

/// What one `tell` revealed: the new cells in travel order, their true values, and
/// whether the budget cut the leg short.
#[pyclass(frozen, module = "tidepool", name = "Reveal")]
pub struct PyReveal {
    samples: Vec<Sample>,
    /// True when the budget (cells or metres) ran out before the end of the leg.
    #[pyo3(get)]
    truncated: bool,
}

#[pymethods]
impl PyReveal {
    /// The newly revealed cells, int64 `(k, 2)` of `(col, row)`, in travel order.
    #[getter]
    fn cells<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::cells(py, self.samples.iter().map(|s| s.cell))
    }

    /// Their true values, float64 `(k,)`.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::values(py, self.samples.iter().map(|s| s.value).collect())
    }

    /// The samples as `(col, row, value)` tuples.
    fn samples(&self) -> Vec<(usize, usize, f64)> {
        samples_list(&self.samples)
    }

    fn __len__(&self) -> usize {
        self.samples.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Reveal(cells={}, truncated={})",
            self.samples.len(),
            if self.truncated { "True" } else { "False" }
        )
    }
}

fn samples_list(s: &[Sample]) -> Vec<(usize, usize, f64)> {
    s.iter()
        .map(|s| (s.cell.col, s.cell.row, s.value))
        .collect()
}

/// A mission in progress over a true field: core's `Mission` (its budget of revealed cells
/// or metres, waypoint limit, start and path rule), driven by `view()` and `tell()`.
#[pyclass(module = "tidepool", name = "Mission")]
pub struct PyMission {
    inner: Mission,
    /// One record per waypoint told, for [`PyMission::record`].
    steps: Vec<StepRecord>,
    /// When the mission was made or last told a waypoint: a step's decision time.
    since: Instant,
}

/// A mission's rules from the keyword arguments shared by `Mission` and `simulate`.
pub fn config(
    grid: &Grid,
    budget: usize,
    max_waypoints: usize,
    start: Option<&Bound<'_, PyAny>>,
    budget_m: Option<f64>,
) -> PyResult<MissionConfig> {
    let start = match start {
        None => None,
        Some(s) => {
            let (c, r) = arrays::pair(s, "start")?;
            Some(checked_cell(grid, c, r, "start")?)
        }
    };
    Ok(MissionConfig {
        budget: if budget_m.is_some() && budget == 0 {
            usize::MAX
        } else {
            budget
        },
        max_waypoints,
        start,
        budget_m,
    })
}

#[pymethods]
impl PyMission {
    /// A mission over `field`: `budget` revealed cells (the paper: 190), at most
    /// `max_waypoints` (the paper's robot: 40), from `start` (`(col, row)`; default the
    /// top-left cell), with an optional budget of track length `budget_m` in metres (then
    /// `budget=0` means no cell limit).
    #[new]
    #[pyo3(signature = (field, *, budget = 190, max_waypoints = 40, start = None, budget_m = None))]
    fn new(
        field: &Bound<'_, PyField>,
        budget: usize,
        max_waypoints: usize,
        start: Option<&Bound<'_, PyAny>>,
        budget_m: Option<f64>,
    ) -> PyResult<Self> {
        let truth = field.get().inner.clone();
        let cfg = config(truth.grid(), budget, max_waypoints, start, budget_m)?;
        Ok(PyMission {
            inner: Mission::new(truth, cfg).py_err()?,
            steps: Vec::new(),
            since: Instant::now(),
        })
    }

    /// What a planner may see now (a snapshot).
    fn view(&self) -> PyView {
        PyView::of(&self.inner.view())
    }

    /// Travels to `waypoint` (`(col, row)`) by the path rule, revealing the cells not seen
    /// before until the budget runs out; what it revealed. An error (and no change) for a
    /// cell off the grid, on land or unreachable, or when the mission is done.
    fn tell(&mut self, waypoint: &Bound<'_, PyAny>) -> PyResult<PyReveal> {
        let (c, r) = arrays::pair(waypoint, "waypoint")?;
        let cell = checked_cell(self.inner.grid(), c, r, "waypoint")?;
        let seconds = self.since.elapsed().as_secs_f64();
        let rev = self.inner.tell(cell).map_err(to_py)?;
        self.since = Instant::now();
        self.steps.push(StepRecord {
            waypoint: cell,
            revealed: rev.samples.len(),
            samples_after: self.inner.samples().len(),
            truncated: rev.truncated,
            fit: None,
            note: None,
            seconds,
            suggestion: None,
        });
        Ok(PyReveal {
            samples: rev.samples,
            truncated: rev.truncated,
        })
    }

    /// True once the budget or the waypoint limit is used up (or `finish()` was called).
    #[getter]
    fn done(&self) -> bool {
        self.inner.is_done()
    }

    /// Ends the mission early.
    fn finish(&mut self) {
        self.inner.finish();
    }

    /// The finished mission as a run record, the same as `simulate` writes (one step per
    /// waypoint, its decision time the time since the previous `tell`), for `write_runs`,
    /// `evaluate` and `report`. `scenario` is the field's number in the scenario set the
    /// run is scored against. An error while the mission is not done (`finish()` ends it).
    #[pyo3(signature = (*, scenario, who, kind = "robot", seed = 0))]
    fn record(&self, scenario: usize, who: String, kind: &str, seed: u64) -> PyResult<PyRunRecord> {
        if !self.inner.is_done() {
            return Err(invalid(
                "mission",
                "not done: tell waypoints until the budget or the waypoint limit is spent, or call finish()",
            ));
        }
        if scenario == 0 {
            return Err(invalid("scenario", "0: scenarios are numbered from 1"));
        }
        if who.trim().is_empty() {
            return Err(invalid(
                "who",
                "empty: the run's planner or participant name",
            ));
        }
        let id = RunIdentity {
            who,
            kind: records::kind("kind", kind)?,
            seed,
        };
        Ok(mission_record(&self.inner, self.steps.clone(), scenario, id, None).into())
    }

    /// Samples so far as `(col, row, value)` tuples, in collection order.
    #[getter]
    fn samples(&self) -> Vec<(usize, usize, f64)> {
        samples_list(self.inner.samples())
    }

    /// Cells sampled so far, int64 `(n, 2)`.
    #[getter]
    fn sample_cells<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::cells(py, self.inner.samples().iter().map(|s| s.cell))
    }

    /// Values sampled so far, float64 `(n,)`.
    #[getter]
    fn sample_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::values(py, self.inner.samples().iter().map(|s| s.value).collect())
    }

    /// Waypoints set so far, int64 `(k, 2)`.
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::cells(py, self.inner.waypoints().iter().copied())
    }

    /// Every cell travelled so far, the start first, int64 `(t, 2)`.
    #[getter]
    fn track<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::cells(py, self.inner.track().iter().copied())
    }

    /// The current position, `(col, row)`.
    #[getter]
    fn position(&self) -> (usize, usize) {
        let p = self.inner.position();
        (p.col, p.row)
    }

    /// The start cell (the water cell nearest the one asked for), `(col, row)`.
    #[getter]
    fn start(&self) -> (usize, usize) {
        let p = self.inner.start();
        (p.col, p.row)
    }

    /// Cells that may still be revealed.
    #[getter]
    fn budget_left(&self) -> usize {
        self.inner.budget_left()
    }

    /// The cell budget (all reachable water under a budget in metres).
    #[getter]
    fn budget(&self) -> usize {
        self.inner.config().budget
    }

    /// The waypoint limit.
    #[getter]
    fn max_waypoints(&self) -> usize {
        self.inner.config().max_waypoints
    }

    /// The budget of track length, metres, or None.
    #[getter]
    fn budget_m(&self) -> Option<f64> {
        self.inner.config().budget_m
    }

    /// Track length travelled so far, metres.
    #[getter]
    fn travelled_m(&self) -> f64 {
        self.inner.travelled_m()
    }

    fn __repr__(&self) -> String {
        format!(
            "Mission(position={:?}, samples={}, budget_left={}, done={})",
            self.position(),
            self.inner.samples().len(),
            self.inner.budget_left(),
            if self.inner.is_done() {
                "True"
            } else {
                "False"
            }
        )
    }
}

/// Registers the classes of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMission>()?;
    m.add_class::<PyView>()?;
    m.add_class::<PyReveal>()?;
    Ok(())
}
