//! NumPy in and out: arrays of cells and values, and array-like arguments checked for
//! shape with errors that name the argument.

use numpy::ndarray::{Array1, Array2};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use tidepool_core::{Cell, Grid};

use crate::error::invalid;

static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

fn numpy(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    NUMPY.import_module(py, "numpy")
}

trait ImportModule {
    fn import_module<'py>(&self, py: Python<'py>, name: &str) -> PyResult<&Bound<'py, PyModule>>;
}

impl ImportModule for PyOnceLock<Py<PyModule>> {
    fn import_module<'py>(&self, py: Python<'py>, name: &str) -> PyResult<&Bound<'py, PyModule>> {
        Ok(self
            .get_or_try_init(py, || py.import(name).map(Bound::unbind))?
            .bind(py))
    }
}

/// Cells as an int64 `(k, 2)` array of `(col, row)`.
pub fn cells<'py>(
    py: Python<'py>,
    cells: impl ExactSizeIterator<Item = Cell>,
) -> Bound<'py, PyArray2<i64>> {
    let k = cells.len();
    let flat: Vec<i64> = cells.flat_map(|c| [c.col as i64, c.row as i64]).collect();
    let a = Array2::from_shape_vec((k, 2), flat).expect("k x 2 values");
    PyArray2::from_owned_array(py, a)
}

/// Values as a float64 `(n,)` array.
pub fn values<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_owned_array(py, Array1::from_vec(v))
}

/// Flat-index flags as a bool `(rows, cols)` array.
pub fn grid_flags<'py>(py: Python<'py>, grid: &Grid, flags: &[bool]) -> Bound<'py, PyArray2<bool>> {
    let a =
        Array2::from_shape_vec((grid.rows(), grid.cols()), flags.to_vec()).expect("rows x cols");
    PyArray2::from_owned_array(py, a)
}

/// Any array-like as a C-contiguous float64 array (`numpy.ascontiguousarray`).
pub fn f64_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let a = numpy(py)?
        .call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| invalid(name, format!("not an array of numbers ({e})")))?;
    Ok(a.cast_into::<PyArrayDyn<f64>>()?)
}

/// Any array-like as a C-contiguous bool array.
pub fn bool_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<bool>>> {
    let py = obj.py();
    let a = numpy(py)?
        .call_method1("ascontiguousarray", (obj, "bool"))
        .map_err(|e| invalid(name, format!("not an array of flags ({e})")))?;
    Ok(a.cast_into::<PyArrayDyn<bool>>()?)
}

/// A float64 `(n, 2)` array-like as points.
pub fn points(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; 2]>> {
    let a = f64_array(obj, name)?;
    let shape = a.shape().to_vec();
    if shape.len() != 2 || shape[1] != 2 {
        return Err(invalid(
            name,
            format!("expected an (n, 2) array, got shape {shape:?}"),
        ));
    }
    let ro = a.readonly();
    let s = ro.as_slice().map_err(|e| invalid(name, e))?;
    Ok(s.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
}

/// A float64 `(n,)` array-like as values.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let a = f64_array(obj, name)?;
    let shape = a.shape().to_vec();
    if shape.len() != 1 {
        return Err(invalid(
            name,
            format!("expected an (n,) array, got shape {shape:?}"),
        ));
    }
    let ro = a.readonly();
    Ok(ro.as_slice().map_err(|e| invalid(name, e))?.to_vec())
}

/// `(col, row)` as a cell of `grid`, or an error naming `name` when it is off the grid.
pub fn checked_cell(grid: &Grid, col: i64, row: i64, name: &str) -> PyResult<Cell> {
    grid.checked_cell(col, row).ok_or_else(|| {
        invalid(
            name,
            format!(
                "({col}, {row}) is off the {} x {} grid",
                grid.cols(),
                grid.rows()
            ),
        )
    })
}

/// A `(col, row)` pair from any sequence of two integers (a tuple, a list, a NumPy array).
pub fn pair(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(i64, i64)> {
    if let Ok(p) = obj.extract::<(i64, i64)>() {
        return Ok(p);
    }
    match obj.extract::<Vec<i64>>() {
        Ok(v) if v.len() == 2 => Ok((v[0], v[1])),
        _ => Err(invalid(
            name,
            format!(
                "expected a (col, row) pair of integers, got {}",
                describe(obj)
            ),
        )),
    }
}

/// `repr(obj)` for messages, shortened.
pub fn describe(obj: &Bound<'_, PyAny>) -> String {
    let r = obj
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<unprintable>".into());
    if r.chars().count() > 80 {
        format!("{}...", r.chars().take(77).collect::<String>())
    } else {
        r
    }
}

/// A JSON value as the Python value `json.loads` makes of it.
pub fn json_to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    static JSON: PyOnceLock<Py<PyModule>> = PyOnceLock::new();
    let text = serde_json::to_string(v).map_err(|e| invalid("value", e))?;
    JSON.import_module(py, "json")?
        .call_method1("loads", (text,))
}

/// A Python value (dict, list, numbers, strings) as JSON, through `json.dumps`.
pub fn py_to_json(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<serde_json::Value> {
    static JSON: PyOnceLock<Py<PyModule>> = PyOnceLock::new();
    let py = obj.py();
    let text: String = JSON
        .import_module(py, "json")?
        .call_method1("dumps", (obj,))
        .map_err(|e| invalid(name, format!("not JSON-serialisable ({e})")))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| invalid(name, e))
}
