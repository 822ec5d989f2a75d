//! Planners: the built-in ones by name (run in Rust with the GIL released, at the command
//! line's speed) and Python planners, any object with `choose(self, view) -> (col, row)`,
//! run in-process through core's `Planner` trait, so the Mission, its budget and path
//! rule and the records are the platform's own.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};
use tidepool_core::Error;
use tidepool_core::io::LoadedScenario;
use tidepool_core::path::{MissionConfig, MissionView};
use tidepool_core::planner::{
    Decision, External, Launch, Planner, PlannerKind, PlannerOpts, Robot,
};
use tidepool_core::record::{ExternalPlanner, RunRecord};
use tidepool_core::rng::Rng;
use tidepool_core::simulate::run_planner;
use tidepool_eval::batch::{BatchConfig, run_missions};
use tidepool_eval::evaluation::Truth;
use tidepool_eval::progress::Silent;

use crate::arrays::{self, describe, py_to_json};
use crate::error::{IntoPy, PlannerError, invalid, to_py};
use crate::field::truths;
use crate::mission::{PyView, config};
use crate::records::PyRunRecord;

/// A Python object with `choose(view)`, driven by core's mission loop.
struct PyPlanner {
    obj: Py<PyAny>,
    /// `py:module:Class`, its name in records.
    spec: String,
    /// The exception `choose` raised, kept for the caller to chain.
    raised: Option<PyErr>,
    /// What the record says it was.
    record: ExternalPlanner,
}

impl PyPlanner {
    fn fail(&self, message: String) -> Error {
        Error::ExternalPlanner {
            planner: self.spec.clone(),
            message,
        }
    }
}

impl Planner for PyPlanner {
    fn name(&self) -> &str {
        &self.spec
    }

    fn external(&self) -> Option<ExternalPlanner> {
        Some(self.record.clone())
    }

    fn next_waypoint(
        &mut self,
        view: &MissionView<'_>,
        _rng: &mut Rng,
    ) -> tidepool_core::Result<Decision> {
        Python::attach(|py| {
            let v = match Py::new(py, PyView::of(view)) {
                Ok(v) => v,
                Err(e) => return Err(self.fail(format!("could not make the view: {e}"))),
            };
            let answer = match self
                .obj
                .bind(py)
                .call_method1(pyo3::intern!(py, "choose"), (v,))
            {
                Ok(a) => a,
                Err(e) => {
                    let text = format!("choose raised {e}");
                    self.raised = Some(e);
                    return Err(self.fail(text));
                }
            };
            let Ok((col, row)) = arrays::pair(&answer, "choose") else {
                return Err(self.fail(format!(
                    "choose returned {}, not a (col, row) pair of integers",
                    describe(&answer)
                )));
            };
            let cell = view.check_choice(col, row).map_err(|why| self.fail(why))?;
            Ok(Decision::plain(cell))
        })
    }
}

/// Every built-in planner's name, in table order (the paper's robots first).
#[pyfunction]
pub fn planners() -> Vec<&'static str> {
    PlannerKind::ALL.iter().map(|k| k.name()).collect()
}

/// The built-in planners' settings with `options` (a dict of PlannerOpts keys: alpha,
/// beta, depth, beam, refit_every, segment_cap, mean_scale, candidates, gp) applied.
fn planner_opts(options: Option<&Bound<'_, PyDict>>) -> PyResult<PlannerOpts> {
    let mut v = serde_json::to_value(PlannerOpts::default()).map_err(|e| invalid("options", e))?;
    if let Some(o) = options {
        let given = py_to_json(o.as_any(), "options")?;
        let (Some(base), Some(given)) = (v.as_object_mut(), given.as_object()) else {
            return Err(invalid("options", "expected a dict"));
        };
        for (k, val) in given {
            if !base.contains_key(k)
                && !matches!(k.as_str(), "refit_every" | "segment_cap" | "exec_timeout")
            {
                let known: Vec<&String> = base.keys().collect();
                return Err(invalid(
                    "options",
                    format!("unknown planner option {k:?} (known: {known:?})"),
                ));
            }
            base.insert(k.clone(), val.clone());
        }
    }
    let opts: PlannerOpts = serde_json::from_value(v).map_err(|e| invalid("options", e))?;
    opts.check().map_err(|e| invalid("options", e))?;
    Ok(opts)
}

/// How a Python planner is made for each run: a class instantiated with the options, or
/// one object used as is.
enum Source {
    Class(Py<PyAny>),
    Object(Py<PyAny>),
}

fn spec_of(obj: &Bound<'_, PyAny>, class: &Bound<'_, PyAny>) -> PyResult<String> {
    let module: String = class
        .getattr("__module__")
        .and_then(|m| m.extract())
        .unwrap_or_else(|_| "__main__".into());
    let name: String = class
        .getattr("__qualname__")
        .and_then(|m| m.extract())
        .or_else(|_| obj.get_type().name().map(|n| n.to_string()))?;
    Ok(format!("{}{module}:{name}", External::PYTHON))
}

/// Runs a planner over one or several fields and returns the run record(s). `planner` is
/// a built-in name (`planners()`, `lattice`, or `exec:CMD`), `py:module:Class`, a Python
/// class (instantiated once per run with `options` as keyword arguments), or an object
/// with `choose(view) -> (col, row)`. `fields` is a Field or Scenario (one record back) or
/// a list of them (a list back, in order); a bare Field is scenario `scenario` (default
/// 1, or its place in the list). The mission's rules as for `Mission`; `seed` is the
/// master seed of the runs' random streams (the CLI's `--seed`).
#[pyfunction]
#[pyo3(signature = (planner, fields, *, budget = 190, max_waypoints = 40, start = None, budget_m = None, seed = 1, options = None, scenario = 1))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    planner: &Bound<'_, PyAny>,
    fields: &Bound<'_, PyAny>,
    budget: usize,
    max_waypoints: usize,
    start: Option<&Bound<'_, PyAny>>,
    budget_m: Option<f64>,
    seed: u64,
    options: Option<&Bound<'_, PyDict>>,
    scenario: usize,
) -> PyResult<Py<PyAny>> {
    let (scenarios, single) = truths(fields, scenario)?;
    let mut configs = Vec::with_capacity(scenarios.len());
    for s in &scenarios {
        configs.push(config(
            s.field.grid(),
            budget,
            max_waypoints,
            start,
            budget_m,
        )?);
    }
    let runs = if let Ok(name) = planner.extract::<String>() {
        // The name as the command line parses it; a `py:` one runs here, in-process.
        let robot: Robot = name.parse().map_err(|e| invalid("planner", e))?;
        let python = match &robot {
            Robot::External(e) => match e.launch() {
                Launch::Python { class, options } => Some((class, options)),
                Launch::Command(_) => None,
            },
            _ => None,
        };
        if let Some((spec, given)) = python {
            let (module, class) = spec
                .split_once(':')
                .ok_or_else(|| invalid("planner", format!("{name:?}: expected py:MODULE:CLASS")))?;
            let mut cls = py.import(module)?.into_any();
            for part in class.split('.') {
                cls = cls.getattr(part)?;
            }
            let opts = match (given.is_empty(), options) {
                (true, o) => o.cloned(),
                (false, None) => {
                    Some(json_loads(py, given)?.cast_into::<PyDict>().map_err(|_| {
                        invalid(
                            "planner",
                            "the options after the class are not a JSON object",
                        )
                    })?)
                }
                (false, Some(_)) => {
                    return Err(invalid(
                        "options",
                        "given both after the class name and as options=",
                    ));
                }
            };
            run_python(
                py,
                Source::Class(cls.unbind()),
                &scenarios,
                &configs,
                seed,
                opts.as_ref(),
            )?
        } else {
            let opts = planner_opts(options)?;
            run_builtin(py, robot, opts, &scenarios, &configs, seed)?
        }
    } else if planner.is_instance_of::<PyType>() {
        run_python(
            py,
            Source::Class(planner.clone().unbind()),
            &scenarios,
            &configs,
            seed,
            options,
        )?
    } else if planner.hasattr("choose")? {
        if options.is_some() {
            return Err(invalid(
                "options",
                "options are passed to a planner class; this planner is an object already",
            ));
        }
        run_python(
            py,
            Source::Object(planner.clone().unbind()),
            &scenarios,
            &configs,
            seed,
            None,
        )?
    } else {
        return Err(PyTypeError::new_err(format!(
            "planner: expected a built-in planner's name, a class or an object with \
             choose(view), got {}",
            describe(planner)
        )));
    };
    let records: Vec<Py<PyRunRecord>> = runs
        .into_iter()
        .map(|r| Py::new(py, PyRunRecord::from(r)))
        .collect::<PyResult<_>>()?;
    if single {
        Ok(records.into_iter().next().expect("one run").into_any())
    } else {
        Ok(pyo3::types::PyList::new(py, records)?.into_any().unbind())
    }
}

/// The built-in planners through tidepool-eval's batch (rayon over missions), as
/// `tidepool simulate` runs them, with the GIL released.
fn run_builtin(
    py: Python<'_>,
    robot: Robot,
    opts: PlannerOpts,
    scenarios: &[LoadedScenario],
    configs: &[MissionConfig],
    seed: u64,
) -> PyResult<Vec<RunRecord>> {
    let same = configs.windows(2).all(|w| w[0] == w[1]);
    py.detach(|| -> tidepool_core::Result<Vec<RunRecord>> {
        let truths: Vec<Truth<'_>> = scenarios.iter().map(Truth::from).collect();
        let cfg = |mission: MissionConfig| BatchConfig {
            seed,
            planners: vec![robot.clone()],
            planner: opts.clone(),
            mission,
        };
        if same {
            return run_missions(&truths, &cfg(configs[0]), &Silent);
        }
        let mut out = Vec::new();
        for (t, c) in truths.iter().zip(configs) {
            out.extend(run_missions(std::slice::from_ref(t), &cfg(*c), &Silent)?);
        }
        Ok(out)
    })
    .py_err()
}

/// A Python planner over each scenario in turn, in-process with the GIL held.
fn run_python(
    py: Python<'_>,
    source: Source,
    scenarios: &[LoadedScenario],
    configs: &[MissionConfig],
    seed: u64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<RunRecord>> {
    let options_json = match options {
        Some(o) if !o.is_empty() => Some(py_to_json(o.as_any(), "options")?),
        _ => None,
    };
    let mut out = Vec::with_capacity(scenarios.len());
    for (s, cfg) in scenarios.iter().zip(configs) {
        let (obj, class) = match &source {
            Source::Class(cls) => {
                let obj = cls.bind(py).call((), options)?;
                (obj, cls.bind(py).clone())
            }
            Source::Object(o) => {
                let obj = o.bind(py).clone();
                let class = obj.get_type().into_any();
                (obj, class)
            }
        };
        if !obj.hasattr("choose")? {
            return Err(PyTypeError::new_err(format!(
                "planner: {} has no choose(view) method",
                describe(&class)
            )));
        }
        // Named as the command line names `py:MODULE:CLASS{options}`.
        let mut spec = spec_of(&obj, &class)?;
        if let Some(o) = &options_json {
            spec += &serde_json::to_string(o).map_err(|e| invalid("options", e))?;
        }
        let record = ExternalPlanner {
            command: spec.clone(),
            name: attr_text(&obj, "name")?,
            version: attr_text(&obj, "version")?,
            options: options_json.clone(),
        };
        let mut p = PyPlanner {
            obj: obj.unbind(),
            spec,
            raised: None,
            record,
        };
        let run = run_planner(&s.field, s.id, &mut p, *cfg, seed);
        let run = match run {
            Ok(r) => r,
            Err(e) => {
                let err = PlannerError::new_err(format!("scenario {}: {e}", s.id));
                if let Some(orig) = p.raised.take() {
                    // Ctrl-C and exit() inside choose stop the program, as they would outside.
                    if !orig.is_instance_of::<pyo3::exceptions::PyException>(py) {
                        return Err(orig);
                    }
                    err.set_cause(py, Some(orig));
                    return Err(err);
                }
                return Err(match e {
                    Error::ExternalPlanner { .. } => err,
                    other => to_py(other),
                });
            }
        };
        out.push(run);
    }
    Ok(out)
}

fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?
        .call_method1("loads", (text,))
        .map_err(|e| invalid("planner", format!("the options after the class: {e}")))
}

/// `str(obj.attr)`, or None when it is missing or None.
fn attr_text(obj: &Bound<'_, PyAny>, attr: &str) -> PyResult<Option<String>> {
    match obj.getattr(attr) {
        Ok(v) if !v.is_none() => Ok(Some(v.str()?.to_string())),
        _ => Ok(None),
    }
}

/// Registers the functions of this module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(pyo3::wrap_pyfunction!(planners, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
