//! The integration tests of tidepool-core against independent references (scikit-learn,
//! Octave, files written by other tools), one harness so the crate links once.

mod geodesy;
mod gp_golden;
mod io_files;
mod land;
mod unit_free;
mod v4_golden;
