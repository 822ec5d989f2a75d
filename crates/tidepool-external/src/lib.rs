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

pub use process::{DEFAULT_TIMEOUT, ExecPlanner};
