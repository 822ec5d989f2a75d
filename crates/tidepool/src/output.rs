//! Writing results: JSON and CSV files, with the path in every error.

use std::fs;
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;

/// Creates `dir` and its parents.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

/// Writes `rows` as CSV with a header from their field names.
/// Every cell is safe to open in a spreadsheet (see `tidepool_core::io::spreadsheet_cell`).
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    let text = tidepool_core::io::spreadsheet_csv(rows, &[])
        .with_context(|| format!("writing {}", path.display()))?;
    fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Writes text to `path`.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}
