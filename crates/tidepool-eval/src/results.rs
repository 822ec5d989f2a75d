//! The results folder every scoring command writes (scores, runs, Table 1, errors over
//! time), its files' writers, and the manifest that says which command made a folder.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tidepool_core::io;

use crate::analysis::{OverTimeBox, Scored, StatsConfig, over_time, run_rows, table1, table1_text};
use crate::report::ReportError;

/// Writes `rows` as `dir/<name>.csv` (every cell safe to open in a spreadsheet) and
/// `dir/<name>.json`.
pub fn write_table<T: Serialize>(dir: &Path, name: &str, rows: &[T]) -> Result<(), ReportError> {
    write_csv(&dir.join(format!("{name}.csv")), rows)?;
    write_json(&dir.join(format!("{name}.json")), rows)
}

/// Writes `rows` as CSV to `path`, every cell safe to open in a spreadsheet.
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), ReportError> {
    let text = io::spreadsheet_csv(rows, &[]).map_err(|e| ReportError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_text(path, &text)
}

/// Writes `value` as pretty JSON (with a final newline) to `path`.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), ReportError> {
    Ok(io::write_json_file(path, value)?)
}

/// Writes `text` to `path`.
pub fn write_text(path: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `scores.json`, `runs.csv`, `table1.{csv,json,txt}` and `over_time.{csv,json}` into
/// `dir`: the analysis `evaluate` and `reproduce` share. Returns Table 1 as text.
pub fn write_results(
    dir: &Path,
    s: &Scored,
    intervals: Option<&StatsConfig>,
) -> Result<String, ReportError> {
    io::create_dir(dir)?;
    write_json(&dir.join("scores.json"), &s.runs)?;
    write_csv(&dir.join("runs.csv"), &run_rows(s))?;
    let t1 = table1(s, intervals);
    write_table(dir, "table1", &t1)?;
    let text = table1_text(&t1);
    write_text(&dir.join("table1.txt"), &text)?;
    let ot: Vec<OverTimeBox> = over_time(s).into_iter().map(|(b, _)| b).collect();
    write_table(dir, "over_time", &ot)?;
    Ok(text)
}

/// The command and version behind a folder of runs, from the `manifest.json` that
/// `reproduce`, `agents` and `scenarios` leave in it (or in its parent, for `reproduce`'s
/// `runs/`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct MadeBy {
    /// The manifest read.
    #[serde(skip)]
    pub manifest: PathBuf,
    /// The tool's version.
    pub version: String,
    /// The command line.
    pub command: Vec<String>,
}

impl MadeBy {
    /// The manifest of `dir` (or of its parent), if one with a command and version is there.
    pub fn of(dir: &Path) -> Option<MadeBy> {
        [dir.join("manifest.json"), dir.join("../manifest.json")]
            .into_iter()
            .find_map(|m| {
                let mut made: MadeBy = io::read_json_file(&m).ok()?;
                made.manifest = m;
                Some(made)
            })
    }
}
