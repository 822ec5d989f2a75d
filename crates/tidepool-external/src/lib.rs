//! Planners outside Tidepool. A planner written in any language runs as a child process that
//! reads one JSON object per line on its standard input and answers one per line on its
//! standard output ([`protocol`]); [`ExecPlanner`] drives it through the same
//! [`Planner`](tidepool_core::Planner) trait as the built-in planners, so the Mission, its
//! budget and path rule, the records and the scoring are the platform's own.
//!
//! A planner that crashes, hangs past its timeout, answers something that is not the
//! protocol or picks a cell it cannot go to fails its run with an error naming the
//! planner and what it did; it never takes a batch down with it.

mod process;
pub mod protocol;

pub use process::ExecPlanner;

use std::time::Duration;

use tidepool_core::planner::{Launch, Planner, PlannerOpts, Robot};
use tidepool_core::{Error, Result};

/// The Python interpreter that serves `py:` planners: `$TIDEPOOL_PYTHON`, else `python3`
/// (an activated virtual environment's, where the `tidepool` package is installed).
pub const PYTHON_ENV: &str = "TIDEPOOL_PYTHON";

/// The planner `robot` names with `opts`: a built-in one, or for `exec:CMD` its command and
/// for `py:MODULE:CLASS` its class served by the Python package, each allowed
/// `opts.exec_timeout` seconds per answer. The one place a robot's name becomes a planner
/// outside the core (sweeps, batches and pilot call it); the lattice has none.
pub fn build_planner(robot: &Robot, opts: &PlannerOpts) -> Result<Box<dyn Planner>> {
    match robot {
        Robot::Planner(kind) => Ok(kind.build(opts)),
        Robot::External(e) => {
            // A timeout out of range would make no Duration.
            opts.check()
                .map_err(|e| Error::invalid("planner options", e.to_string()))?;
            let timeout = Duration::from_secs_f64(opts.exec_timeout);
            Ok(Box::new(match e.launch() {
                Launch::Command(cmd) => ExecPlanner::new(cmd, timeout),
                Launch::Python { class, options } => {
                    let python =
                        std::env::var(PYTHON_ENV).unwrap_or_else(|_| "python3".to_string());
                    ExecPlanner::python(&python, class, options, timeout)
                }
            }))
        }
        Robot::Lattice => Err(Error::invalid(
            "planner",
            "lattice: the lattice floor is a spread of cells, not a planner",
        )),
    }
}
