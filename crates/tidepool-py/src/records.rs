//! Run records (the project's JSON, every field readable), the run folders the command
//! line writes and reads, and the evaluation that `tidepool evaluate` runs on them.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use tidepool_core::Grid;
use tidepool_core::io::{LoadedScenario, who_file_name, write_run_files};
use tidepool_core::record::{RunKind, RunRecord};
use tidepool_eval::analysis::{Scored, StatsConfig};
use tidepool_eval::evaluation::{EvalConfig, Truth, score_runs};
use tidepool_eval::progress::Silent;
use tidepool_eval::results::{write_results, write_table};

use crate::arrays::{self, json_to_py};
use crate::error::{IntoPy, TidepoolError, invalid};
use crate::field::{PyScenario, truths};

/// A complete run over one scenario: who chose, the waypoints, the samples in order and
/// one step record per waypoint (core's `RunRecord`; `to_json` is its file format).
#[pyclass(frozen, module = "tidepool", name = "RunRecord")]
pub struct PyRunRecord {
    /// The library's record.
    pub inner: RunRecord,
}

impl From<RunRecord> for PyRunRecord {
    fn from(inner: RunRecord) -> Self {
        PyRunRecord { inner }
    }
}

#[pymethods]
impl PyRunRecord {
    /// Scenario number (1-based).
    #[getter]
    fn scenario(&self) -> usize {
        self.inner.scenario
    }

    /// Who chose: a planner's name (`entropy`, `py:module:Class`, `exec:CMD`) or a
    /// participant's code.
    #[getter]
    fn who(&self) -> &str {
        &self.inner.who
    }

    /// `robot`, `human` or `agent`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind.name()
    }

    /// Master seed of the run's random stream (0 for people).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The start cell, `(col, row)`.
    #[getter]
    fn start(&self) -> (usize, usize) {
        (self.inner.start.col, self.inner.start.row)
    }

    /// Waypoints in order, int64 `(k, 2)`.
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::cells(py, self.inner.waypoints.iter().copied())
    }

    /// Cells sampled in collection order, int64 `(n, 2)`.
    #[getter]
    fn sample_cells<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::cells(py, self.inner.samples.iter().map(|s| s.cell))
    }

    /// The values sampled, float64 `(n,)`.
    #[getter]
    fn sample_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::values(py, self.inner.samples.iter().map(|s| s.value).collect())
    }

    /// One dict per waypoint: waypoint, revealed, samples_after, truncated, fit, note,
    /// seconds (as in the JSON).
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner.steps)
    }

    /// The built-in planner's options as a dict, or None.
    #[getter]
    fn planner_options<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner
            .planner
            .as_ref()
            .map(|p| json_to_py(py, p))
            .transpose()
    }

    /// What a planner outside the library was (`command`, `name`, `version`), or None.
    #[getter]
    fn external<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner
            .external
            .as_ref()
            .map(|p| json_to_py(py, p))
            .transpose()
    }

    /// The mission's rules (budget, max_waypoints, start, budget_m) as a dict, or None.
    #[getter]
    fn rules<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner
            .rules
            .as_ref()
            .map(|p| json_to_py(py, p))
            .transpose()
    }

    /// Track length travelled, metres, when known.
    #[getter]
    fn travelled_m(&self) -> Option<f64> {
        self.inner.travelled_m
    }

    /// True when the samples are measurements (a vehicle's log).
    #[getter]
    fn measured(&self) -> bool {
        self.inner.measured
    }

    /// The record as the project's JSON (a `_run.json` file's content).
    #[pyo3(signature = (indent = false))]
    fn to_json(&self, indent: bool) -> PyResult<String> {
        if indent {
            serde_json::to_string_pretty(&self.inner)
        } else {
            serde_json::to_string(&self.inner)
        }
        .map_err(|e| invalid("record", e))
    }

    /// The record as a dict (the JSON, loaded).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner)
    }

    /// A record from the project's JSON.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        serde_json::from_str(text)
            .map(|inner| PyRunRecord { inner })
            .map_err(|e| invalid("record", e))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyRunRecord>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "RunRecord(scenario={}, who={:?}, kind={:?}, waypoints={}, samples={})",
            self.inner.scenario,
            self.inner.who,
            self.inner.kind.name(),
            self.inner.waypoints.len(),
            self.inner.samples.len()
        )
    }
}

fn grid_for(scenarios: &[LoadedScenario], id: usize) -> Grid {
    scenarios
        .iter()
        .find(|s| s.id == id)
        .map(|s| *s.field.grid())
        .unwrap_or_default()
}

/// Writes runs as `tidepool simulate` does: `out/<who>/scenario_NN_{samples.csv,
/// waypoints.csv,run.json}`, each on its scenario's grid from `fields` (a Field, a
/// Scenario or a list of them; the paper's grid when not given).
#[pyfunction]
#[pyo3(signature = (runs, out, fields = None))]
pub fn write_runs(
    runs: Vec<Py<PyRunRecord>>,
    out: PathBuf,
    fields: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let scenarios = match fields {
        Some(f) => truths(f, 1)?.0,
        None => Vec::new(),
    };
    for r in &runs {
        let r = &r.get().inner;
        write_run_files(
            &out.join(who_file_name(&r.who)),
            r,
            &grid_for(&scenarios, r.scenario),
        )
        .py_err()?;
    }
    Ok(())
}

/// The run kind named `name` (`robot`, `human`, `agent`), given as argument `field`.
pub fn kind(field: &str, name: &str) -> PyResult<RunKind> {
    serde_json::from_value(serde_json::Value::String(name.into()))
        .map_err(|_| invalid(field, format!("{name:?}: one of robot, human, agent")))
}

fn loaded(scenarios: &[Py<PyScenario>]) -> Vec<LoadedScenario> {
    scenarios.iter().map(|s| s.get().loaded()).collect()
}

/// Reads run records from files and folders (`*_run.json`, `scenario_NN_samples.csv` of
/// `samples_kind`), checked against `scenarios`; warnings for what the reader noticed.
#[pyfunction]
#[pyo3(signature = (paths, scenarios, *, samples_kind = "human"))]
pub fn read_runs(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    scenarios: Vec<Py<PyScenario>>,
    samples_kind: &str,
) -> PyResult<Vec<PyRunRecord>> {
    let k = kind("samples_kind", samples_kind)?;
    let sc = loaded(&scenarios);
    let set = py
        .detach(|| tidepool_eval::runs::load_runs(&paths, &sc, k))
        .py_err()?;
    warn(py, &set.notes)?;
    Ok(set.runs.into_iter().map(PyRunRecord::from).collect())
}

fn warn(py: Python<'_>, notes: &[String]) -> PyResult<()> {
    if notes.is_empty() {
        return Ok(());
    }
    let w = py.import("warnings")?;
    for n in notes {
        w.call_method1("warn", (n.as_str(),))?;
    }
    Ok(())
}

/// `tidepool evaluate`: scores the runs in `runs` (files or folders) against the true
/// fields of the scenario folder `scenarios` with both reconstructions (V4 in degrees and
/// metres, the evaluation GP, the over-time refits unless `over_time=False`), writes the
/// scores and tables into `out` and returns the summary text the command prints.
/// `resamples` bootstrap resamples per interval (0: means only).
#[pyfunction]
#[pyo3(signature = (scenarios, runs, out, *, over_time = true, resamples = 10_000, bootstrap_seed = 1, samples_kind = "human"))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    py: Python<'_>,
    scenarios: PathBuf,
    runs: Vec<PathBuf>,
    out: PathBuf,
    over_time: bool,
    resamples: usize,
    bootstrap_seed: u64,
    samples_kind: &str,
) -> PyResult<String> {
    let k = kind("samples_kind", samples_kind)?;
    let (text, notes) = py
        .detach(|| -> Result<(String, Vec<String>), String> {
            let set =
                tidepool_core::io::load_scenario_set(&scenarios).map_err(|e| e.to_string())?;
            let loaded = tidepool_eval::runs::load_runs(&runs, &set.scenarios, k)
                .map_err(|e| e.to_string())?;
            let truths: Vec<Truth<'_>> = set.scenarios.iter().map(Truth::from).collect();
            let cfg = EvalConfig {
                over_time,
                ..EvalConfig::default()
            };
            let scored =
                score_runs(loaded.runs, &truths, &cfg, &Silent).map_err(|e| e.to_string())?;
            let excluded = scored.excluded;
            let s = Scored::new(scored.scores, loaded.participants);
            let stats = (resamples > 0).then(|| StatsConfig {
                resamples,
                seed: bootstrap_seed,
                ..StatsConfig::default()
            });
            let text = write_results(&out, &s, stats.as_ref()).map_err(|e| e.to_string())?;
            write_table(&out, "excluded_runs", &excluded).map_err(|e| e.to_string())?;
            let mut notes = set.notes;
            notes.extend(loaded.notes);
            Ok((text, notes))
        })
        .map_err(TidepoolError::new_err)?;
    warn(py, &notes)?;
    Ok(text)
}

/// `tidepool report --scenarios S --runs R... [--many M]`: the study report (index.html,
/// figures/, tables/) in `out` from folders of run records on the scenario folder
/// `scenarios` (and robots on many fresh scenarios from a `tidepool reproduce --scenarios
/// N` folder `many`), scored as the command line scores them, with `resamples` bootstrap
/// resamples per interval (at least 1). Returns the files written, relative to `out`.
#[pyfunction]
#[pyo3(signature = (scenarios, runs, out, *, many = None, over_time = true, resamples = 10_000, bootstrap_seed = 1))]
#[allow(clippy::too_many_arguments)]
pub fn report(
    py: Python<'_>,
    scenarios: PathBuf,
    runs: Vec<PathBuf>,
    out: PathBuf,
    many: Option<PathBuf>,
    over_time: bool,
    resamples: usize,
    bootstrap_seed: u64,
) -> PyResult<Vec<String>> {
    use tidepool_eval::report::{Gathered, ManyRuns, Provenance, ReportConfig, build};
    if resamples == 0 {
        return Err(invalid(
            "resamples",
            "must be at least 1: the report shows intervals",
        ));
    }
    if runs.is_empty() && many.is_none() {
        return Err(invalid("runs", "nothing to report: give runs or many"));
    }
    let (files, notes) = py
        .detach(|| -> Result<(Vec<String>, Vec<String>), String> {
            let set =
                tidepool_core::io::load_scenario_set(&scenarios).map_err(|e| e.to_string())?;
            let mut notes = set.notes;
            let mut given = Gathered::new(&scenarios.display().to_string());
            if !runs.is_empty() {
                given
                    .add_folders(&runs, &set.scenarios)
                    .map_err(|e| e.to_string())?;
            }
            given.check_unique().map_err(|e| e.to_string())?;
            let many = many
                .as_deref()
                .map(ManyRuns::read)
                .transpose()
                .map_err(|e| e.to_string())?;
            notes.extend(given.notes.iter().cloned());
            notes.extend(many.iter().flat_map(|m| m.notes.iter().cloned()));
            given
                .sources
                .extend(many.iter().flat_map(ManyRuns::sources));
            let cfg = ReportConfig {
                eval: EvalConfig {
                    over_time,
                    ..EvalConfig::default()
                },
                stats: StatsConfig {
                    resamples,
                    seed: bootstrap_seed,
                    ..StatsConfig::default()
                },
                ..ReportConfig::default()
            };
            let robots = given.runs.iter().chain(many.iter().flat_map(|m| &m.runs));
            let command = vec!["python: tidepool.report".to_string()];
            let prov = Provenance::of(command, given.sources.clone(), robots);
            let study = given.into_set(&set.scenarios);
            let many = many.as_ref().map(ManyRuns::set);
            let summary = build(&study, many.as_ref(), &cfg, &prov, &out, &Silent)
                .map_err(|e| e.to_string())?;
            for x in &summary.excluded {
                notes.push(format!(
                    "left out the {} run of {:?} on scenario {} ({} samples): {}",
                    x.kind, x.who, x.scenario, x.samples, x.reason
                ));
            }
            let files = summary
                .files
                .iter()
                .map(|f| format!("{}", f.display()))
                .collect();
            Ok((files, notes))
        })
        .map_err(TidepoolError::new_err)?;
    warn(py, &notes)?;
    Ok(files)
}

/// Registers the classes and functions of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRunRecord>()?;
    m.add_function(pyo3::wrap_pyfunction!(write_runs, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(read_runs, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(report, m)?)?;
    Ok(())
}
