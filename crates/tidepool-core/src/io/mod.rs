//! Reading and writing the study's original file layouts (field and sample CSV files), a
//! JSON form of fields and samples, and the folders they make up (scenario sets with their
//! manifest, a run's files), and missions in ground stations' formats. Text in, text out; `read_*`/`write_*`/`load_*` add the files.

mod check;
mod field_csv;
mod json;
mod log_csv;
mod mission_out;
mod points_csv;
mod run_files;
mod samples_csv;
mod scenario_set;
mod spreadsheet;
mod text;

pub use text::line_at;

pub use check::samples_problem;
pub use field_csv::{
    ESTIMATE_COLUMNS, ESTIMATE_TITLE, FIELD_COLUMNS, FIELD_HEADER_LINES, FIELD_TITLE, field_csv,
    field_csv_with_variance, parse_field_csv, parse_field_csv_with_variance, read_field_csv,
    read_field_csv_with_variance, write_field_csv, write_field_csv_with_variance,
};
pub use json::{
    field_json, parse_field_json, parse_samples_json, read_field_json, read_samples_json,
    samples_json, write_field_json, write_samples_json,
};
pub use log_csv::{BinnedLog, LogRow, parse_log_csv, parse_log_rows, read_log_csv};
pub use mission_out::{
    Leg, MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MissionFormat, MissionOut, MissionSettings,
};
pub use points_csv::{GriddedPoints, grid_points_csv, read_points_csv};
pub use run_files::{who_file_name, write_run_files};
pub use samples_csv::{
    SAMPLES_HEADER, duplicate_cells, parse_samples_csv, read_samples_csv, samples_csv,
    write_samples_csv,
};
pub use scenario_set::{
    LoadedScenario, Manifest, ManifestEntry, SCENARIO_MANIFEST, ScenarioSet, VERSION, create_dir,
    generate_scenario_set, load_scenario_set, read_json_file, write_json_file, write_scenario_set,
};
pub use spreadsheet::{spreadsheet_cell, spreadsheet_csv};
