//! The sweep plan (`sweep.toml`): what is swept, checked before anything runs, every error
//! naming the key and its line.

use serde::{Deserialize, Serialize};
use tidepool_core::error::FileError;
use tidepool_core::gp::{Kernel, Warp};
use tidepool_core::path::MissionConfig;
use tidepool_core::planner::{Candidates, MeanScale, PlannerOption, PlannerOpts, Robot};
use tidepool_core::scenario::Family;
use tidepool_core::scenario::{
    CountRange, GpDrawSpec, Interval, MixtureSpec, PAPER_LOG_ELL_DEG, PAPER_NOISE_FRAC,
    ScenarioSpec,
};
use tidepool_core::{CoordFrame, Grid};
use toml::Spanned;

use crate::evaluation::EvalConfig;

/// A plan as written: every list of the grid is one axis of the sweep.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    seeds: Option<Spanned<Vec<u64>>>,
    scenarios: Spanned<usize>,
    families: Option<Spanned<Vec<Spanned<String>>>>,
    planners: Spanned<Vec<Spanned<String>>>,
    #[serde(default)]
    planner: PlannerSection,
    #[serde(default)]
    variant: Vec<VariantFile>,
    #[serde(default)]
    mission: MissionSection,
    #[serde(default)]
    evaluation: EvaluationSection,
    #[serde(default)]
    grid: GridSection,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlannerSection {
    alpha: Option<Spanned<f64>>,
    beta: Option<Spanned<f64>>,
    depth: Option<Spanned<usize>>,
    beam: Option<Spanned<usize>>,
    refit_every: Option<Spanned<usize>>,
    segment_cap: Option<Spanned<usize>>,
    exec_timeout: Option<Spanned<f64>>,
    candidates: Option<Candidates>,
    mean_scale: Option<MeanScale>,
    warp_offset: Option<Spanned<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct VariantFile {
    name: Spanned<String>,
    planner: Spanned<String>,
    #[serde(default)]
    options: PlannerSection,
}

/// A planner under a name of its own with options of its own (`[[variant]]`), e.g.
/// `lookahead` with depth 3 as `lookahead_d3`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// The name in `planners`, tables and figures.
    pub name: String,
    /// The robot it runs.
    pub planner: Robot,
    /// Its options.
    pub options: PlannerOpts,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MissionSection {
    budget: Option<Spanned<usize>>,
    max_waypoints: Option<Spanned<usize>>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct EvaluationSection {
    coords: Option<Spanned<Vec<CoordFrame>>>,
    kernel: Option<Kernel>,
    over_time: Option<bool>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridSection {
    mixture_sd: Option<Spanned<Vec<[f64; 2]>>>,
    mixture_components: Option<Spanned<Vec<[usize; 2]>>>,
    elongation: Option<Spanned<Vec<[f64; 2]>>>,
    noise: Option<Spanned<Vec<f64>>>,
    gp_log_ell_deg: Option<Spanned<Vec<f64>>>,
    kernel: Option<Spanned<Vec<Kernel>>>,
    warp: Option<Spanned<Vec<String>>>,
    eval_kernel: Option<Spanned<Vec<Kernel>>>,
    size: Option<Spanned<Vec<[usize; 2]>>>,
}

/// One point of the sweep's grid: the generator settings and the planners' model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    /// Position in the sweep (0-based), in the order of the grid's product.
    pub index: usize,
    /// Blob size range of the mixtures (geometric-mean sd, metres).
    pub mixture_sd: [f64; 2],
    /// Number of blobs per mixture.
    pub mixture_components: [usize; 2],
    /// Blob elongation range.
    pub elongation: [f64; 2],
    /// Per-cell noise half-width as a fraction of the field's maximum (both families).
    pub noise: f64,
    /// ln of the GP draws' length scale in degrees (paper: -7.81).
    pub gp_log_ell_deg: f64,
    /// The planners' GP kernel.
    pub kernel: Kernel,
    /// The planners' GP warp.
    pub warp: Warp,
    /// The reconstruction GP's kernel.
    pub eval_kernel: Kernel,
    /// Columns and rows of the fields: the paper's 10 m cells from its south-west corner
    /// (sweeps written before this axis were all the paper's 41 x 21).
    #[serde(default = "paper_size")]
    pub size: [usize; 2],
}

fn paper_size() -> [usize; 2] {
    let g = Grid::paper();
    [g.cols(), g.rows()]
}

impl Setting {
    /// The grid of the setting's fields.
    pub fn grid(&self) -> tidepool_core::Result<Grid> {
        Grid::paper().with_size(self.size[0], self.size[1])
    }

    /// A short label for tables and folders, e.g. `s000`.
    pub fn label(&self) -> String {
        format!("s{:03}", self.index)
    }

    /// What the setting changes, readable (`sd 8-30 m, 3-8 blobs, ...`).
    pub fn describe(&self) -> String {
        format!(
            "sd {}-{} m, {}-{} blobs, elongation {}-{}, noise {}, gp ln ell {}, kernel {}, warp {}, reconstruction kernel {}, {} x {} cells",
            self.mixture_sd[0],
            self.mixture_sd[1],
            self.mixture_components[0],
            self.mixture_components[1],
            self.elongation[0],
            self.elongation[1],
            self.noise,
            self.gp_log_ell_deg,
            self.kernel.name(),
            self.warp.name(),
            self.eval_kernel.name(),
            self.size[0],
            self.size[1],
        )
    }

    /// The generator's spec of a field of `family` under this setting; `None` for fields
    /// that are not generated (a plan's families are only `gp` and `mixture`).
    pub fn spec(&self, family: Family) -> Option<ScenarioSpec> {
        Some(match family {
            Family::Gp => ScenarioSpec::GpDraw(GpDrawSpec {
                log_ell_deg: self.gp_log_ell_deg,
                noise_frac: self.noise,
                ..GpDrawSpec::default()
            }),
            Family::Mixture => ScenarioSpec::Mixture(MixtureSpec {
                sd_m: Interval::new(self.mixture_sd[0], self.mixture_sd[1]),
                components: CountRange {
                    min: self.mixture_components[0],
                    max: self.mixture_components[1],
                },
                elongation: Interval::new(self.elongation[0], self.elongation[1]),
                noise_frac: self.noise,
                ..MixtureSpec::default()
            }),
            Family::Field => return None,
        })
    }
}

/// A checked plan: the settings of the grid, and what every unit runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Master seeds (each a repetition of every unit).
    pub seeds: Vec<u64>,
    /// Fresh scenarios per family and setting.
    pub scenarios: usize,
    /// The families swept, in order (GP fields are ids 1..=N, mixtures N+1..=2N).
    pub families: Vec<Family>,
    /// Planner names (or `lattice`).
    pub planners: Vec<String>,
    /// Options of the named planners (the GP's kernel and warp come from each setting).
    pub planner: PlannerOpts,
    /// Planners under names of their own, with their own options.
    #[serde(default)]
    pub variants: Vec<Variant>,
    /// Budget and waypoint limit.
    pub mission: MissionConfig,
    /// How every run is scored.
    pub evaluation: EvalConfig,
    /// The grid's settings, in order.
    pub settings: Vec<Setting>,
}

type ErrAt<'a> = dyn Fn(std::ops::Range<usize>, &str, &str) -> FileError + 'a;

/// Applies a planner-options table (`[planner]` or a `[[variant]]`) to `opts`; returns
/// the warp offset it sets (1 by default).
fn apply_options(
    p: &PlannerSection,
    table: &str,
    opts: &mut PlannerOpts,
    err: &ErrAt<'_>,
) -> Result<f64, FileError> {
    if let Some(a) = &p.alpha {
        opts.alpha = *a.get_ref();
    }
    if let Some(c) = p.candidates {
        opts.candidates = c;
    }
    if let Some(m) = p.mean_scale {
        opts.mean_scale = m;
    }
    if let Some(b) = &p.beta {
        opts.beta = *b.get_ref();
    }
    if let Some(d) = &p.depth {
        opts.depth = *d.get_ref();
    }
    if let Some(b) = &p.beam {
        opts.beam = *b.get_ref();
    }
    if let Some(k) = &p.refit_every {
        opts.refit_every = *k.get_ref();
    }
    if let Some(k) = &p.segment_cap {
        opts.segment_cap = Some(*k.get_ref());
    }
    if let Some(s) = &p.exec_timeout {
        opts.exec_timeout = *s.get_ref();
    }
    if let Err(e) = opts.check() {
        // Only a value this table sets can break a rule (the rest were checked where set).
        let span = match e.option {
            PlannerOption::Alpha => p.alpha.as_ref().map(Spanned::span),
            PlannerOption::Beta => p.beta.as_ref().map(Spanned::span),
            PlannerOption::Depth => p.depth.as_ref().map(Spanned::span),
            PlannerOption::Beam => p.beam.as_ref().map(Spanned::span),
            PlannerOption::RefitEvery => p.refit_every.as_ref().map(Spanned::span),
            PlannerOption::SegmentCap => p.segment_cap.as_ref().map(Spanned::span),
            PlannerOption::ExecTimeout => p.exec_timeout.as_ref().map(Spanned::span),
        };
        return Err(err(
            span.unwrap_or_default(),
            &format!("{table}.{}", e.option.key()),
            e.rule,
        ));
    }
    match &p.warp_offset {
        Some(o) if !(o.get_ref().is_finite() && *o.get_ref() > 0.0) => Err(err(
            o.span(),
            &format!("{table}.warp_offset"),
            "must be a finite number > 0",
        )),
        Some(o) => Ok(*o.get_ref()),
        None => Ok(1.0),
    }
}

/// Parses and checks a plan; `file` names it in errors, which carry the line and key.
pub fn parse_plan(file: &str, text: &str) -> Result<Plan, FileError> {
    let raw: PlanFile = toml::from_str(text)
        .map_err(|e| FileError::syntax(file, text, e.span().map(|s| s.start), e.message()))?;
    let err = |span: std::ops::Range<usize>, key: &str, msg: &str| {
        FileError::at(file, text, span.start, key, msg)
    };
    let nonempty = |span: std::ops::Range<usize>, key: &str, len: usize| {
        if len == 0 {
            Err(err(span, key, "must not be empty"))
        } else {
            Ok(())
        }
    };
    let seeds = match raw.seeds {
        Some(s) => {
            nonempty(s.span(), "seeds", s.get_ref().len())?;
            s.into_inner()
        }
        None => vec![1],
    };
    if *raw.scenarios.get_ref() == 0 {
        return Err(err(raw.scenarios.span(), "scenarios", "must be at least 1"));
    }
    let families = match raw.families {
        None => vec![Family::Gp, Family::Mixture],
        Some(f) => {
            nonempty(f.span(), "families", f.get_ref().len())?;
            let mut out = Vec::new();
            for name in f.into_inner() {
                let fam = match name.get_ref().as_str() {
                    "gp" => Family::Gp,
                    "mixture" => Family::Mixture,
                    other => {
                        return Err(err(
                            name.span(),
                            "families",
                            &format!("unknown family {other:?} (gp, mixture)"),
                        ));
                    }
                };
                if out.contains(&fam) {
                    return Err(err(name.span(), "families", "named twice"));
                }
                out.push(fam);
            }
            out
        }
    };
    let mut planner = PlannerOpts::default();
    let warp_offset = apply_options(&raw.planner, "planner", &mut planner, &err)?;
    // Named variants: a planner with options of its own, under its own name.
    let mut variants: Vec<Variant> = Vec::new();
    for v in raw.variant {
        let key = "variant.name";
        let name = v.name.get_ref().clone();
        let taken = name.parse::<Robot>().is_ok() || variants.iter().any(|w| w.name == name);
        if taken || name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(err(
                v.name.span(),
                key,
                &format!("{name:?} must be a new name of letters, digits and _"),
            ));
        }
        let mut opts = planner.clone();
        apply_options(&v.options, "variant", &mut opts, &err)?;
        let robot: Robot =
            v.planner
                .get_ref()
                .parse()
                .map_err(|e: tidepool_core::planner::UnknownPlanner| {
                    err(v.planner.span(), "variant.planner", &e.to_string())
                })?;
        variants.push(Variant {
            name,
            planner: robot,
            options: opts,
        });
    }
    let planners_span = raw.planners.span();
    nonempty(
        planners_span.clone(),
        "planners",
        raw.planners.get_ref().len(),
    )?;
    let mut planners = Vec::new();
    for name in raw.planners.into_inner() {
        if !variants.iter().any(|v| &v.name == name.get_ref()) {
            name.get_ref()
                .parse::<Robot>()
                .map_err(|e| err(name.span(), "planners", &e.to_string()))?;
        }
        if planners.contains(name.get_ref()) {
            return Err(err(
                name.span(),
                "planners",
                &format!("{:?} named twice", name.get_ref()),
            ));
        }
        planners.push(name.into_inner());
    }
    let mut mission = MissionConfig::default();
    if let Some(b) = &raw.mission.budget {
        if *b.get_ref() == 0 {
            return Err(err(b.span(), "mission.budget", "must be at least 1"));
        }
        mission.budget = *b.get_ref();
    }
    if let Some(w) = &raw.mission.max_waypoints {
        if *w.get_ref() == 0 {
            return Err(err(w.span(), "mission.max_waypoints", "must be at least 1"));
        }
        mission.max_waypoints = *w.get_ref();
    }
    let mut evaluation = EvalConfig {
        over_time: false,
        ..EvalConfig::default()
    };
    if let Some(c) = &raw.evaluation.coords {
        let mut seen = Vec::new();
        for f in c.get_ref() {
            if seen.contains(f) {
                return Err(err(c.span(), "evaluation.coords", "a frame is named twice"));
            }
            seen.push(*f);
        }
        evaluation.v4_coords = seen;
    }
    if let Some(k) = raw.evaluation.kernel {
        evaluation.gp.config.kernel = k;
    }
    if let Some(o) = raw.evaluation.over_time {
        evaluation.over_time = o;
    }
    let g = raw.grid;
    fn axis<T>(
        v: Option<Spanned<Vec<T>>>,
        key: &str,
        default: T,
        err: &ErrAt<'_>,
    ) -> Result<Vec<T>, FileError> {
        match v {
            None => Ok(vec![default]),
            Some(s) if s.get_ref().is_empty() => Err(err(s.span(), key, "must not be empty")),
            Some(s) => Ok(s.into_inner()),
        }
    }
    let range_ok = |v: &Spanned<Vec<[f64; 2]>>, key: &str, low: f64| -> Result<(), FileError> {
        for r in v.get_ref() {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] >= low && r[0] <= r[1]) {
                return Err(err(
                    v.span(),
                    key,
                    &format!("{r:?} is not a range [min, max] with {low} <= min <= max"),
                ));
            }
        }
        Ok(())
    };
    let def = MixtureSpec::default();
    if let Some(v) = &g.mixture_sd {
        range_ok(v, "grid.mixture_sd", f64::MIN_POSITIVE)?;
    }
    if let Some(v) = &g.elongation {
        range_ok(v, "grid.elongation", 1.0)?;
    }
    if let Some(v) = &g.mixture_components {
        for r in v.get_ref() {
            if !(r[0] >= 1 && r[0] <= r[1] && r[1] <= tidepool_core::scenario::MAX_COMPONENTS) {
                return Err(err(
                    v.span(),
                    "grid.mixture_components",
                    &format!(
                        "{r:?} is not a range [min, max] with 1 <= min <= max <= {}",
                        tidepool_core::scenario::MAX_COMPONENTS
                    ),
                ));
            }
        }
    }
    if let Some(v) = &g.noise
        && let Some(bad) = v
            .get_ref()
            .iter()
            .find(|n| !(n.is_finite() && **n >= 0.0 && **n < 1.0))
    {
        return Err(err(
            v.span(),
            "grid.noise",
            &format!("{bad} is not in [0, 1)"),
        ));
    }
    if let Some(v) = &g.gp_log_ell_deg
        && let Some(bad) = v.get_ref().iter().find(|n| !n.is_finite())
    {
        return Err(err(
            v.span(),
            "grid.gp_log_ell_deg",
            &format!("{bad} is not finite"),
        ));
    }
    let warps: Vec<Warp> = match &g.warp {
        None => vec![Warp::None],
        Some(w) => {
            nonempty(w.span(), "grid.warp", w.get_ref().len())?;
            w.get_ref()
                .iter()
                .map(|name| match name.as_str() {
                    "none" => Ok(Warp::None),
                    "log" => Ok(Warp::Log {
                        offset: warp_offset,
                    }),
                    other => Err(err(
                        w.span(),
                        "grid.warp",
                        &format!("unknown warp {other:?} (none, log)"),
                    )),
                })
                .collect::<Result<_, _>>()?
        }
    };
    let sds = axis(
        g.mixture_sd,
        "grid.mixture_sd",
        [def.sd_m.min, def.sd_m.max],
        &err,
    )?;
    let comps = axis(
        g.mixture_components,
        "grid.mixture_components",
        [def.components.min, def.components.max],
        &err,
    )?;
    let elong = axis(
        g.elongation,
        "grid.elongation",
        [def.elongation.min, def.elongation.max],
        &err,
    )?;
    let noise = axis(g.noise, "grid.noise", PAPER_NOISE_FRAC, &err)?;
    let ells = axis(
        g.gp_log_ell_deg,
        "grid.gp_log_ell_deg",
        PAPER_LOG_ELL_DEG,
        &err,
    )?;
    let kernels = axis(g.kernel, "grid.kernel", Kernel::Se, &err)?;
    let eval_kernels = axis(
        g.eval_kernel,
        "grid.eval_kernel",
        evaluation.gp.config.kernel,
        &err,
    )?;
    let size_span = g.size.as_ref().map_or(0..0, |v| v.span());
    let sizes = axis(g.size, "grid.size", paper_size(), &err)?;
    if let Some(bad) = sizes.iter().find(|[c, r]| *c < 2 || *r < 2) {
        let span = size_span;
        return Err(err(
            span,
            "grid.size",
            &format!("{} x {}: at least 2 x 2 cells", bad[0], bad[1]),
        ));
    }
    // The product of the axes, the first one outermost: each axis multiplies the list.
    fn times<T: Copy>(v: Vec<Setting>, axis: &[T], set: fn(&mut Setting, T)) -> Vec<Setting> {
        v.into_iter()
            .flat_map(|s| {
                axis.iter().map(move |&a| {
                    let mut t = s.clone();
                    set(&mut t, a);
                    t
                })
            })
            .collect()
    }
    let base = Setting {
        index: 0,
        mixture_sd: sds[0],
        mixture_components: comps[0],
        elongation: elong[0],
        noise: noise[0],
        gp_log_ell_deg: ells[0],
        kernel: kernels[0],
        warp: warps[0],
        eval_kernel: eval_kernels[0],
        size: sizes[0],
    };
    let mut settings = times(vec![base], &sds, |s, v| s.mixture_sd = v);
    settings = times(settings, &comps, |s, v| s.mixture_components = v);
    settings = times(settings, &elong, |s, v| s.elongation = v);
    settings = times(settings, &noise, |s, v| s.noise = v);
    settings = times(settings, &ells, |s, v| s.gp_log_ell_deg = v);
    settings = times(settings, &kernels, |s, v| s.kernel = v);
    settings = times(settings, &warps, |s, v| s.warp = v);
    settings = times(settings, &eval_kernels, |s, v| s.eval_kernel = v);
    settings = times(settings, &sizes, |s, v| s.size = v);
    for (i, s) in settings.iter_mut().enumerate() {
        s.index = i;
    }
    for s in &settings {
        s.grid()
            .map_err(|e| FileError::key(file, "grid.size", format!("{}: {e}", s.describe())))?;
        for spec in families.iter().filter_map(|f| s.spec(*f)) {
            spec.validate()
                .map_err(|e| FileError::key(file, "grid", format!("{}: {e}", s.describe())))?;
        }
    }
    Ok(Plan {
        seeds,
        scenarios: *raw.scenarios.get_ref(),
        families,
        planners,
        planner,
        variants,
        mission,
        evaluation,
        settings,
    })
}

/// The commented example plan `tidepool sweep init` writes.
pub const EXAMPLE_PLAN: &str = r#"# A Tidepool sweep: every setting of [grid] (the product of its lists) x every planner
# x `scenarios` fresh fields per family x every seed. Each of these units is one mission
# and its scores, written to DIR/units/ on its own, so a killed sweep resumes where it was.

# Master seeds: each one repeats every unit on other random streams.
seeds = [1]
# Fresh fields per family and setting (GP fields 1..=N, mixtures N+1..=2N).
scenarios = 4
# Field families: "gp" (draws from the paper's GP) and "mixture" (Gaussian blobs).
families = ["gp", "mixture"]
# Planners (tidepool reproduce --help lists them); "lattice" is the unreachable floor;
# "exec:CMD" runs the command CMD as a planner (docs/guide/own-planner.md): a plan that names
# one runs that command as you, so read a plan from someone else before you run it.
planners = ["entropy", "random", "mi"]

[planner]
# Options of the named planners, as on the command line (all optional).
# alpha = 0.25        # entropy_mean's mean weight
# beta = 2.0          # ucb's sd weight
# depth = 2           # lookahead's plan length
# beam = 5            # lookahead's beam
# refit_every = 1     # waypoints between GP hyperparameter optimisations (1: the paper's)
# segment_cap = 4     # variance_rate/lookahead: segments of at most 4 paces (approximate)
# exec_timeout = 10.0 # seconds an "exec:CMD" planner may take per answer
# warp_offset = 1.0   # c of the log warp, when grid.warp has "log"

# A planner under a name of its own with options of its own; list the name in `planners`.
# [[variant]]
# name = "lookahead_d3"
# planner = "lookahead"
# options = { depth = 3 }   # keys as in [planner]; the rest from [planner]

[mission]
# budget = 190        # cells revealed per mission
# max_waypoints = 40

[evaluation]
# coords = ["deg", "m"]   # V4 frames; the GP model is always scored
# kernel = "se"           # reconstruction GP: se, matern32, matern52
# over_time = false       # also refit after 20, 40, ... samples (slower)

[grid]
# Each key is a list; leave a key out to keep the study's default.
mixture_sd = [[8.0, 30.0], [20.0, 80.0]]   # blob size ranges, metres
# mixture_components = [[3, 8]]            # blobs per mixture
# elongation = [[1.0, 3.0]]                # major / minor sd
# noise = [0.05]                           # noise half-width / field maximum
# gp_log_ell_deg = [-7.81]                 # ln length scale of the GP fields, degrees
# kernel = ["se"]                          # planners' GP kernel: se, matern32, matern52
# warp = ["none"]                          # planners' GP warp: none, log
# eval_kernel = ["se"]                     # reconstruction GP kernel (default: [evaluation] kernel)
# size = [[41, 21]]                        # columns x rows of 10 m cells (the paper's: 41 x 21)
"#;

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses `text` as `file`: it must be refused at `line`, naming `key` (`None`: a TOML
    /// error, whose message names it), with `what` in the message.
    fn assert_refused(file: &str, text: &str, line: usize, key: Option<&str>, what: &str) {
        let e = parse_plan(file, text).unwrap_err();
        assert_eq!(
            (e.file.as_str(), e.line, e.key.as_deref()),
            (file, Some(line), key),
            "{text:?}: {e}"
        );
        assert!(e.message.contains(what), "{text:?}: {e}");
    }

    #[test]
    fn the_example_plan_parses_into_two_settings() {
        let p = parse_plan("sweep.toml", EXAMPLE_PLAN).unwrap();
        assert_eq!(p.settings.len(), 2);
        assert_eq!(p.settings[1].mixture_sd, [20.0, 80.0]);
        assert_eq!(p.planners, ["entropy", "random", "mi"]);
        assert_eq!(p.seeds, [1]);
        assert!(!p.evaluation.over_time);
    }

    #[test]
    fn the_grid_is_the_product_of_its_lists_in_order() {
        let text = "scenarios = 1\nplanners = [\"random\"]\n[grid]\nnoise = [0.0, 0.05]\n\
                    kernel = [\"se\", \"matern52\"]\neval_kernel = [\"se\", \"matern32\"]\n";
        let p = parse_plan("p", text).unwrap();
        assert_eq!(p.settings.len(), 8);
        let last = &p.settings[7];
        assert_eq!(
            (last.index, last.noise, last.kernel, last.eval_kernel),
            (7, 0.05, Kernel::Matern52, Kernel::Matern32)
        );
        assert_eq!(p.settings[1].eval_kernel, Kernel::Matern32);
        assert_eq!(p.settings[1].kernel, Kernel::Se);
    }

    #[test]
    fn a_variant_is_a_planner_with_its_own_options_under_its_own_name() {
        let text = "scenarios = 1\nplanners = [\"lookahead\", \"lookahead_d3\"]\n\
                    [planner]\nbeam = 4\n[[variant]]\nname = \"lookahead_d3\"\n\
                    planner = \"lookahead\"\noptions = { depth = 3 }\n";
        let p = parse_plan("p", text).unwrap();
        assert_eq!(p.variants.len(), 1);
        let v = &p.variants[0];
        assert_eq!(
            (v.planner.name(), v.options.depth, v.options.beam),
            ("lookahead", 3, 4)
        );
        assert_eq!((p.planner.depth, p.planner.beam), (2, 4));
        for (bad, line, key, what) in [
            (
                "name = \"mi\"\nplanner = \"lookahead\"\n",
                4,
                Some("variant.name"),
                "new name",
            ),
            (
                "name = \"x\"\nplanner = \"nope\"\n",
                5,
                Some("variant.planner"),
                "nope",
            ),
            (
                "name = \"x\"\nplanner = \"mi\"\noptions = { depth = 0 }\n",
                6,
                Some("variant.depth"),
                "at least 1",
            ),
            (
                "name = \"x\"\nplanner = \"mi\"\noptions = { colour = 1 }\n",
                6,
                None,
                "colour",
            ),
        ] {
            let text = format!("scenarios = 1\nplanners = [\"mi\"]\n[[variant]]\n{bad}");
            assert_refused("p", &text, line, key, what);
        }
    }

    #[test]
    fn a_bad_plan_is_refused_with_its_key_and_line() {
        let cases = [
            (
                "scenarios = 2\nplanners = [\"entropy\"]\ncolour = 3\n",
                3,
                None,
                "colour",
            ),
            (
                "scenarios = 2\nplanners = [\"entropy\",\n  \"nope\"]\n",
                3,
                Some("planners"),
                "nope",
            ),
            (
                "scenarios = 0\nplanners = [\"entropy\"]\n",
                1,
                Some("scenarios"),
                "at least 1",
            ),
            (
                "scenarios = 2\nplanners = []\n",
                2,
                Some("planners"),
                "empty",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\n[grid]\nmixture_sd = []\n",
                4,
                Some("grid.mixture_sd"),
                "empty",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\n[grid]\n\nmixture_sd = [[30.0, 8.0]]\n",
                5,
                Some("grid.mixture_sd"),
                "range",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\n[planner]\ndepth = 0\n",
                4,
                Some("planner.depth"),
                "at least 1",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\n[planner]\n\nsegment_cap = 0\n",
                5,
                Some("planner.segment_cap"),
                "at least 1",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\n[planner]\nrefit_every = 0\n",
                4,
                Some("planner.refit_every"),
                "at least 1",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\n[planner]\nalpha = nan\n",
                4,
                Some("planner.alpha"),
                "finite",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\n[planner]\n\nbeta = -1.0\n",
                5,
                Some("planner.beta"),
                ">= 0",
            ),
            (
                "scenarios = 2\nplanners = [\"random\"]\nfamilies = [\"gp\", \"sea\"]\n",
                3,
                Some("families"),
                "sea",
            ),
        ];
        for (text, line, key, what) in cases {
            assert_refused("sweep.toml", text, line, key, what);
        }
    }

    #[test]
    fn a_plan_error_reads_file_line_key_message() {
        let e = parse_plan("sweep.toml", "scenarios = 0\nplanners = [\"entropy\"]\n").unwrap_err();
        assert_eq!(e.to_string(), "sweep.toml:1: scenarios: must be at least 1");
        let e = parse_plan(
            "sweep.toml",
            "scenarios = 2\nplanners = [\"entropy\"]\ncolour = 3\n",
        )
        .unwrap_err();
        assert_eq!(e.to_string(), format!("sweep.toml:3: {}", e.message));
        // A setting the generator refuses has no one line: the key is the grid.
        let text = "scenarios = 1\nplanners = [\"random\"]\nfamilies = [\"gp\"]\n[grid]\n\
                    gp_log_ell_deg = [20.0]\n";
        let e = parse_plan("sweep.toml", text).unwrap_err();
        assert_eq!((e.line, e.key.as_deref()), (None, Some("grid")));
        assert!(e.message.contains("gp.log_ell_deg"), "{e}");
        assert_eq!(e.to_string(), format!("sweep.toml: grid: {}", e.message));
    }
}
