//! The `tidepool` Python package's native module (`tidepool._native`): thin wrappers over
//! tidepool-core and tidepool-eval. Fields and scenario sets, the Mission and the View a
//! planner sees, the built-in planners and Python planners run in-process, the GP and
//! V4, scoring, run records and the evaluation. No science is written here: every number
//! comes from the library, and every library error becomes a Python exception.

use pyo3::prelude::*;

mod arrays;
mod error;
mod field;
mod mission;
mod model;
mod planner;
mod records;

/// The native module; `tidepool/__init__.py` re-exports it.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    error::register(m)?;
    field::register(m)?;
    mission::register(m)?;
    planner::register(m)?;
    records::register(m)?;
    model::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
