//! Fields (a value per grid cell, and land) and scenario sets: made from NumPy, generated
//! as the paper's, read and written in the project's own formats.

use std::path::PathBuf;

use numpy::ndarray::ArrayView2;
use numpy::{PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use tidepool_core::grid::{CoordFrame, Grid, Metric};
use tidepool_core::io::{self, LoadedScenario};
use tidepool_core::scenario::{CountRange, Family, Interval, MixtureOverrides, study_specs};

use crate::arrays::{self, json_to_py};
use crate::error::{IntoPy, invalid};

/// Values on a grid of `cols` x `rows` cells, and which cells are land. The core's `Field`,
/// immutable: `values` and `land` are read-only NumPy views of its memory.
#[pyclass(frozen, module = "tidepool", name = "Field")]
pub struct PyField {
    /// The library's field.
    pub inner: tidepool_core::Field,
}

impl PyField {
    /// A Python object for `inner`.
    pub fn wrap(py: Python<'_>, inner: tidepool_core::Field) -> PyResult<Py<PyField>> {
        Py::new(py, PyField { inner })
    }
}

/// A read-only `(rows, cols)` NumPy view of `data` (flat-index order), kept alive by `owner`.
fn view_of<'py, T: numpy::Element>(
    owner: &Bound<'py, PyField>,
    data: &[T],
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let g = owner.get().inner.grid();
    let view =
        ArrayView2::from_shape((g.rows(), g.cols()), data).map_err(|e| invalid("field", e))?;
    // SAFETY: the field is frozen (never changed or reallocated) and owned by `owner`,
    // which the array keeps alive as its base.
    let a = unsafe { PyArray2::borrow_from_array(&view, owner.clone().into_any()) };
    let ro = a.readwrite().make_nonwriteable();
    Ok(ro.as_borrowed().to_owned())
}

fn frame(name: &str) -> PyResult<CoordFrame> {
    name.parse::<CoordFrame>()
        .map_err(|e| invalid("frame", format!("{e} (one of m, deg, grid)")))
}

#[pymethods]
impl PyField {
    /// A field from a `(rows, cols)` array (row 0 the south edge, column 0 the west edge)
    /// on cells `dx_m` x `dy_m` metres whose south-west cell is at (`lon0`, `lat0`) (the
    /// paper's origin by default), with an optional `(rows, cols)` bool `land` mask.
    #[new]
    #[pyo3(signature = (values, *, dx_m = 10.0, dy_m = None, land = None, lon0 = None, lat0 = None))]
    fn new(
        values: &Bound<'_, PyAny>,
        dx_m: f64,
        dy_m: Option<f64>,
        land: Option<&Bound<'_, PyAny>>,
        lon0: Option<f64>,
        lat0: Option<f64>,
    ) -> PyResult<Self> {
        let a = arrays::f64_array(values, "values")?;
        let shape = a.shape().to_vec();
        if shape.len() != 2 {
            return Err(invalid(
                "values",
                format!("expected a (rows, cols) array, got shape {shape:?}"),
            ));
        }
        let (rows, cols) = (shape[0], shape[1]);
        let paper = Grid::paper();
        let grid = Grid::with_metric(
            cols,
            rows,
            [dx_m, dy_m.unwrap_or(dx_m)],
            lon0.unwrap_or(paper.lon0()),
            lat0.unwrap_or(paper.lat0()),
            Metric::PAPER,
        )
        .py_err()?;
        let v = a
            .readonly()
            .as_slice()
            .map_err(|e| invalid("values", e))?
            .to_vec();
        let field = match land {
            None => tidepool_core::Field::new(grid, v),
            Some(l) => {
                let m = arrays::bool_array(l, "land")?;
                if m.shape() != [rows, cols] {
                    return Err(invalid(
                        "land",
                        format!("shape {:?} differs from the values' {shape:?}", m.shape()),
                    ));
                }
                let flags = m
                    .readonly()
                    .as_slice()
                    .map_err(|e| invalid("land", e))?
                    .to_vec();
                tidepool_core::Field::with_land(grid, v, flags)
            }
        }
        .py_err()?;
        Ok(PyField { inner: field })
    }

    /// Columns (west to east).
    #[getter]
    fn cols(&self) -> usize {
        self.inner.grid().cols()
    }

    /// Rows (south to north).
    #[getter]
    fn rows(&self) -> usize {
        self.inner.grid().rows()
    }

    /// Metres between neighbouring cell centres east-west.
    #[getter]
    fn dx_m(&self) -> f64 {
        self.inner.grid().dx_m()
    }

    /// Metres between neighbouring cell centres north-south.
    #[getter]
    fn dy_m(&self) -> f64 {
        self.inner.grid().dy_m()
    }

    /// Longitude of the south-west cell, degrees.
    #[getter]
    fn lon0(&self) -> f64 {
        self.inner.grid().lon0()
    }

    /// Latitude of the south-west cell, degrees.
    #[getter]
    fn lat0(&self) -> f64 {
        self.inner.grid().lat0()
    }

    /// `(rows, cols)`, the shape of `values`.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.rows(), self.cols())
    }

    /// The values as a read-only float64 `(rows, cols)` view (no copy); NaN on land.
    #[getter]
    fn values<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        view_of(slf, slf.get().inner.values())
    }

    /// Land flags as a read-only bool `(rows, cols)` array (a view; all False without land).
    #[getter]
    fn land<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        match slf.get().inner.land() {
            Some(l) => view_of(slf, l),
            None => {
                let g = slf.get().inner.grid();
                Ok(PyArray2::zeros(slf.py(), [g.rows(), g.cols()], false))
            }
        }
    }

    /// True when some cell is land.
    #[getter]
    fn has_land(&self) -> bool {
        self.inner.land().is_some()
    }

    /// Cells that are water (all of them without land).
    #[getter]
    fn water_count(&self) -> usize {
        self.inner.water_count()
    }

    /// The value at `(col, row)` (NaN on land); an error off the grid.
    fn at(&self, col: i64, row: i64) -> PyResult<f64> {
        let c = arrays::checked_cell(self.inner.grid(), col, row, "cell")?;
        Ok(self.inner.at(c))
    }

    /// Every cell's coordinates in flat-index order (`cols * row + col`), `(rows*cols, 2)`,
    /// in `frame`: `m` (metres east and north of the south-west cell), `deg` (lon, lat) or
    /// `grid` (10 units per cell: what the planners' and the evaluation's GP see).
    #[pyo3(signature = (frame = "grid"))]
    fn coords<'py>(&self, py: Python<'py>, frame: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self::frame(frame)?;
        let flat: Vec<f64> = self
            .inner
            .grid()
            .all_coords(f)
            .into_iter()
            .flatten()
            .collect();
        let n = flat.len() / 2;
        let a = numpy::ndarray::Array2::from_shape_vec((n, 2), flat)
            .map_err(|e| invalid("frame", e))?;
        Ok(PyArray2::from_owned_array(py, a))
    }

    /// Longitude and latitude of cell `(col, row)`.
    fn lonlat(&self, col: i64, row: i64) -> PyResult<(f64, f64)> {
        let c = arrays::checked_cell(self.inner.grid(), col, row, "cell")?;
        let [lon, lat] = self.inner.grid().lonlat(c);
        Ok((lon, lat))
    }

    /// The field as the project's JSON (grid, then values with land as null).
    fn to_json(&self) -> String {
        io::field_json(&self.inner)
    }

    /// A field from the project's JSON ([`Field.to_json`]).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(PyField {
            inner: io::parse_field_json(text, "<json>").py_err()?,
        })
    }

    /// The field as the original study's CSV (3 header lines, `longitude,latitude,value`).
    fn to_csv(&self) -> String {
        io::field_csv(&self.inner)
    }

    /// A field from the original study's CSV text.
    #[staticmethod]
    fn from_csv(text: &str) -> PyResult<Self> {
        Ok(PyField {
            inner: io::parse_field_csv(text, "<csv>").py_err()?,
        })
    }

    /// Reads a field file: `.json` in the project's JSON, anything else as the original CSV.
    #[staticmethod]
    fn read(path: PathBuf) -> PyResult<Self> {
        let inner = if path.extension().is_some_and(|e| e == "json") {
            io::read_field_json(&path)
        } else {
            io::read_field_csv(&path)
        }
        .py_err()?;
        Ok(PyField { inner })
    }

    /// Writes the field: `.json` in the project's JSON, anything else as the original CSV.
    fn write(&self, path: PathBuf) -> PyResult<()> {
        if path.extension().is_some_and(|e| e == "json") {
            io::write_field_json(&path, &self.inner)
        } else {
            io::write_field_csv(&path, &self.inner)
        }
        .py_err()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyField>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let g = self.inner.grid();
        format!(
            "Field(cols={}, rows={}, dx_m={}, dy_m={}, land={})",
            g.cols(),
            g.rows(),
            g.dx_m(),
            g.dy_m(),
            self.inner.land().is_some()
        )
    }
}

/// One scenario of a set: its number, family, true field, and how it was made.
#[pyclass(frozen, module = "tidepool", name = "Scenario")]
pub struct PyScenario {
    /// Scenario number (1-based).
    #[pyo3(get)]
    pub id: usize,
    family: Family,
    /// The true field.
    #[pyo3(get)]
    pub field: Py<PyField>,
    /// File name inside a scenario folder.
    #[pyo3(get)]
    pub file: String,
    /// The scenario's own seed, when generated.
    #[pyo3(get)]
    pub seed: Option<u64>,
    spec: Option<tidepool_core::scenario::ScenarioSpec>,
}

impl PyScenario {
    fn wrap(py: Python<'_>, s: LoadedScenario) -> PyResult<Py<PyScenario>> {
        Py::new(
            py,
            PyScenario {
                id: s.id,
                family: s.family,
                field: PyField::wrap(py, s.field)?,
                file: s.file,
                seed: s.seed,
                spec: s.spec,
            },
        )
    }

    /// The library's scenario (a copy of the field).
    pub fn loaded(&self) -> LoadedScenario {
        LoadedScenario {
            id: self.id,
            family: self.family,
            field: self.field.get().inner.clone(),
            file: self.file.clone(),
            seed: self.seed,
            spec: self.spec.clone(),
        }
    }

    /// The family as its serialised name.
    pub fn family(&self) -> Family {
        self.family
    }
}

#[pymethods]
impl PyScenario {
    /// A scenario of one's own: `field` numbered `id`, family `field` (an imported one).
    #[new]
    #[pyo3(signature = (id, field, *, family = "field"))]
    fn new(id: usize, field: Py<PyField>, family: &str) -> PyResult<Self> {
        if id == 0 {
            return Err(invalid("id", "scenario numbers start at 1"));
        }
        let family: Family = serde_json::from_value(serde_json::Value::String(family.into()))
            .map_err(|_| invalid("family", format!("{family:?}: one of gp, mixture, field")))?;
        Ok(PyScenario {
            id,
            family,
            field,
            file: format!("scenario_{id:02}.csv"),
            seed: None,
            spec: None,
        })
    }

    /// `gp` (GP draw), `mixture` (Gaussian mixture) or `field` (not generated).
    #[getter(family)]
    fn family_name(&self) -> String {
        serde_json::to_value(self.family)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }

    /// How it was generated (the manifest's spec, as a dict), or None.
    #[getter]
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.spec.as_ref().map(|s| json_to_py(py, s)).transpose()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(id={}, family={:?}, file={:?}, seed={})",
            self.id,
            self.family_name(),
            self.file,
            self.seed.map_or("None".into(), |s| s.to_string())
        )
    }
}

fn interval(v: Option<(f64, f64)>) -> Option<Interval> {
    v.map(|(a, b)| Interval::new(a, b))
}

/// The study's scenario set from `seed`: `per_family` GP draws (ids 1..n) then
/// `per_family` Gaussian mixtures, on the paper's 10 m cells, `cols` x `rows` of them;
/// the mixtures' open settings as `(min, max)` pairs. What `tidepool scenarios` makes.
#[pyfunction]
#[pyo3(signature = (seed = 1, *, per_family = 6, cols = 41, rows = 21, mixture_sd = None, mixture_components = None, mixture_elongation = None))]
#[allow(clippy::too_many_arguments)]
pub fn generate_scenarios(
    py: Python<'_>,
    seed: u64,
    per_family: usize,
    cols: usize,
    rows: usize,
    mixture_sd: Option<(f64, f64)>,
    mixture_components: Option<(usize, usize)>,
    mixture_elongation: Option<(f64, f64)>,
) -> PyResult<Vec<Py<PyScenario>>> {
    let mix = MixtureOverrides {
        sd_m: interval(mixture_sd),
        components: mixture_components.map(|(min, max)| CountRange { min, max }),
        elongation: interval(mixture_elongation),
    };
    let set = py
        .detach(|| -> tidepool_core::Result<Vec<LoadedScenario>> {
            let specs = study_specs(per_family, &mix)?;
            let grid = Grid::paper().with_size(cols, rows)?;
            io::generate_scenario_set(&specs, seed, &grid)
        })
        .py_err()?;
    set.into_iter().map(|s| PyScenario::wrap(py, s)).collect()
}

/// The paper's twelve scenarios from `seed` (6 GP draws, 6 mixtures, 41 x 21 cells of 10 m).
#[pyfunction]
#[pyo3(signature = (seed = 1))]
pub fn paper_scenarios(py: Python<'_>, seed: u64) -> PyResult<Vec<Py<PyScenario>>> {
    generate_scenarios(py, seed, 6, 41, 21, None, None, None)
}

/// Writes a scenario folder as `tidepool scenarios` does (field CSVs and `manifest.json`;
/// no pictures), readable by the command line's `--scenarios`.
#[pyfunction]
#[pyo3(signature = (dir, scenarios, master_seed = None))]
pub fn write_scenarios(
    dir: PathBuf,
    scenarios: Vec<Py<PyScenario>>,
    master_seed: Option<u64>,
) -> PyResult<()> {
    let loaded: Vec<LoadedScenario> = scenarios.iter().map(|s| s.get().loaded()).collect();
    io::write_scenario_set(&dir, &loaded, master_seed).py_err()
}

/// Reads a scenario folder (its manifest, or every CSV in it); what the reader had to
/// assume is issued as warnings.
#[pyfunction]
pub fn load_scenarios(py: Python<'_>, dir: PathBuf) -> PyResult<Vec<Py<PyScenario>>> {
    let set = py.detach(|| io::load_scenario_set(&dir)).py_err()?;
    if !set.notes.is_empty() {
        let warnings = py.import("warnings")?;
        for n in &set.notes {
            warnings.call_method1("warn", (n.as_str(),))?;
        }
    }
    set.scenarios
        .into_iter()
        .map(|s| PyScenario::wrap(py, s))
        .collect()
}

/// Scenarios as the library takes them from a Field, a Scenario, or a list of them (a
/// bare Field numbered by its place, from `first_id`); and whether one was given alone.
pub fn truths(obj: &Bound<'_, PyAny>, first_id: usize) -> PyResult<(Vec<LoadedScenario>, bool)> {
    let one = |o: &Bound<'_, PyAny>, id: usize| -> PyResult<LoadedScenario> {
        if let Ok(s) = o.cast::<PyScenario>() {
            return Ok(s.get().loaded());
        }
        if let Ok(f) = o.cast::<PyField>() {
            return Ok(LoadedScenario {
                id,
                family: Family::Field,
                field: f.get().inner.clone(),
                file: format!("scenario_{id:02}.csv"),
                seed: None,
                spec: None,
            });
        }
        Err(invalid(
            "fields",
            format!(
                "expected a Field or a Scenario, got {}",
                arrays::describe(o)
            ),
        ))
    };
    if o_is_single(obj) {
        return Ok((vec![one(obj, first_id)?], true));
    }
    let list = obj
        .try_iter()
        .map_err(|_| invalid("fields", "expected a Field, a Scenario or a list of them"))?;
    let mut out = Vec::new();
    for (i, item) in list.enumerate() {
        out.push(one(&item?, first_id + i)?);
    }
    if out.is_empty() {
        return Err(invalid("fields", "no field given"));
    }
    Ok((out, false))
}

fn o_is_single(obj: &Bound<'_, PyAny>) -> bool {
    obj.cast::<PyScenario>().is_ok() || obj.cast::<PyField>().is_ok()
}

/// Registers the classes and functions of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyField>()?;
    m.add_class::<PyScenario>()?;
    m.add_function(pyo3::wrap_pyfunction!(generate_scenarios, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(paper_scenarios, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(write_scenarios, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(load_scenarios, m)?)?;
    Ok(())
}
