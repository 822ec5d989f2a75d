//! Tidepool evaluation: batch runs in parallel, scoring of runs against the truth,
//! Table 1 and the over-time series, statistics, the figures and the study report.

pub mod analysis;
pub mod batch;
pub mod evaluation;
pub mod figures;
pub mod plot;
pub mod progress;
pub mod report;
pub mod reproduce;
pub mod results;
pub mod runs;
pub mod stats;
pub mod sweep;
