//! What the subcommands share: scenario sets on disk, run files, thread pools.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use tidepool_core::gp::{GpConfig, Kernel, Tuning, Warp};
use tidepool_core::io;
use tidepool_core::path::MissionConfig;
use tidepool_core::planner::{Candidates, MeanScale, PlannerOpts};
use tidepool_core::record::RunKind;
use tidepool_core::scenario::{CountRange, Interval, MixtureOverrides, ScenarioSpec, study_specs};
use tidepool_core::{CoordFrame, Grid};
use tidepool_eval::analysis::StatsConfig;
use tidepool_eval::evaluation::EvalConfig;

pub use tidepool_core::io::LoadedScenario;

/// Parameters of the mixture scenarios (7-12) that the paper left open.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct MixtureOpts {
    /// Blob size range (geometric-mean standard deviation), metres: MIN,MAX.
    #[arg(long, value_delimiter = ',', value_name = "MIN,MAX")]
    pub mixture_sd: Option<Vec<f64>>,
    /// Number of blobs per mixture: MIN,MAX.
    #[arg(long, value_delimiter = ',', value_name = "MIN,MAX")]
    pub mixture_components: Option<Vec<usize>>,
    /// Blob elongation (major/minor sd) range: MIN,MAX.
    #[arg(long, value_delimiter = ',', value_name = "MIN,MAX")]
    pub mixture_elongation: Option<Vec<f64>>,
}

impl MixtureOpts {
    /// `per_family` GP specs then `per_family` mixture specs, with these mixture parameters,
    /// validated (the paper: 6 and 6).
    pub fn specs_per_family(&self, per_family: usize) -> Result<Vec<ScenarioSpec>> {
        if per_family == 0 {
            bail!("--scenarios must be at least 1 (scenarios per family)");
        }
        for (name, len) in [
            ("--mixture-sd", self.mixture_sd.as_ref().map(Vec::len)),
            (
                "--mixture-components",
                self.mixture_components.as_ref().map(Vec::len),
            ),
            (
                "--mixture-elongation",
                self.mixture_elongation.as_ref().map(Vec::len),
            ),
        ] {
            if len.is_some_and(|n| n != 2) {
                bail!("{name} takes two numbers, MIN,MAX");
            }
        }
        let pair = |v: &Option<Vec<f64>>| v.as_ref().map(|v| Interval::new(v[0], v[1]));
        let mix = MixtureOverrides {
            sd_m: pair(&self.mixture_sd),
            components: self.mixture_components.as_ref().map(|v| CountRange {
                min: v[0],
                max: v[1],
            }),
            elongation: pair(&self.mixture_elongation),
        };
        Ok(study_specs(per_family, &mix)?)
    }
}

pub use tidepool_core::scenario::PAPER_PER_FAMILY;

/// The grid of generated scenarios: the paper's 10 m cells from its south-west corner, any
/// number of them.
#[derive(clap::Args, Debug, Clone, Copy, PartialEq, Eq)]
pub struct GridOpts {
    /// Columns of generated scenarios (10 m cells, east); the paper's grid has 41.
    #[arg(long, default_value_t = 41, value_name = "C")]
    pub cols: usize,
    /// Rows of generated scenarios (10 m cells, north); the paper's grid has 21.
    #[arg(long, default_value_t = 21, value_name = "R")]
    pub rows: usize,
}

impl Default for GridOpts {
    fn default() -> Self {
        let g = Grid::paper();
        GridOpts {
            cols: g.cols(),
            rows: g.rows(),
        }
    }
}

impl GridOpts {
    /// The grid, or an error naming the option out of range.
    pub fn grid(&self) -> Result<Grid> {
        for (name, n) in [("--cols", self.cols), ("--rows", self.rows)] {
            if !(2..=MAX_GRID_SIDE).contains(&n) {
                bail!("{name} {n}: must be from 2 to {MAX_GRID_SIDE}");
            }
        }
        Ok(Grid::paper().with_size(self.cols, self.rows)?)
    }
}

/// The longest side of a generated grid (cells).
const MAX_GRID_SIDE: usize = 2000;

/// The paper's 12 scenarios generated from `seed` on `grid`, with `mix`'s mixture parameters.
pub fn generate_scenarios(
    seed: u64,
    mix: &MixtureOpts,
    grid: &GridOpts,
) -> Result<Vec<LoadedScenario>> {
    generate_scenario_set(seed, mix, grid, PAPER_PER_FAMILY)
}

/// `per_family` GP fields (ids 1..=n) then `per_family` mixtures (n+1..=2n) from `seed`.
pub fn generate_scenario_set(
    seed: u64,
    mix: &MixtureOpts,
    grid: &GridOpts,
    per_family: usize,
) -> Result<Vec<LoadedScenario>> {
    Ok(io::generate_scenario_set(
        &mix.specs_per_family(per_family)?,
        seed,
        &grid.grid()?,
    )?)
}

/// Loads a scenario folder, showing what the reader had to assume.
pub fn load_scenarios(dir: &Path) -> Result<Vec<LoadedScenario>> {
    let set = io::load_scenario_set(dir)?;
    for n in &set.notes {
        eprintln!("{n}");
    }
    Ok(set.scenarios)
}

/// Scenarios from `dir` if given (where a grid other than the default is an error: the
/// folder has its own), else generated from `seed` on `grid`.
pub fn scenarios_from(
    dir: Option<&Path>,
    seed: u64,
    mix: &MixtureOpts,
    grid: &GridOpts,
) -> Result<Vec<LoadedScenario>> {
    match dir {
        Some(_) if *grid != GridOpts::default() => {
            bail!(
                "--cols and --rows size generated scenarios; a --scenarios folder has its own grid"
            )
        }
        Some(d) => load_scenarios(d),
        None => generate_scenarios(seed, mix, grid),
    }
}

/// Reads runs (and the participants beside them) from files and folders, showing the
/// reader's warnings.
pub fn load_runs(
    paths: &[PathBuf],
    scenarios: &[LoadedScenario],
    samples_kind: RunKind,
) -> Result<tidepool_eval::runs::RunSet> {
    let set = tidepool_eval::runs::load_runs(paths, scenarios, samples_kind)?;
    for n in &set.notes {
        eprintln!("warning: {n}");
    }
    Ok(set)
}

/// Runs `f` on a rayon pool of `threads` workers (all cores when `None`).
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("starting the thread pool")?;
    Ok(pool.install(f))
}

/// Options of the model-based planners.
#[derive(clap::Args, Debug, Clone)]
pub struct PlannerArgs {
    /// Weight of the mean term of entropy_mean.
    #[arg(long, default_value_t = 0.25)]
    pub alpha: f64,
    /// Mean normalisation of entropy_mean: sign-safe (the paper's mu/max(mu), but
    /// mu/max|mu| when every predicted mean is negative) or paper (mu/max(mu) always,
    /// which then favours the lowest means).
    #[arg(long, value_enum, default_value_t = MeanScale::SignSafe)]
    pub mean_scale: MeanScale,
    /// Planner GP with GPML's covNoise semantics: noise also at query points that
    /// coincide with samples (the paper's planner); default: scikit-learn's latent posterior.
    #[arg(long)]
    pub coincident_noise: bool,
    /// Cells a GP planner may choose: all (any cell but the current one, as the paper's
    /// planner) or unrevealed (every waypoint reveals something new).
    #[arg(long, value_enum, default_value_t = Candidates::All)]
    pub candidates: Candidates,
    /// Waypoints per plan scored by lookahead.
    #[arg(long, default_value_t = 2)]
    pub depth: usize,
    /// Best steps lookahead follows at each level beyond the first.
    #[arg(long, default_value_t = 5)]
    pub beam: usize,
    /// Weight of the posterior standard deviation in ucb's mu + beta sd.
    #[arg(long, default_value_t = 2.0)]
    pub beta: f64,
    /// Optimise the planner GP's hyperparameters every K waypoints, holding them in
    /// between (each step's fit says so); 1, before every waypoint, is the paper's
    /// protocol. For large areas: the effect on RMSE is in docs/guide/performance.md.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub refit_every: usize,
    /// variance_rate and lookahead score only the segments that reveal at most K times the
    /// pace (budget left / waypoints left): an approximation for large areas, recorded in
    /// each run; default every segment, exactly.
    #[arg(long, value_name = "K")]
    pub segment_cap: Option<usize>,
    /// Seconds a planner in another process (--planner exec:CMD) may take over each
    /// answer before its run fails.
    #[arg(long, value_name = "SECONDS", default_value_t = tidepool_core::planner::DEFAULT_EXEC_TIMEOUT)]
    pub exec_timeout: f64,
    /// Kernel of the planners' GP: se (the paper's), matern32 or matern52.
    #[arg(long, value_enum, default_value_t = Kernel::Se)]
    pub kernel: Kernel,
    /// What the planners' GP models: none (the values) or log (ln(value + --warp-offset),
    /// predictions mapped back by the median).
    #[arg(long, value_enum, default_value_t = WarpKind::None)]
    pub warp: WarpKind,
    /// The offset c of --warp log, in the fields' units.
    #[arg(long, default_value_t = 1.0)]
    pub warp_offset: f64,
}

/// The warps of the command line (the offset is its own option).
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum WarpKind {
    /// Model the values themselves.
    None,
    /// Model ln(value + offset).
    Log,
}

impl WarpKind {
    /// The library's warp with offset `offset`, validated (`flag` names the option).
    fn warp(self, offset: f64, flag: &str) -> Result<Warp> {
        let w = match self {
            WarpKind::None => Warp::None,
            WarpKind::Log => Warp::Log { offset },
        };
        w.check().map_err(|e| anyhow::anyhow!("{flag}: {e}"))?;
        Ok(w)
    }
}

impl PlannerArgs {
    /// The library's planner settings, validated.
    pub fn opts(&self) -> Result<PlannerOpts> {
        let mut gp = GpConfig::planner();
        gp.coincident_noise = self.coincident_noise;
        gp.kernel = self.kernel;
        gp.warp = self.warp.warp(self.warp_offset, "--warp-offset")?;
        let opts = PlannerOpts {
            alpha: self.alpha,
            mean_scale: self.mean_scale,
            gp,
            candidates: self.candidates,
            depth: self.depth,
            beam: self.beam,
            beta: self.beta,
            refit_every: self.refit_every,
            segment_cap: self.segment_cap,
            exec_timeout: self.exec_timeout,
        };
        opts.check().map_err(|e| anyhow::anyhow!("--{}", e))?;
        Ok(opts)
    }
}

/// A mission's rules on the command line: budget, waypoint limit, start.
#[derive(clap::Args, Debug, Clone)]
pub struct MissionArgs {
    /// Budget of revealed cells (default 190; with --budget-m or --budget-s, all the water
    /// reachable unless given).
    #[arg(long)]
    pub budget: Option<usize>,
    /// A budget of track length, metres: the leg that spends it stops at the last cell it
    /// reaches (the path rule's cells stay the sensing model).
    #[arg(long, value_name = "METRES", conflicts_with = "budget_s")]
    pub budget_m: Option<f64>,
    /// A budget of time, seconds, at --at-speed: a track length of their product.
    #[arg(long, value_name = "SECONDS", requires = "at_speed")]
    pub budget_s: Option<f64>,
    /// The speed of --budget-s, m/s.
    #[arg(long, value_name = "M/S", requires = "budget_s")]
    pub at_speed: Option<f64>,
    /// Waypoint limit.
    #[arg(long, default_value_t = 40)]
    pub max_waypoints: usize,
    /// Where the vehicle starts, WGS84 degrees (the cell nearest it, then the water cell
    /// nearest that on a field with land); default: the top-left cell, as the paper.
    #[arg(long, value_name = "LON,LAT", allow_hyphen_values = true)]
    pub start: Option<String>,
}

impl MissionArgs {
    /// The start given, lon/lat.
    pub fn start_lonlat(&self) -> Result<Option<[f64; 2]>> {
        self.start
            .as_deref()
            .map(|s| parse_lonlat(s, "--start"))
            .transpose()
    }

    /// The rules without a start: the budgets (a time at a speed as its track length) and
    /// the waypoint limit.
    pub fn config(&self) -> Result<MissionConfig> {
        let budget_m = match (self.budget_m, self.budget_s, self.at_speed) {
            (Some(m), _, _) => Some(m),
            (None, Some(s), Some(v)) => {
                if !(s.is_finite() && v.is_finite() && s > 0.0 && v > 0.0) {
                    bail!("--budget-s {s} at --at-speed {v}: both must be above 0");
                }
                Some(s * v)
            }
            _ => None,
        };
        let budget = match (self.budget, budget_m) {
            (Some(b), _) => b,
            // Capped at the reachable water by the Mission.
            (None, Some(_)) => usize::MAX,
            (None, None) => 190,
        };
        Ok(MissionConfig {
            budget,
            max_waypoints: self.max_waypoints,
            start: None,
            budget_m,
        })
    }

    /// The rules on `grid` (named `what` in messages): the start's cell, when given.
    pub fn config_on(&self, grid: &Grid, what: &str) -> Result<MissionConfig> {
        let start = match self.start_lonlat()? {
            None => None,
            Some([lon, lat]) => match grid.nearest_cell(lon, lat) {
                Some((cell, _)) => Some(cell),
                None => bail!("--start {lon},{lat} is outside {what}"),
            },
        };
        Ok(MissionConfig {
            start,
            ..self.config()?
        })
    }
}

/// Options of the bootstrap intervals of the tables.
#[derive(clap::Args, Debug, Clone)]
pub struct StatsArgs {
    /// Bootstrap resamples per interval of Table 1 and the paired tests (0: means only, no
    /// intervals).
    #[arg(long, default_value_t = 10_000)]
    pub resamples: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub bootstrap_seed: u64,
}

impl StatsArgs {
    /// The library's interval settings, or `None` for none.
    pub fn config(&self) -> Option<StatsConfig> {
        (self.resamples > 0).then(|| StatsConfig {
            resamples: self.resamples,
            seed: self.bootstrap_seed,
            ..StatsConfig::default()
        })
    }
}

/// Options of the scoring of runs.
#[derive(clap::Args, Debug, Clone)]
pub struct EvalArgs {
    /// Coordinates for V4, comma-separated; the first is the headline (paper: deg).
    #[arg(long, value_enum, default_value = "deg,m", value_delimiter = ',')]
    pub coords: Vec<CoordFrame>,
    /// Extra deterministic starts of every evaluation-GP fit, to guard against a poor
    /// local optimum (default: the evaluation GP's own setting).
    #[arg(long)]
    pub eval_restarts: Option<usize>,
    /// Skip the GP refits after 20, 40, ..., 190 samples.
    #[arg(long)]
    pub no_over_time: bool,
    /// The reconstruction GP: evaluation (the paper's: SE with starting values ell 5.5 cells,
    /// sf2 e^3, sn2 e^-2) or planner (the planner's starting values, ell 5.5 cells, sf2 e,
    /// sn2 e^2 + e^-2).
    #[arg(long, value_enum, default_value_t = EvalGp::Evaluation)]
    pub eval_gp: EvalGp,
    /// Kernel of the reconstruction GP: se (the paper's), matern32 or matern52.
    #[arg(long, value_enum, default_value_t = Kernel::Se)]
    pub eval_kernel: Kernel,
    /// What the reconstruction GP models: none or log (ln(value + --eval-warp-offset),
    /// the map is the median mapped back).
    #[arg(long, value_enum, default_value_t = WarpKind::None)]
    pub eval_warp: WarpKind,
    /// The offset c of --eval-warp log, in the fields' units.
    #[arg(long, default_value_t = 1.0)]
    pub eval_warp_offset: f64,
}

/// Which starting values the reconstruction GP is fitted from.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum EvalGp {
    /// The paper's evaluation GP (ell 5.5 cells, sf2 e^3, sn2 e^-2).
    Evaluation,
    /// The planner's starting values (ell 5.5 cells, sf2 e, sn2 e^2 + e^-2).
    Planner,
}

impl EvalArgs {
    /// The library's scoring settings, validated.
    pub fn config(&self) -> Result<EvalConfig> {
        let mut seen = Vec::new();
        for c in &self.coords {
            if seen.contains(c) {
                bail!("--coords names {} twice", c.name());
            }
            seen.push(*c);
        }
        let mut cfg = EvalConfig {
            v4_coords: self.coords.clone(),
            over_time: !self.no_over_time,
            ..EvalConfig::default()
        };
        cfg.gp.config = match self.eval_gp {
            EvalGp::Evaluation => GpConfig::evaluation(),
            EvalGp::Planner => GpConfig::planner(),
        };
        cfg.gp.config.kernel = self.eval_kernel;
        cfg.gp.config.warp = self
            .eval_warp
            .warp(self.eval_warp_offset, "--eval-warp-offset")?;
        if let (Some(r), Tuning::Optimize { max_evals, .. }) =
            (self.eval_restarts, cfg.gp.config.tuning)
        {
            cfg.gp.config.tuning = Tuning::Optimize {
                max_evals,
                restarts: r,
            };
        }
        Ok(cfg)
    }
}

/// `LON,LAT` in degrees, for the option `flag`.
pub fn parse_lonlat(s: &str, flag: &str) -> Result<[f64; 2]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("{flag} {s:?}: expected LON,LAT in degrees"))?;
    match v[..] {
        [lon, lat] if lon.is_finite() && (-90.0..=90.0).contains(&lat) => Ok([lon, lat]),
        _ => bail!("{flag} {s:?}: expected LON,LAT in degrees (latitude -90 to 90)"),
    }
}
