//! The results folder every scoring command writes (scores, runs, Table 1, errors over
//! time), one replication of the robot study (`reproduce`: scenarios, missions, scores), and
//! the manifest that says which command made a folder, written and read as one type.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use tidepool_core::Grid;
use tidepool_core::io::{self, LoadedScenario};
use tidepool_core::path::MissionConfig;
use tidepool_core::planner::{PlannerOpts, Robot};
use tidepool_core::record::RunRecord;
use tidepool_core::scenario::ScenarioSpec;

use crate::analysis::{OverTimeBox, Scored, StatsConfig, over_time, run_rows, table1, table1_text};
use crate::batch::{BatchConfig, run_missions};
use crate::evaluation::{EvalConfig, RunScores, Truth, evaluate_runs};
use crate::progress::Observer;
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

/// One replication of the robot study: its scenarios, runs and scores, and the seconds
/// spent making the scenarios, flying the missions and scoring them.
#[derive(Debug, Clone)]
pub struct Replication {
    /// The fresh scenarios.
    pub scenarios: Vec<LoadedScenario>,
    /// Every robot's run on every scenario.
    pub runs: Vec<RunRecord>,
    /// Their scores.
    pub scores: Vec<RunScores>,
    /// Seconds: scenarios, missions, evaluation.
    pub seconds: [f64; 3],
}

/// The robot study under `seed`: scenarios from `specs` on the paper's grid, the missions of
/// `cfg` (its seed replaced by `seed`), scored with `eval`.
pub fn replicate(
    seed: u64,
    specs: &[ScenarioSpec],
    cfg: &BatchConfig,
    eval: &EvalConfig,
    progress: &dyn Observer,
) -> Result<Replication, ReportError> {
    let t = Instant::now();
    let scenarios = io::generate_scenario_set(specs, seed, &Grid::paper())?;
    let t_scen = t.elapsed().as_secs_f64();
    let truths: Vec<Truth<'_>> = scenarios.iter().map(Truth::from).collect();
    let cfg = BatchConfig {
        seed,
        ..cfg.clone()
    };
    let t = Instant::now();
    let runs = run_missions(&truths, &cfg, progress)?;
    let t_miss = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let scores = evaluate_runs(&runs, &truths, eval, progress)?;
    let t_eval = t.elapsed().as_secs_f64();
    Ok(Replication {
        scenarios,
        runs,
        scores,
        seconds: [t_scen, t_miss, t_eval],
    })
}

/// Seconds a `reproduce` spent, as its manifest records them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Seconds {
    /// Per seed: scenarios, missions, evaluation.
    pub per_seed_scenarios_missions_evaluation: Vec<[f64; 3]>,
    /// All computing.
    pub compute_total: f64,
    /// Writing the files.
    pub writing: f64,
}

/// `manifest.json` of a `reproduce` folder: what was run, with which settings, and how long
/// it took.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReproduceManifest {
    /// The tool (`tidepool`).
    pub tool: String,
    /// Its version.
    pub version: String,
    /// The command line.
    pub command: Vec<String>,
    /// The master seeds.
    pub seeds: Vec<u64>,
    /// The scenarios' generator settings.
    pub scenario_specs: Vec<ScenarioSpec>,
    /// Scenarios per family.
    pub scenarios_per_family: usize,
    /// The robots.
    pub planners: Vec<Robot>,
    /// Their settings.
    pub planner: PlannerOpts,
    /// Budget, waypoint limit and start.
    pub mission: MissionConfig,
    /// The scoring.
    pub evaluation: EvalConfig,
    /// The intervals' settings, when intervals were computed.
    pub intervals: Option<StatsConfig>,
    /// Time spent.
    pub seconds: Seconds,
    /// Planner GP fits over all missions.
    pub planner_gp_fits: usize,
    /// Log-marginal-likelihood evaluations of those fits.
    pub planner_lml_evaluations: usize,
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
