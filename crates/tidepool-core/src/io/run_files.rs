//! A run folder's files: each run as `scenario_NN_samples.csv` (original layout),
//! `_waypoints.csv` and `_run.json` (the full record). Reading folders of them back is the
//! evaluation's (`tidepool_eval::runs`).

use std::path::Path;

use super::scenario_set::create_dir;
use super::text::write_text;
use super::write_samples_csv;
use crate::record::RunRecord;
use crate::{Grid, Result};

/// Writes a run: samples in the original layout, waypoints CSV and the full record JSON.
pub fn write_run_files(dir: &Path, run: &RunRecord, grid: &Grid) -> Result<()> {
    create_dir(dir)?;
    let stem = format!("scenario_{:02}", run.scenario);
    write_samples_csv(&dir.join(format!("{stem}_samples.csv")), grid, &run.samples)?;
    let mut wp = String::from("step,col,row,longitude,latitude\n");
    for (i, c) in run.waypoints.iter().enumerate() {
        let [lon, lat] = grid.lonlat(*c);
        wp += &format!("{},{},{},{lon:.10},{lat:.10}\n", i + 1, c.col, c.row);
    }
    write_text(&dir.join(format!("{stem}_waypoints.csv")), &wp)?;
    super::scenario_set::write_json_file(&dir.join(format!("{stem}_run.json")), run)
}
