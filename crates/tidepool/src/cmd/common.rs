//! What the subcommands share: scenario sets on disk, run files, thread pools.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use tidepool_core::CoordFrame;
use tidepool_core::gp::{GpConfig, Tuning};
use tidepool_core::io::{read_field_csv, read_samples_csv, write_field_csv, write_samples_csv};
use tidepool_core::planner::{Candidates, MeanScale, PlannerOpts};
use tidepool_core::record::{RunKind, RunRecord};
use tidepool_core::scenario::{self, CountRange, Family, Interval, ScenarioSpec, paper_specs};
use tidepool_core::{Field, Grid};
use tidepool_eval::analysis::StatsConfig;
use tidepool_eval::evaluation::{EvalConfig, Truth};

use crate::output::{ensure_dir, write_json};

/// The version written into every manifest.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// A scenario as loaded: truth plus what is known of how it was made.
#[derive(Debug, Clone)]
pub struct LoadedScenario {
    pub id: usize,
    pub family: Family,
    pub field: Field,
    pub file: String,
    pub seed: Option<u64>,
    pub spec: Option<ScenarioSpec>,
}

impl LoadedScenario {
    pub fn truth(&self) -> Truth<'_> {
        Truth {
            id: self.id,
            family: self.family,
            field: &self.field,
        }
    }
}

/// One entry of a scenario manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ManifestEntry {
    pub id: usize,
    pub family: Family,
    pub file: String,
    pub seed: Option<u64>,
    pub spec: Option<ScenarioSpec>,
}

/// `manifest.json` of a scenario folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub tool: String,
    pub version: String,
    pub master_seed: Option<u64>,
    pub grid: Grid,
    pub scenarios: Vec<ManifestEntry>,
}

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
        let paper = paper_specs();
        let of = |family: Family| {
            paper
                .iter()
                .find(|s| s.family() == family)
                .cloned()
                .into_iter()
                .cycle()
                .take(per_family)
        };
        let mut specs: Vec<ScenarioSpec> = of(Family::Gp).chain(of(Family::Mixture)).collect();
        for spec in &mut specs {
            if let ScenarioSpec::Mixture(m) = spec {
                if let Some(v) = &self.mixture_sd {
                    m.sd_m = Interval::new(v[0], v[1]);
                }
                if let Some(v) = &self.mixture_components {
                    m.components = CountRange {
                        min: v[0],
                        max: v[1],
                    };
                }
                if let Some(v) = &self.mixture_elongation {
                    m.elongation = Interval::new(v[0], v[1]);
                }
            }
            spec.validate()?;
        }
        Ok(specs)
    }
}

/// Scenarios per family in the paper (fields 1-6 GP draws, 7-12 mixtures).
pub const PAPER_PER_FAMILY: usize = 6;

/// The paper's 12 scenarios generated from `seed`, with `mix`'s mixture parameters.
pub fn generate_scenarios(seed: u64, mix: &MixtureOpts) -> Result<Vec<LoadedScenario>> {
    generate_scenario_set(seed, mix, PAPER_PER_FAMILY)
}

/// `per_family` GP fields (ids 1..=n) then `per_family` mixtures (n+1..=2n) from `seed`.
pub fn generate_scenario_set(
    seed: u64,
    mix: &MixtureOpts,
    per_family: usize,
) -> Result<Vec<LoadedScenario>> {
    let grid = Grid::paper();
    Ok(
        scenario::generate_scenarios(&mix.specs_per_family(per_family)?, seed, &grid)?
            .into_iter()
            .map(|s| LoadedScenario {
                id: s.id,
                family: s.spec.family(),
                file: format!("scenario_{:02}.csv", s.id),
                seed: Some(s.seed),
                spec: Some(s.spec),
                field: s.field,
            })
            .collect(),
    )
}

/// Writes the scenario fields in the original layout plus `manifest.json`.
pub fn write_scenarios(dir: &Path, scenarios: &[LoadedScenario], seed: Option<u64>) -> Result<()> {
    ensure_dir(dir)?;
    for s in scenarios {
        write_field_csv(&dir.join(&s.file), &s.field)?;
    }
    let manifest = Manifest {
        tool: "tidepool".into(),
        version: VERSION.into(),
        master_seed: seed,
        grid: scenarios
            .first()
            .map(|s| s.field.grid)
            .unwrap_or_else(Grid::paper),
        scenarios: scenarios
            .iter()
            .map(|s| ManifestEntry {
                id: s.id,
                family: s.family,
                file: s.file.clone(),
                seed: s.seed,
                spec: s.spec.clone(),
            })
            .collect(),
    };
    write_json(&dir.join("manifest.json"), &manifest)
}

/// Loads a scenario folder: from its `manifest.json`, or else every `*.csv` in name
/// order numbered from 1 (families by the paper's convention: 1-6 GP, 7-12 GMM).
pub fn load_scenarios(dir: &Path) -> Result<Vec<LoadedScenario>> {
    let mpath = dir.join("manifest.json");
    if mpath.exists() {
        let text =
            fs::read_to_string(&mpath).with_context(|| format!("reading {}", mpath.display()))?;
        let m: Manifest =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", mpath.display()))?;
        return m
            .scenarios
            .into_iter()
            .map(|e| {
                let field = read_field_csv(&dir.join(&e.file))?;
                Ok(LoadedScenario {
                    id: e.id,
                    family: e.family,
                    field,
                    file: e.file,
                    seed: e.seed,
                    spec: e.spec,
                })
            })
            .collect();
    }
    let mut files: Vec<(usize, PathBuf)> = Vec::new();
    for e in fs::read_dir(dir).with_context(|| format!("reading folder {}", dir.display()))? {
        let p = e?.path();
        if p.extension().is_none_or(|x| x != "csv") {
            continue;
        }
        let id = trailing_number(&p).with_context(|| {
            format!(
                "{}: no manifest.json, and the field file name carries no scenario number \
                 (name them e.g. scenario_01.csv)",
                p.display()
            )
        })?;
        if let Some((_, q)) = files.iter().find(|(k, _)| *k == id) {
            bail!(
                "{} and {} both claim scenario {id}",
                q.display(),
                p.display()
            );
        }
        files.push((id, p));
    }
    files.sort();
    if files.is_empty() {
        bail!(
            "{}: no manifest.json and no .csv field files",
            dir.display()
        );
    }
    eprintln!(
        "{}: no manifest.json; numbering fields by file name, families by the paper's \
         convention (1-6 GP, 7-12 GMM)",
        dir.display()
    );
    files
        .iter()
        .map(|(id, p)| {
            Ok(LoadedScenario {
                id: *id,
                family: if *id <= 6 {
                    Family::Gp
                } else {
                    Family::Mixture
                },
                field: read_field_csv(p)?,
                file: p
                    .file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned(),
                seed: None,
                spec: None,
            })
        })
        .collect()
}

/// The last run of digits in a file's stem (`field12.csv` -> 12).
fn trailing_number(path: &Path) -> Option<usize> {
    let stem = path.file_stem()?.to_str()?;
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    stem[start..end].parse().ok()
}

/// Scenarios from `dir` if given, else generated from `seed`.
pub fn scenarios_from(
    dir: Option<&Path>,
    seed: u64,
    mix: &MixtureOpts,
) -> Result<Vec<LoadedScenario>> {
    match dir {
        Some(d) => load_scenarios(d),
        None => generate_scenarios(seed, mix),
    }
}

/// Writes a run: samples in the original layout, waypoints CSV and the full record JSON.
pub fn write_run(dir: &Path, run: &RunRecord, grid: &Grid) -> Result<()> {
    ensure_dir(dir)?;
    let stem = format!("scenario_{:02}", run.scenario);
    write_samples_csv(&dir.join(format!("{stem}_samples.csv")), grid, &run.samples)?;
    let mut wp = String::from("step,col,row,longitude,latitude\n");
    for (i, c) in run.waypoints.iter().enumerate() {
        let [lon, lat] = grid.lonlat(*c);
        wp += &format!("{},{},{},{lon:.10},{lat:.10}\n", i + 1, c.col, c.row);
    }
    crate::output::write_text(&dir.join(format!("{stem}_waypoints.csv")), &wp)?;
    write_json(&dir.join(format!("{stem}_run.json")), run)
}

/// The scenario number in a file name such as `scenario_07_samples.csv`.
fn scenario_number(path: &Path) -> Option<usize> {
    let name = path.file_name()?.to_str()?;
    let rest = name.strip_prefix("scenario_")?;
    rest.split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

/// Reads runs from paths: `*_run.json` records, `scenario_NN*_samples.csv` sample files
/// (who = the folder's name, kind = `samples_kind`), or folders searched recursively for
/// either. A sample file whose `_run.json` twin exists is read from the twin; the same
/// file named twice is read once. Every run is checked against its scenario's grid.
pub fn load_runs(
    paths: &[PathBuf],
    scenarios: &[LoadedScenario],
    samples_kind: RunKind,
) -> Result<Vec<RunRecord>> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            collect_run_files(p, &mut files)?;
        } else if p.exists() {
            files.push(twin_or_self(p));
        } else {
            bail!("{}: no such file or folder", p.display());
        }
    }
    let mut canon: Vec<(PathBuf, PathBuf)> = files
        .into_iter()
        .map(|f| {
            Ok((
                fs::canonicalize(&f).with_context(|| format!("{}", f.display()))?,
                f,
            ))
        })
        .collect::<Result<_>>()?;
    canon.sort();
    canon.dedup_by(|a, b| a.0 == b.0);
    let mut runs = Vec::new();
    for (_, f) in canon {
        let name = f
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let run = if name.ends_with("_run.json") {
            let text =
                fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
            let run: RunRecord =
                serde_json::from_str(&text).with_context(|| format!("parsing {}", f.display()))?;
            let sc = scenario_of(scenarios, run.scenario, &f)?;
            if let Some(msg) = tidepool_core::io::samples_problem(&sc.field.grid, &run.samples) {
                bail!("{}: {msg}", f.display());
            }
            run
        } else {
            let id = scenario_number(&f).with_context(|| {
                format!(
                    "{}: cannot tell the scenario: name sample files scenario_NN_samples.csv",
                    f.display()
                )
            })?;
            let sc = scenario_of(scenarios, id, &f)?;
            let samples = read_samples_csv(&f, &sc.field.grid)?;
            let who = f
                .parent()
                .and_then(|p| p.file_name())
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "samples".into());
            RunRecord {
                scenario: id,
                who,
                kind: samples_kind,
                seed: 0,
                start: samples
                    .first()
                    .map(|s| s.cell)
                    .unwrap_or_else(|| sc.field.grid.top_left()),
                waypoints: Vec::new(),
                samples,
                steps: Vec::new(),
            }
        };
        let dups = tidepool_core::io::duplicate_cells(&run.samples);
        if !dups.is_empty() {
            eprintln!(
                "warning: {}: {} cells sampled more than once (V4 averages them; the GP keeps all)",
                f.display(),
                dups.len()
            );
        }
        runs.push(run);
    }
    if runs.is_empty() {
        bail!("no runs found (looked for *_run.json and scenario_NN_samples.csv)");
    }
    Ok(runs)
}

fn scenario_of<'a>(
    scenarios: &'a [LoadedScenario],
    id: usize,
    file: &Path,
) -> Result<&'a LoadedScenario> {
    scenarios
        .iter()
        .find(|s| s.id == id)
        .with_context(|| format!("{}: scenario {id} is not among the fields", file.display()))
}

/// The `_run.json` twin of a `_samples.csv` file when it exists (it says who and what
/// kind made the run), else the file itself.
fn twin_or_self(p: &Path) -> PathBuf {
    let name = p.file_name().unwrap_or_default().to_string_lossy();
    match name.strip_suffix("_samples.csv") {
        Some(stem) if p.with_file_name(format!("{stem}_run.json")).exists() => {
            p.with_file_name(format!("{stem}_run.json"))
        }
        _ => p.to_path_buf(),
    }
}

/// Run files below a folder; a `_samples.csv` whose `_run.json` twin is there is skipped.
fn collect_run_files(p: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    if p.is_dir() {
        for e in fs::read_dir(p).with_context(|| format!("reading folder {}", p.display()))? {
            collect_run_files(&e?.path(), out)?;
        }
    } else if p.exists() {
        let name = p.file_name().unwrap_or_default().to_string_lossy();
        // A run folder holds both forms of a run: take the JSON record, skip its CSV twin.
        let twin = name
            .strip_suffix("_samples.csv")
            .map(|stem| p.with_file_name(format!("{stem}_run.json")));
        if name.ends_with("_run.json")
            || (name.ends_with("_samples.csv") && !twin.is_some_and(|t| t.exists()))
        {
            out.push(p.to_path_buf());
        }
    } else {
        bail!("{}: no such file or folder", p.display());
    }
    Ok(())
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
    #[arg(long, default_value = "sign-safe")]
    pub mean_scale: String,
    /// Planner GP with GPML's covNoise semantics: noise also at query points that
    /// coincide with samples (the paper's planner); default: scikit-learn's latent posterior.
    #[arg(long)]
    pub coincident_noise: bool,
    /// Cells a GP planner may choose: all (any cell but the current one, as the paper's
    /// planner) or unrevealed (every waypoint reveals something new).
    #[arg(long, default_value = "all")]
    pub candidates: String,
}

impl PlannerArgs {
    /// The library's planner settings, validated.
    pub fn opts(&self) -> Result<PlannerOpts> {
        if !self.alpha.is_finite() {
            bail!("--alpha must be a finite number, got {}", self.alpha);
        }
        let mean_scale = match self.mean_scale.as_str() {
            "sign-safe" => MeanScale::SignSafe,
            "paper" => MeanScale::PaperMax,
            other => bail!("--mean-scale: expected sign-safe or paper, got {other:?}"),
        };
        let candidates = match self.candidates.as_str() {
            "unrevealed" => Candidates::Unrevealed,
            "all" => Candidates::All,
            other => bail!("--candidates: expected unrevealed or all, got {other:?}"),
        };
        let mut gp = GpConfig::planner();
        gp.coincident_noise = self.coincident_noise;
        Ok(PlannerOpts {
            alpha: self.alpha,
            mean_scale,
            gp,
            candidates,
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
    #[arg(long, default_value = "deg,m", value_delimiter = ',')]
    pub coords: Vec<CoordFrame>,
    /// Extra deterministic starts of every evaluation-GP fit, to guard against a poor
    /// local optimum (default: the evaluation GP's own setting).
    #[arg(long)]
    pub eval_restarts: Option<usize>,
    /// Skip the GP refits after 20, 40, ..., 190 samples.
    #[arg(long)]
    pub no_over_time: bool,
    /// The reconstruction GP: evaluation (the paper's: SE with starting values ell 55 m,
    /// sf2 e^3, sn2 e^-2) or planner (the planner's starting values, ell 55 m, sf2 e,
    /// sn2 e^2 + e^-2).
    #[arg(long, default_value = "evaluation")]
    pub eval_gp: String,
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
        cfg.gp.config = match self.eval_gp.as_str() {
            "evaluation" => GpConfig::evaluation(),
            "planner" => GpConfig::planner(),
            other => bail!("--eval-gp: expected evaluation or planner, got {other:?}"),
        };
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
