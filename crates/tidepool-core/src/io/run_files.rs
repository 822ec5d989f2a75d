//! A run folder's files: each run as `scenario_NN_samples.csv` (original layout),
//! `_waypoints.csv` and `_run.json` (the full record). Reading folders of them back is the
//! evaluation's (`tidepool_eval::runs`).

use std::path::Path;

use super::scenario_set::create_dir;
use super::text::write_text;
use super::write_samples_csv;
use crate::record::RunRecord;
use crate::{Grid, Result};

/// A run's `who` as a file or folder name: itself when it is only letters, digits, `_`,
/// `-` and `.` (every built-in planner and participant code); otherwise (a planner's
/// command line, `exec:python3 /home/me/p.py`) those characters with the rest as `_`, at
/// most 40 of them, then `-` and 8 hex digits of its FNV-1a hash, so that two commands never
/// share a folder and none writes outside it.
pub fn who_file_name(who: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if !who.is_empty() && who.chars().all(plain) && !who.starts_with('.') {
        return who.to_string();
    }
    let kept: String = who
        .chars()
        .map(|c| if plain(c) { c } else { '_' })
        .take(40)
        .collect();
    let hash = who.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{}-{:08x}", kept.trim_start_matches('.'), hash as u32)
}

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

#[cfg(test)]
mod tests {
    use super::who_file_name;

    #[test]
    fn a_planners_command_becomes_a_safe_folder_name_and_plain_names_stay() {
        for plain in ["mi", "entropy_mean", "E2E-LARGE", "lookahead_d3"] {
            assert_eq!(who_file_name(plain), plain);
        }
        let a = who_file_name("exec:python3 /home/me/p.py");
        assert!(a.starts_with("exec_python3__home_me_p.py-"), "{a}");
        assert_ne!(a, who_file_name("exec:python3 /home/me/p_py"));
        for hostile in ["exec:../../etc", "..", "exec:a/b", ".hidden", ""] {
            let f = who_file_name(hostile);
            assert!(
                !f.contains('/') && !f.starts_with('.') && !f.is_empty(),
                "{hostile:?} -> {f}"
            );
        }
    }
}
