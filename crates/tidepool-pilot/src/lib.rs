//! A planner in a vehicle's loop (`tidepool pilot`): the vehicle, or its ground-station
//! script, sends what it logged since the last waypoint and gets the next one, under the
//! same planners and budget rules as `simulate` ([`tidepool_core::pilot`]). The mission's
//! state lives in SQLite ([`store`]), so a restart loses nothing acknowledged; [`service`]
//! applies batches once each, in order; [`http`] is the JSON API over it; [`vehicle`] a
//! simulated vehicle that drives it.

pub mod http;
pub mod service;
pub mod store;
pub mod vehicle;

pub use service::{Reply, Service};

/// What can go wrong with a batch or the mission's state.
#[derive(Debug, thiserror::Error)]
pub enum PilotError {
    /// The batch (or the setup) is refused: bad rows, a finished mission. Nothing changed.
    #[error("{0}")]
    Bad(tidepool_core::Error),
    /// The batch is out of order, or repeats an applied one with other rows.
    #[error("{0}")]
    Conflict(String),
    /// The database.
    #[error("the mission's database: {0}")]
    Db(#[from] rusqlite::Error),
    /// A file of the mission's folder.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
    /// Anything else (a planner failing, a state that does not replay).
    #[error("{0}")]
    Internal(String),
}

impl PilotError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, e: std::io::Error) -> Self {
        PilotError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }
}

/// The pilot's result type.
pub type Result<T, E = PilotError> = std::result::Result<T, E>;
