//! Tidepool evaluation: batch runs in parallel, scoring of runs against the truth,
//! Table 1 and the over-time series, and the figures.

pub mod batch;
pub mod evaluation;
pub mod plot;
pub mod progress;
pub mod stats;
pub mod table;
