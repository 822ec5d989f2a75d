//! `reproduce`: the robot half of the paper from scratch, once or over many seeds: fresh
//! scenarios, every robot's missions, both reconstructions, and the folder of results
//! (scenarios, run files, tables, figures, manifest) that `report --runs` reads back.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use tidepool_core::Grid;
use tidepool_core::io::{self, LoadedScenario};
use tidepool_core::path::MissionConfig;
use tidepool_core::planner::{PlannerKind, PlannerOpts, Robot};
use tidepool_core::record::RunRecord;
use tidepool_core::scenario::ScenarioSpec;

use crate::analysis::{
    Group, Scored, SeedRow, StatsConfig, per_seed, per_seed_text, versus, versus_text,
};
use crate::batch::{BatchConfig, run_missions};
use crate::evaluation::{EvalConfig, RunScores, Truth, evaluate_runs};
use crate::figures::{run_set_figures, summary_figures};
use crate::progress::Observer;
use crate::report::ReportError;
use crate::results::{write_csv, write_json, write_results, write_table, write_text};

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

/// The robot study under `seed`: scenarios from `specs` on `grid`, the missions of
/// `cfg` (its seed replaced by `seed`), scored with `eval`.
pub fn replicate(
    seed: u64,
    specs: &[ScenarioSpec],
    grid: &Grid,
    cfg: &BatchConfig,
    eval: &EvalConfig,
    progress: &dyn Observer,
) -> Result<Replication, ReportError> {
    let t = Instant::now();
    let scenarios = io::generate_scenario_set(specs, seed, grid)?;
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
    /// The grid the scenarios were generated on (the paper's unless `--cols`/`--rows`;
    /// manifests from before it was recorded were all the paper's).
    #[serde(default = "Grid::paper")]
    pub grid: Grid,
    /// The intervals' settings, when intervals were computed.
    pub intervals: Option<StatsConfig>,
    /// Time spent.
    pub seconds: Seconds,
    /// Planner GP fits over all missions.
    pub planner_gp_fits: usize,
    /// Log-marginal-likelihood evaluations of those fits.
    pub planner_lml_evaluations: usize,
}

/// Which figures a reproduction draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figures {
    /// None (numbers only).
    None,
    /// Table 1 as boxes per family only: for runs over many scenarios.
    Summary,
    /// A map per run, a box per field and the summary (a single seed only).
    All,
}

/// A whole reproduction: the seeds, the scenarios' settings, the missions and the scoring.
#[derive(Debug, Clone)]
pub struct Reproduce {
    /// The master seeds, one replication each.
    pub seeds: Vec<u64>,
    /// The scenarios' generator settings.
    pub specs: Vec<ScenarioSpec>,
    /// The grid they are generated on.
    pub grid: Grid,
    /// Scenarios per family (recorded in the manifest).
    pub per_family: usize,
    /// The robots, their settings and the mission rules.
    pub batch: BatchConfig,
    /// The scoring.
    pub eval: EvalConfig,
    /// Interval settings of the tables (`None`: means only).
    pub intervals: Option<StatsConfig>,
    /// The figures to draw.
    pub figures: Figures,
}

/// What a reproduction's folder says, as text for the terminal.
#[derive(Debug, Clone, Default)]
pub struct Texts {
    /// Table 1.
    pub table1: String,
    /// Every other robot against `entropy` (and the floor), when both ran.
    pub versus: String,
    /// Per-seed means, over several seeds.
    pub per_seed: String,
}

impl Reproduce {
    /// Runs every replication (in parallel within each, on the current thread pool).
    pub fn run(&self, progress: &dyn Observer) -> Result<Vec<Replication>, ReportError> {
        self.seeds
            .iter()
            .map(|&s| {
                replicate(
                    s,
                    &self.specs,
                    &self.grid,
                    &self.batch,
                    &self.eval,
                    progress,
                )
            })
            .collect()
    }

    /// Writes the folder `out`: for a single seed `scenarios/` and `runs/<robot>/`; always
    /// `results/` (Table 1, over time, versus entropy, per seed over several seeds),
    /// `figures/` as chosen and `manifest.json` (with `command` and `compute_seconds`), which
    /// it also returns.
    pub fn write(
        &self,
        out: &Path,
        studies: &[Replication],
        command: Vec<String>,
        compute_seconds: f64,
    ) -> Result<(Texts, ReproduceManifest), ReportError> {
        let t = Instant::now();
        let Some(first) = studies.first() else {
            return Err(ReportError::Empty("no replication ran".into()));
        };
        let single = studies.len() == 1;
        if single {
            io::write_scenario_set(
                &out.join("scenarios"),
                &first.scenarios,
                Some(self.seeds[0]),
            )?;
            for r in &first.runs {
                io::write_run_files(
                    &out.join("runs").join(io::who_file_name(&r.who)),
                    r,
                    first.scenarios[0].field.grid(),
                )?;
            }
        }
        let all_scores: Vec<RunScores> = studies
            .iter()
            .flat_map(|s| s.scores.iter().cloned())
            .collect();
        let scored = Scored::new(all_scores, Vec::new());
        let results = out.join("results");
        let mut texts = Texts {
            table1: write_results(&results, &scored, self.intervals.as_ref())?,
            ..Texts::default()
        };
        // Every other robot against the paper's planner, paired by scenario, and the floor.
        let entropy = Group::from(PlannerKind::Entropy);
        let floor = Group::from(Robot::Lattice);
        if scored.order.contains(&entropy) && scored.robots().len() > 1 {
            let floor = scored.order.contains(&floor).then_some(&floor);
            let rows = versus(&scored, &entropy, floor, self.intervals.as_ref());
            write_table(&results, "versus_entropy", &rows)?;
            texts.versus = versus_text(&rows);
        }
        // Per-seed means only say something over several seeds.
        if !single {
            let seed_rows: Vec<SeedRow> = per_seed(&scored);
            texts.per_seed = per_seed_text(&seed_rows);
            write_csv(&results.join("per_seed.csv"), &seed_rows)?;
            write_text(&results.join("per_seed.txt"), &texts.per_seed)?;
        }
        match self.figures {
            Figures::Summary => {
                summary_figures(&scored, out, "figures")?;
            }
            Figures::All if single => {
                let truths: Vec<_> = first.scenarios.iter().map(Truth::from).collect();
                // One seed: its scores are all of `scored`.
                run_set_figures(&scored, &first.runs, &truths, out, "figures")?;
            }
            _ => {}
        }
        let steps = || studies.iter().flat_map(|s| &s.runs).flat_map(|r| &r.steps);
        let manifest = ReproduceManifest {
            tool: "tidepool".into(),
            version: io::VERSION.into(),
            command,
            seeds: self.seeds.clone(),
            scenario_specs: self.specs.clone(),
            scenarios_per_family: self.per_family,
            planners: self.batch.planners.clone(),
            planner: self.batch.planner.clone(),
            mission: self.batch.mission,
            evaluation: self.eval.clone(),
            grid: self.grid,
            intervals: self.intervals,
            seconds: Seconds {
                per_seed_scenarios_missions_evaluation: studies.iter().map(|s| s.seconds).collect(),
                compute_total: compute_seconds,
                writing: t.elapsed().as_secs_f64(),
            },
            planner_gp_fits: steps().filter(|s| s.fit.is_some()).count(),
            planner_lml_evaluations: steps()
                .filter_map(|s| s.fit.as_ref().map(|f| f.evaluations))
                .sum(),
        };
        write_json(&out.join("manifest.json"), &manifest)?;
        Ok((texts, manifest))
    }
}
