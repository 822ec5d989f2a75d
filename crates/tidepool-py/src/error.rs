//! The package's exceptions: every library error becomes a Python exception carrying the
//! library's own text, so nothing panics or loses its message across the boundary.

use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyTuple, PyType};
use tidepool_core::Error;

pyo3::create_exception!(
    tidepool,
    TidepoolError,
    PyException,
    "Any error of the Tidepool library; the message is the library's own text."
);

pyo3::create_exception!(
    tidepool,
    PlannerError,
    TidepoolError,
    "A planner failed a decision: a Python planner raised in `choose` (the original \
     exception is the `__cause__`) or chose a cell it cannot go to, or a planner in another \
     process failed."
);

/// `InvalidInputError(TidepoolError, ValueError)`: made at import (PyO3 exceptions take one
/// base), so bad input is caught both as a library error and as a `ValueError`.
static INVALID_INPUT: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Adds the exception types to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("TidepoolError", py.get_type::<TidepoolError>())?;
    m.add("PlannerError", py.get_type::<PlannerError>())?;
    let invalid = invalid_input(py)?;
    m.add("InvalidInputError", invalid)?;
    Ok(())
}

fn invalid_input(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    let ty = INVALID_INPUT.get_or_try_init(py, || -> PyResult<Py<PyType>> {
        let bases = PyTuple::new(
            py,
            [
                py.get_type::<TidepoolError>().into_any(),
                py.get_type::<PyValueError>().into_any(),
            ],
        )?;
        let dict = pyo3::types::PyDict::new(py);
        dict.set_item("__module__", "tidepool")?;
        dict.set_item(
            "__doc__",
            "Bad input (an argument out of range, a malformed file): both a TidepoolError \
             and a ValueError; the message names the argument or the file and line.",
        )?;
        let t = py
            .get_type::<PyType>()
            .call1(("InvalidInputError", bases, dict))?;
        Ok(t.cast_into::<PyType>()?.unbind())
    })?;
    Ok(ty.bind(py).clone())
}

/// A library error as a Python exception: bad input (`Invalid`, `Parse`, `Missing`) as
/// `InvalidInputError`, a failing planner as `PlannerError`, the rest as `TidepoolError`.
pub fn to_py(e: Error) -> PyErr {
    let text = e.to_string();
    match e {
        Error::Invalid { .. } | Error::Parse { .. } | Error::Missing { .. } => {
            Python::attach(|py| match invalid_input(py) {
                Ok(ty) => PyErr::from_type(ty, text),
                Err(err) => err,
            })
        }
        Error::ExternalPlanner { .. } => PlannerError::new_err(text),
        _ => TidepoolError::new_err(text),
    }
}

/// Bad input found on this side of the boundary (a wrong shape, an unknown name), as
/// `InvalidInputError` with `argument: message`.
pub fn invalid(argument: &str, message: impl std::fmt::Display) -> PyErr {
    to_py(Error::invalid(argument, message.to_string()))
}

/// Results of the library in Python.
pub trait IntoPy<T> {
    /// The value, or the error as a Python exception ([`to_py`]).
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for tidepool_core::Result<T> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}
