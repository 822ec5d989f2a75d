//! The end-to-end tests of the `tidepool` binary, one harness so the whole stack links once:
//! each module is one area (see its own documentation).

mod common;

mod agents;
mod browser;
mod cli;
mod docs;
#[cfg(feature = "gdal")]
mod import;
mod mission;
mod online;
mod pilot;
mod report;
mod slurm;
mod snapshot;
mod study;
