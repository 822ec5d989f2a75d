//! What can go wrong in a sweep, with the data to act on: the file that could not be read
//! or written, the folder that holds another plan, the units a merge is missing.

use std::path::PathBuf;

use tidepool_core::planner::UnknownPlanner;

use super::Unit;
use crate::evaluation::RunError;

/// Everything that can go wrong running, claiming or merging a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file of the sweep could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file of the sweep is not the JSON it should be.
    #[error("{}: {source}", .path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// The folder holds another plan's sweep (a folder holds one plan).
    #[error("{} holds another plan; use a new folder for a new plan", .dir.display())]
    AnotherPlan {
        /// The sweep folder.
        dir: PathBuf,
    },
    /// Some units are missing or corrupt, so the sweep cannot be merged yet.
    #[error("{}", incomplete(*.total, .missing))]
    Incomplete {
        /// Units of the whole sweep.
        total: usize,
        /// The units not complete, in the sweep's order.
        missing: Vec<MissingUnit>,
    },
    /// A unit names neither a built-in planner nor a variant of the plan.
    #[error(transparent)]
    Planner(#[from] UnknownPlanner),
    /// A unit's scenario or mission failed in the core library.
    #[error(transparent)]
    Core(#[from] tidepool_core::Error),
    /// A unit's run could not be scored.
    #[error(transparent)]
    Score(#[from] RunError),
    /// A merged table could not be written as CSV.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// A merged figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
}

/// A unit that a merge needs and does not have: its file is missing or corrupt.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingUnit {
    /// The unit.
    pub unit: Unit,
    /// Where its file should be.
    pub path: PathBuf,
    /// Why the file there does not count (`None`: there is no file).
    pub corrupt: Option<String>,
}

impl std::fmt::Display for MissingUnit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.corrupt {
            Some(why) => write!(f, "{why} (corrupt)"),
            None => write!(f, "{} (missing)", self.path.display()),
        }
    }
}

/// The message of [`SweepError::Incomplete`]: how many, and the first ten named.
fn incomplete(total: usize, missing: &[MissingUnit]) -> String {
    let shown: Vec<String> = missing.iter().take(10).map(|m| m.to_string()).collect();
    format!(
        "{} of {total} units are not complete; rerun the sweep (or its shards) first:\n  {}{}",
        missing.len(),
        shown.join("\n  "),
        if missing.len() > 10 { "\n  ..." } else { "" }
    )
}
