//! The GP (fitted by the paper's maximum-likelihood protocol or with fixed
//! hyperparameters) and the V4 spline on NumPy points, reconstruction of a whole field
//! from a run's samples, and the error metrics.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use tidepool_core::gp::{Gp, GpConfig, Hyper, Kernel, Tuning};
use tidepool_core::grid::CoordFrame;
use tidepool_core::interp::V4;
use tidepool_core::metrics;
use tidepool_core::reconstruct::{Estimate, GpMethod, Reconstructor, V4Method};

use crate::arrays::{self, json_to_py};
use crate::error::{IntoPy, invalid};
use crate::field::PyField;
use crate::records::PyRunRecord;

/// A posterior's mean and standard deviation.
type MeanSd<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// A fitted Gaussian-process regression (zero mean, isotropic kernel plus white noise),
/// core's `Gp`: coordinates in the caller's units.
#[pyclass(frozen, module = "tidepool", name = "GP")]
pub struct PyGp {
    inner: Gp,
}

fn gp_config(
    config: &str,
    hyper: Option<(f64, f64, f64)>,
    optimize: bool,
    kernel: &str,
    restarts: usize,
    max_evals: usize,
) -> PyResult<GpConfig> {
    let mut cfg = match config {
        "evaluation" => GpConfig::evaluation(),
        "planner" => GpConfig::planner(),
        other => {
            return Err(invalid(
                "config",
                format!("{other:?}: one of evaluation, planner"),
            ));
        }
    };
    cfg.kernel = serde_json::from_value::<Kernel>(serde_json::Value::String(kernel.into()))
        .map_err(|_| {
            invalid(
                "kernel",
                format!("{kernel:?}: one of se, matern32, matern52"),
            )
        })?;
    if let Some((ell, sf2, sn2)) = hyper {
        cfg.init = Hyper { ell, sf2, sn2 };
    }
    cfg.tuning = if optimize {
        Tuning::Optimize {
            max_evals,
            restarts,
        }
    } else {
        Tuning::Fixed
    };
    cfg.check().py_err()?;
    Ok(cfg)
}

#[pymethods]
impl PyGp {
    /// Fits a GP to `y` (n,) at `x` (n, 2). `config` picks the paper's starting model
    /// (`evaluation`: ell 55, sf2 e^3, sn2 e^-2; `planner`: sf2 e, sn2 e^2 + e^-2);
    /// `hyper=(ell, sf2, sn2)` replaces the start; with `optimize` (the default) the
    /// hyperparameters maximise the marginal likelihood from there (500 evaluations per
    /// start, as the paper's GPML `minimize`), else they are used as given.
    #[staticmethod]
    #[pyo3(signature = (x, y, *, config = "evaluation", hyper = None, optimize = true, kernel = "se", restarts = 0, max_evals = 500))]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        config: &str,
        hyper: Option<(f64, f64, f64)>,
        optimize: bool,
        kernel: &str,
        restarts: usize,
        max_evals: usize,
    ) -> PyResult<Self> {
        let x = arrays::points(x, "x")?;
        let y = arrays::vector(y, "y")?;
        if x.len() != y.len() {
            return Err(invalid(
                "y",
                format!("{} values for {} points", y.len(), x.len()),
            ));
        }
        let cfg = gp_config(config, hyper, optimize, kernel, restarts, max_evals)?;
        let inner = py.detach(|| Gp::fit(&x, &y, &cfg)).py_err()?;
        Ok(PyGp { inner })
    }

    /// Posterior mean and standard deviation (of the latent function) at `xq` (m, 2).
    fn predict<'py>(&self, py: Python<'py>, xq: &Bound<'py, PyAny>) -> PyResult<MeanSd<'py>> {
        let q = arrays::points(xq, "xq")?;
        let p = py.detach(|| self.inner.predict(&q));
        let sd = p.std();
        Ok((arrays::values(py, p.mean), arrays::values(py, sd)))
    }

    /// Posterior mean only at `xq` (m, 2) (cheaper than `predict`).
    fn predict_mean<'py>(
        &self,
        py: Python<'py>,
        xq: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = arrays::points(xq, "xq")?;
        let m = py.detach(|| self.inner.predict_mean(&q));
        Ok(arrays::values(py, m))
    }

    /// The fitted hyperparameters `(ell, sf2, sn2)`.
    #[getter]
    fn hyper(&self) -> (f64, f64, f64) {
        let h = self.inner.hyper();
        (h.ell, h.sf2, h.sn2)
    }

    /// Log marginal likelihood at the fitted hyperparameters.
    #[getter]
    fn lml(&self) -> f64 {
        self.inner.report().lml
    }

    /// Training points.
    #[getter]
    fn n_train(&self) -> usize {
        self.inner.n_train()
    }

    /// What the fit did (hyper, lml, evaluations, converged, jitter, restarts, notes), as
    /// a step record stores it.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, self.inner.report())
    }

    fn __repr__(&self) -> String {
        let (ell, sf2, sn2) = self.hyper();
        format!(
            "GP(n_train={}, ell={ell}, sf2={sf2}, sn2={sn2})",
            self.inner.n_train()
        )
    }
}

/// MATLAB's `griddata(..., 'v4')`: the biharmonic spline through the data points
/// (Sandwell 1987), core's `V4`. Not unit-free: the coordinates' units matter.
#[pyclass(frozen, module = "tidepool", name = "V4")]
pub struct PyV4 {
    inner: V4,
}

#[pymethods]
impl PyV4 {
    /// Fits the spline through `values` (n,) at `points` (n, 2).
    #[new]
    fn new(py: Python<'_>, points: &Bound<'_, PyAny>, values: &Bound<'_, PyAny>) -> PyResult<Self> {
        let p = arrays::points(points, "points")?;
        let v = arrays::vector(values, "values")?;
        if p.len() != v.len() {
            return Err(invalid(
                "values",
                format!("{} values for {} points", v.len(), p.len()),
            ));
        }
        let inner = py.detach(|| V4::fit(&p, &v)).py_err()?;
        Ok(PyV4 { inner })
    }

    /// The spline at `queries` (m, 2).
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        queries: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = arrays::points(queries, "queries")?;
        let v = py.detach(|| self.inner.evaluate(&q));
        Ok(arrays::values(py, v))
    }

    /// The spline's weights, one per merged data point.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::values(py, self.inner.weights().to_vec())
    }

    /// Data points after merging duplicates (MATLAB averages coincident points).
    #[getter]
    fn merged_points(&self) -> usize {
        self.inner.merged_points()
    }

    /// Reciprocal condition estimate of the spline's system.
    #[getter]
    fn rcond(&self) -> f64 {
        self.inner.rcond()
    }
}

/// A field rebuilt from samples: the estimate, the GP's latent variance and fit (GP only)
/// and the coordinates the method worked in.
#[pyclass(frozen, module = "tidepool", name = "Estimate")]
pub struct PyEstimate {
    /// The estimate on every cell.
    #[pyo3(get)]
    field: Py<PyField>,
    var: Option<Vec<f64>>,
    fit: Option<tidepool_core::gp::FitReport>,
    coords: CoordFrame,
}

#[pymethods]
impl PyEstimate {
    /// GP latent variance per cell, float64 `(rows, cols)`, or None.
    #[getter]
    fn var<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let g = self.field.get().inner.grid();
        self.var
            .as_ref()
            .map(|v| {
                let a = numpy::ndarray::Array2::from_shape_vec((g.rows(), g.cols()), v.clone())
                    .map_err(|e| invalid("var", e))?;
                Ok(PyArray2::from_owned_array(py, a))
            })
            .transpose()
    }

    /// The GP fit (dict), or None.
    #[getter]
    fn fit<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.fit.as_ref().map(|f| json_to_py(py, f)).transpose()
    }

    /// `m`, `deg` or `grid`.
    #[getter]
    fn coords(&self) -> &'static str {
        self.coords.name()
    }
}

/// Rebuilds the whole field from a run's samples on `field`'s grid (its land too):
/// `method` `v4` (in `coords`: `deg` as MATLAB ran it, or `m`, `grid`) or `gp` (the
/// paper's evaluation GP, fitted on the samples; `with_variance` adds its variance).
#[pyfunction]
#[pyo3(signature = (run, field, *, method = "gp", coords = "deg", with_variance = false))]
pub fn reconstruct(
    py: Python<'_>,
    run: &Bound<'_, PyRunRecord>,
    field: &Bound<'_, PyField>,
    method: &str,
    coords: &str,
    with_variance: bool,
) -> PyResult<PyEstimate> {
    let frame: CoordFrame = coords
        .parse()
        .map_err(|e| invalid("coords", format!("{e} (one of m, deg, grid)")))?;
    let samples = &run.get().inner.samples;
    let truth = &field.get().inner;
    let est: Estimate = py
        .detach(|| -> tidepool_core::Result<Estimate> {
            let mut e = match method {
                "v4" => V4Method { coords: frame }.reconstruct(samples, truth.grid())?,
                "gp" => GpMethod {
                    with_variance,
                    ..GpMethod::default()
                }
                .reconstruct(samples, truth.grid())?,
                other => {
                    return Err(tidepool_core::Error::invalid(
                        "method",
                        format!("{other:?}: one of v4, gp"),
                    ));
                }
            };
            e.field = e.field.masked_like(truth)?;
            Ok(e)
        })
        .py_err()?;
    Ok(PyEstimate {
        field: PyField::wrap(py, est.field)?,
        var: est.var,
        fit: est.fit,
        coords: est.coords,
    })
}

/// Root mean squared error of `estimate` against `truth` over the truth's water cells.
#[pyfunction]
pub fn rmse(estimate: &Bound<'_, PyField>, truth: &Bound<'_, PyField>) -> PyResult<f64> {
    metrics::rmse(&estimate.get().inner, &truth.get().inner).py_err()
}

/// The paper's unit (its `calc_RMSE`, sqrt(SSE) / N), in which its Table 1 is given.
#[pyfunction]
pub fn paper_unit(estimate: &Bound<'_, PyField>, truth: &Bound<'_, PyField>) -> PyResult<f64> {
    metrics::paper_unit(&estimate.get().inner, &truth.get().inner).py_err()
}

/// Sample counts at which the over-time series refits a run of `n` samples.
#[pyfunction]
pub fn checkpoints_for(n: usize) -> Vec<usize> {
    metrics::checkpoints_for(n)
}

/// Registers the classes and functions of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGp>()?;
    m.add_class::<PyV4>()?;
    m.add_class::<PyEstimate>()?;
    m.add_function(pyo3::wrap_pyfunction!(reconstruct, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(rmse, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(paper_unit, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(checkpoints_for, m)?)?;
    Ok(())
}
