//! Sweeps: a plan's grid of settings x planners x scenarios x seeds as a deterministic list
//! of work units, each run on its own and written atomically to `DIR/units/`, so that any
//! shard of the list can run anywhere (a Slurm array task) and a rerun redoes only what is
//! not complete. [`merge`] turns the units into tables that are byte-identical however the
//! units were sharded, and names what is missing instead of reporting on part of a sweep.

mod error;
mod figures;
mod folder;
mod plan;
pub mod slurm;

pub use error::{MissingUnit, SweepError};
pub use figures::{RatioPoint, draw_ratio_figures, ratio_to_random};
pub use folder::{
    RunLog, SlurmRecord, SlurmScripts, SubmitError, prepare_folder, write_merged,
    write_slurm_scripts,
};
pub use plan::{EXAMPLE_PLAN, Plan, Setting, Variant, parse_plan};

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use tidepool_core::Grid;
use tidepool_core::io::who_file_name;
use tidepool_core::planner::{PlannerKind, Robot};
use tidepool_core::record::RunRecord;
use tidepool_core::scenario::{
    Family, GpDrawSpec, GpSampler, Scenario, ScenarioSpec, generate_scenario,
};

use crate::analysis::{Group, Scored, StatsConfig, run_rows, table1, versus};
use crate::batch::build_planner;
use crate::evaluation::{RunScores, Truth, evaluate_run};
use crate::progress::Observer;
use tidepool_core::simulate::run_robot;

/// Format version of unit files and of `sweep.json` (2: run scores list the steps shown a
/// suggestion instead of counting them, so version-1 units are redone, not misread).
pub const UNIT_VERSION: u32 = 2;

/// One unit of work: one planner on one scenario of one setting under one seed.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Unit {
    /// Index of the setting in the plan.
    pub setting: usize,
    /// Master seed.
    pub seed: u64,
    /// Scenario id (1-based; the families' blocks in plan order).
    pub scenario: usize,
    /// Planner name.
    pub planner: String,
}

impl Unit {
    /// Where the unit's file lives under the sweep folder (the planner's folder named
    /// through [`who_file_name`], so an `exec:` command line never leaves it).
    pub fn path(&self, dir: &Path) -> PathBuf {
        dir.join("units")
            .join(format!("s{:03}", self.setting))
            .join(who_file_name(&self.planner))
            .join(format!("seed{}_sc{:04}.json", self.seed, self.scenario))
    }
}

/// The family of scenario `id` of a plan.
pub fn family_of(plan: &Plan, id: usize) -> Family {
    plan.families[(id - 1) / plan.scenarios]
}

/// Every unit of the plan, in the one order shards and merges use: setting, planner,
/// seed, scenario (neighbours differ in their scenario, so interleaved shards share every
/// planner's work, slow and fast alike).
pub fn units(plan: &Plan) -> Vec<Unit> {
    let ids = plan.scenarios * plan.families.len();
    let mut out = Vec::new();
    for s in &plan.settings {
        for p in &plan.planners {
            for &seed in &plan.seeds {
                for id in 1..=ids {
                    out.push(Unit {
                        setting: s.index,
                        seed,
                        scenario: id,
                        planner: p.clone(),
                    });
                }
            }
        }
    }
    out
}

/// One shard of a sweep, written `I/K`: every K-th unit from the I-th (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I, in `0..count`.
    pub index: usize,
    /// K, at least 1.
    pub count: usize,
}

/// A shard written other than `I/K` with `0 <= I < K`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{text:?}: {problem}")]
pub struct ShardError {
    /// What was written.
    pub text: String,
    /// What is wrong with it.
    pub problem: &'static str,
}

impl std::str::FromStr for Shard {
    type Err = ShardError;

    fn from_str(s: &str) -> Result<Shard, ShardError> {
        let bad = |problem| ShardError {
            text: s.to_string(),
            problem,
        };
        let (i, k) = s.split_once('/').ok_or(bad("expected I/K, e.g. 0/4"))?;
        let index = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let count = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        if count == 0 || index >= count {
            return Err(bad("need 0 <= I < K"));
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The units of `shard`: every K-th unit from the I-th.
pub fn shard(units: Vec<Unit>, shard: Shard) -> Vec<Unit> {
    units
        .into_iter()
        .enumerate()
        .filter(|(n, _)| n % shard.count == shard.index)
        .map(|(_, u)| u)
        .collect()
}

/// What a unit produced: the same bytes whoever ran it (no timings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnitResult {
    /// The run's scores.
    pub scores: RunScores,
    /// The run, with its per-step planning times set to 0.
    pub run: RunRecord,
}

/// A unit's file: the unit, its result, the result's SHA-256 and (not hashed) its time.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct UnitFile {
    version: u32,
    unit: Unit,
    sha256: String,
    result: UnitResult,
    seconds: f64,
}

fn digest(result: &UnitResult) -> String {
    let bytes = serde_json::to_vec(result).expect("a unit result serialises");
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The state of a unit's file.
#[derive(Debug, Clone, PartialEq)]
pub enum UnitState {
    /// No file.
    Missing,
    /// A file that is not a complete, matching unit (with why): to be redone.
    Corrupt(String),
    /// A complete unit, with the seconds it took.
    Done(Box<UnitResult>, f64),
}

/// Reads and checks the file of `unit`: parsed, the same unit, the hash of its result.
pub fn read_unit(dir: &Path, unit: &Unit) -> UnitState {
    let path = unit.path(dir);
    let text = match std::fs::read(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return UnitState::Missing,
        Err(e) => return UnitState::Corrupt(format!("{}: {e}", path.display())),
    };
    let f: UnitFile = match serde_json::from_slice(&text) {
        Ok(f) => f,
        Err(e) => return UnitState::Corrupt(format!("{}: {e}", path.display())),
    };
    if f.version != UNIT_VERSION || &f.unit != unit {
        return UnitState::Corrupt(format!("{}: another unit or version", path.display()));
    }
    if digest(&f.result) != f.sha256 {
        return UnitState::Corrupt(format!("{}: its hash does not match", path.display()));
    }
    UnitState::Done(Box::new(f.result), f.seconds)
}

/// Writes `bytes` to `path` through a temporary file and a rename, so a reader (or a
/// killed writer) never leaves a half file under the final name. No fsync: a killed process
/// loses nothing it wrote, and a file torn by a machine crash fails its unit's hash check
/// and is redone, so a sync per unit would only cost time.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// A GP draw's factor is the spec's kernel on one grid.
type SamplerKey = (GpDrawSpec, Grid);

/// The fields a process has drawn, by (setting, seed, scenario), so every planner of a
/// scenario runs on the same one, and the GP-draw factorisations behind them (one per
/// distinct spec and grid).
#[derive(Default)]
struct Fields {
    samplers: Mutex<Vec<(SamplerKey, Arc<GpSampler>)>>,
    scenarios: Mutex<HashMap<(usize, u64, usize), Arc<Scenario>>>,
}

impl Fields {
    /// Scenario `id` of `setting` under `seed`, drawn once per process.
    fn scenario(&self, plan: &Plan, unit: &Unit, grid: &Grid) -> Result<Arc<Scenario>, SweepError> {
        let key = (unit.setting, unit.seed, unit.scenario);
        if let Some(s) = self.scenarios.lock().expect("scenario cache").get(&key) {
            return Ok(s.clone());
        }
        let family = family_of(plan, unit.scenario);
        let spec = plan.settings[unit.setting].spec(family).ok_or_else(|| {
            tidepool_core::Error::invalid(
                "families",
                format!("a sweep generates gp and mixture fields, not {family} fields"),
            )
        })?;
        let sampler = match &spec {
            ScenarioSpec::GpDraw(s) => Some(self.sampler(s, grid)?),
            ScenarioSpec::Mixture(_) => None,
        };
        let sc = generate_scenario(&spec, unit.scenario, unit.seed, grid, sampler.as_deref())?;
        let sc = Arc::new(sc);
        self.scenarios
            .lock()
            .expect("scenario cache")
            .insert(key, sc.clone());
        Ok(sc)
    }

    fn sampler(&self, spec: &GpDrawSpec, grid: &Grid) -> tidepool_core::Result<Arc<GpSampler>> {
        let mut v = self.samplers.lock().expect("sampler cache");
        if let Some((_, s)) = v.iter().find(|((k, g), _)| k == spec && g == grid) {
            return Ok(s.clone());
        }
        let s = Arc::new(spec.sampler(grid)?);
        v.push(((spec.clone(), *grid), s.clone()));
        Ok(s)
    }
}

/// Runs one unit: its scenario generated from (seed, id), the planner's mission, the scores.
fn run_unit(plan: &Plan, unit: &Unit, fields: &Fields) -> Result<UnitResult, SweepError> {
    let setting = &plan.settings[unit.setting];
    let grid = setting.grid()?;
    let family = family_of(plan, unit.scenario);
    let sc = fields.scenario(plan, unit, &grid)?;
    let (robot, mut opts) = match plan.variants.iter().find(|v| v.name == unit.planner) {
        Some(v) => (v.planner.clone(), v.options.clone()),
        None => (unit.planner.parse()?, plan.planner.clone()),
    };
    opts.gp.kernel = setting.kernel;
    opts.gp.warp = setting.warp;
    let mut run = run_robot(
        robot,
        &opts,
        &sc.field,
        sc.id,
        plan.mission,
        unit.seed,
        build_planner,
    )?;
    // A variant's runs carry its own name, so tables keep it apart from its planner.
    run.who.clone_from(&unit.planner);
    for s in &mut run.steps {
        s.seconds = 0.0;
    }
    let truth = [Truth {
        id: sc.id,
        family,
        field: &sc.field,
    }];
    let mut evaluation = plan.evaluation.clone();
    evaluation.gp.config.kernel = setting.eval_kernel;
    let scores = evaluate_run(&run, &truth, &evaluation)?;
    Ok(UnitResult { scores, run })
}

/// What a sweep run did.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RunSummary {
    /// Units in this shard.
    pub units: usize,
    /// Units already complete, skipped.
    pub skipped: usize,
    /// Units run now.
    pub ran: usize,
    /// Units whose file was corrupt or partial, run again (included in `ran`).
    pub redone: usize,
    /// Units that failed, with the error.
    pub failed: Vec<(Unit, String)>,
    /// Wall time of this run.
    pub wall_seconds: f64,
    /// Sum of the units' own times.
    pub unit_seconds: f64,
    /// Worker threads.
    pub threads: usize,
}

impl RunSummary {
    /// Units per second per core over this run (0 when nothing ran).
    pub fn units_per_second_per_core(&self) -> f64 {
        if self.ran == 0 || self.wall_seconds <= 0.0 {
            return 0.0;
        }
        self.ran as f64 / self.wall_seconds / self.threads.max(1) as f64
    }
}

/// The sweep's own record, written once: the plan as checked. A sweep folder holds one plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    /// Format version.
    pub version: u32,
    /// The checked plan.
    pub plan: Plan,
    /// Units of the whole sweep.
    pub units: usize,
}

/// Writes `DIR/sweep.json` for `plan`, or checks that the folder's plan is this one.
pub fn claim_folder(dir: &Path, plan: &Plan) -> Result<(), SweepError> {
    let path = dir.join("sweep.json");
    let rec = SweepRecord {
        version: UNIT_VERSION,
        plan: plan.clone(),
        units: units(plan).len(),
    };
    match std::fs::read(&path) {
        Ok(bytes) => {
            let old: SweepRecord = serde_json::from_slice(&bytes).map_err(json_error(&path))?;
            if old != rec {
                return Err(SweepError::AnotherPlan {
                    dir: dir.to_path_buf(),
                });
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let mut text = serde_json::to_vec_pretty(&rec).expect("plan serialises");
            text.push(b'\n');
            write_atomic(&path, &text).map_err(io_error(&path))
        }
        Err(e) => Err(io_error(&path)(e)),
    }
}

/// An I/O error, said of `path`.
fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A JSON error, said of `path`.
fn json_error(path: &Path) -> impl FnOnce(serde_json::Error) -> SweepError + '_ {
    move |source| SweepError::Json {
        path: path.to_path_buf(),
        source,
    }
}

/// Reads `DIR/sweep.json`.
pub fn read_folder(dir: &Path) -> Result<SweepRecord, SweepError> {
    let path = dir.join("sweep.json");
    let bytes = std::fs::read(&path).map_err(io_error(&path))?;
    serde_json::from_slice(&bytes).map_err(json_error(&path))
}

/// Runs the units of `todo` that are not complete in `dir` (on the current rayon pool),
/// each written as soon as it is done.
pub fn run_units(plan: &Plan, dir: &Path, todo: &[Unit], progress: &dyn Observer) -> RunSummary {
    let t0 = Instant::now();
    let states: Vec<UnitState> = todo.par_iter().map(|u| read_unit(dir, u)).collect();
    let mut summary = RunSummary {
        units: todo.len(),
        threads: rayon::current_num_threads(),
        ..RunSummary::default()
    };
    let mut work = Vec::new();
    for (u, st) in todo.iter().zip(states) {
        match st {
            UnitState::Done(..) => summary.skipped += 1,
            UnitState::Corrupt(why) => {
                tracing::warn!("redoing a unit: {why}");
                summary.redone += 1;
                work.push(u);
            }
            UnitState::Missing => work.push(u),
        }
    }
    progress.phase("units", work.len());
    let fields = Fields::default();
    let outcomes: Vec<(f64, Result<(), SweepError>)> = work
        .par_iter()
        .map(|u| {
            let t = Instant::now();
            let r = run_unit(plan, u, &fields).and_then(|result| {
                let seconds = t.elapsed().as_secs_f64();
                let file = UnitFile {
                    version: UNIT_VERSION,
                    unit: (*u).clone(),
                    sha256: digest(&result),
                    result,
                    seconds,
                };
                let bytes = serde_json::to_vec(&file).expect("a unit file serialises");
                let path = u.path(dir);
                write_atomic(&path, &bytes).map_err(io_error(&path))
            });
            progress.tick();
            (t.elapsed().as_secs_f64(), r)
        })
        .collect();
    for (u, (secs, r)) in work.iter().zip(outcomes) {
        summary.unit_seconds += secs;
        match r {
            Ok(()) => summary.ran += 1,
            Err(e) => summary.failed.push(((*u).clone(), e.to_string())),
        }
    }
    summary.wall_seconds = t0.elapsed().as_secs_f64();
    summary
}

/// Per shard of `k`: units done and missing (corrupt counts as missing), from the files.
pub fn status(plan: &Plan, dir: &Path, k: usize) -> Vec<(usize, usize)> {
    let all = units(plan);
    let done: Vec<bool> = all
        .par_iter()
        .map(|u| matches!(read_unit(dir, u), UnitState::Done(..)))
        .collect();
    let mut out = vec![(0, 0); k.max(1)];
    for (n, d) in done.iter().enumerate() {
        let slot = &mut out[n % k.max(1)];
        if *d {
            slot.0 += 1;
        } else {
            slot.1 += 1;
        }
    }
    out
}

/// The merged tables of a complete sweep (everything in them is a function of the units).
#[derive(Debug, Clone)]
pub struct Merged {
    /// `runs.csv`: one row per run and reconstruction, with its setting.
    pub runs_csv: Vec<u8>,
    /// `table1.csv`: per setting, Table 1 with intervals.
    pub table1_csv: Vec<u8>,
    /// `versus.csv`: per setting, every planner against `entropy` and against `random`.
    pub versus_csv: Vec<u8>,
    /// `ratio_random.csv`: the figures' numbers, each planner's mean RMSE ratio to
    /// `random` along every setting the plan varies.
    pub ratio_csv: Vec<u8>,
    /// The same points, to draw.
    pub ratios: Vec<RatioPoint>,
    /// Sum of the units' own times (not written with the tables).
    pub unit_seconds: f64,
}

#[derive(Serialize)]
struct SettingCols {
    setting: String,
    mixture_sd_min: f64,
    mixture_sd_max: f64,
    components_min: usize,
    components_max: usize,
    elongation_min: f64,
    elongation_max: f64,
    noise: f64,
    gp_log_ell_deg: f64,
    kernel: &'static str,
    warp: &'static str,
    eval_kernel: &'static str,
}

/// One record (header and values) of `value`, every cell safe in a spreadsheet.
fn csv_record<T: Serialize>(value: &T) -> Result<(String, String), csv::Error> {
    let text = tidepool_core::io::spreadsheet_csv(std::slice::from_ref(value), &[])?;
    let (head, body) = text.split_once('\n').unwrap_or((&text, ""));
    Ok((head.to_string(), body.to_string()))
}

/// A CSV table whose rows are a setting's columns followed by a row's.
#[derive(Default)]
struct SettingTable(Vec<u8>);

/// A setting's columns as a CSV record (header, values).
fn setting_record(s: &Setting) -> Result<(String, String), csv::Error> {
    csv_record(&SettingCols {
        setting: s.label(),
        mixture_sd_min: s.mixture_sd[0],
        mixture_sd_max: s.mixture_sd[1],
        components_min: s.mixture_components[0],
        components_max: s.mixture_components[1],
        elongation_min: s.elongation[0],
        elongation_max: s.elongation[1],
        noise: s.noise,
        gp_log_ell_deg: s.gp_log_ell_deg,
        kernel: s.kernel.name(),
        warp: s.warp.name(),
        eval_kernel: s.eval_kernel.name(),
    })
}

impl SettingTable {
    /// Appends `row` after the setting's columns `cols` (from [`setting_record`]).
    fn push<T: Serialize>(&mut self, cols: &(String, String), row: &T) -> Result<(), csv::Error> {
        let (sh, sv) = cols;
        let (rh, rv) = csv_record(row)?;
        if self.0.is_empty() {
            self.0.extend_from_slice(format!("{sh},{rh}\n").as_bytes());
        }
        self.0
            .extend_from_slice(format!("{},{rv}", sv.trim_end_matches('\n')).as_bytes());
        Ok(())
    }
}

/// Merges a sweep: `Err` with the missing (or corrupt) units named when it is incomplete.
pub fn merge(plan: &Plan, dir: &Path, stats: &StatsConfig) -> Result<Merged, SweepError> {
    let all = units(plan);
    let states: Vec<UnitState> = all.par_iter().map(|u| read_unit(dir, u)).collect();
    let mut missing = Vec::new();
    let mut by_setting: HashMap<usize, Vec<RunScores>> = HashMap::new();
    let mut unit_seconds = 0.0;
    for (u, st) in all.iter().zip(states) {
        match st {
            UnitState::Done(r, secs) => {
                unit_seconds += secs;
                by_setting.entry(u.setting).or_default().push(r.scores);
            }
            UnitState::Missing => missing.push(MissingUnit {
                unit: u.clone(),
                path: u.path(dir),
                corrupt: None,
            }),
            UnitState::Corrupt(why) => missing.push(MissingUnit {
                unit: u.clone(),
                path: u.path(dir),
                corrupt: Some(why),
            }),
        }
    }
    if !missing.is_empty() {
        return Err(SweepError::Incomplete {
            total: all.len(),
            missing,
        });
    }
    let ratios = ratio_to_random(plan, &by_setting, stats);
    let ratio_csv = tidepool_core::io::spreadsheet_csv(&ratios, &["axis"])?.into_bytes();
    let (mut runs, mut t1, mut vs) = (
        SettingTable::default(),
        SettingTable::default(),
        SettingTable::default(),
    );
    for s in &plan.settings {
        let cols = setting_record(s)?;
        let scored = Scored::new(by_setting.remove(&s.index).unwrap_or_default(), Vec::new());
        for r in run_rows(&scored) {
            runs.push(&cols, &r)?;
        }
        for r in table1(&scored, Some(stats)) {
            t1.push(&cols, &r)?;
        }
        let floor = Group::from(Robot::Lattice);
        let floor = scored.order.contains(&floor).then_some(&floor);
        for reference in [PlannerKind::Entropy, PlannerKind::Random] {
            let g = Group::from(reference);
            if scored.order.contains(&g) {
                for r in versus(&scored, &g, floor, Some(stats)) {
                    vs.push(&cols, &r)?;
                }
            }
        }
    }
    Ok(Merged {
        runs_csv: runs.0,
        table1_csv: t1.0,
        versus_csv: vs.0,
        ratio_csv,
        ratios,
        unit_seconds,
    })
}

#[cfg(test)]
mod tests;
