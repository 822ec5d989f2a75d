//! What a scenario is (a serialisable spec plus a seed) and the paper's twelve.

use serde::{Deserialize, Serialize};

use super::gp_draw::{GpDrawSpec, GpSampler};
use super::mixture::{CountRange, Interval, MixtureSpec};
use super::post::{add_uniform_noise, scale_to_range};
use crate::rng::{Rng, derive_seed, stream};
use crate::{Error, Field, Grid, Result};

/// How a ground-truth field is made; serialised with a `kind` tag (`gp_draw`, `mixture`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScenarioSpec {
    /// A draw from the paper's SE-kernel GP (fields 1-6).
    GpDraw(GpDrawSpec),
    /// A random Gaussian mixture (fields 7-12).
    Mixture(MixtureSpec),
}

/// What kind of field a scenario is: the paper's two generated families (it reports them
/// apart), or a field of one's own (an imported raster, a survey), reported as itself and
/// never by the paper's "1-6 GP, 7-12 GMM" numbering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// GP draws.
    Gp,
    /// Gaussian mixtures.
    Mixture,
    /// A field that was not generated (imported from a raster or a file of one's own).
    Field,
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Family::Gp => "GP",
            Family::Mixture => "GMM",
            Family::Field => "field",
        })
    }
}

/// Diagnostics of one generation, kept next to the field so a run can be audited.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct GenerationInfo {
    /// Jitter added to the kernel diagonal for a GP draw (absolute); `None` for mixtures.
    pub jitter: Option<f64>,
}

impl ScenarioSpec {
    /// The family the spec belongs to.
    pub fn family(&self) -> Family {
        match self {
            ScenarioSpec::GpDraw(_) => Family::Gp,
            ScenarioSpec::Mixture(_) => Family::Mixture,
        }
    }

    /// Checks the parameters; errors name the field (e.g. `mixture.sd_m`).
    pub fn validate(&self) -> Result<()> {
        match self {
            ScenarioSpec::GpDraw(s) => s.validate(),
            ScenarioSpec::Mixture(s) => s.validate(),
        }
    }

    /// A ground-truth field on `grid`: raw draw, then noise, then scaled to 0..20.
    pub fn generate(&self, grid: &Grid, rng: &mut Rng) -> Result<Field> {
        self.generate_with_info(grid, rng).map(|(f, _)| f)
    }

    /// As [`ScenarioSpec::generate`], also returning the diagnostics (the jitter used).
    pub fn generate_with_info(
        &self,
        grid: &Grid,
        rng: &mut Rng,
    ) -> Result<(Field, GenerationInfo)> {
        match self {
            ScenarioSpec::GpDraw(s) => {
                let sampler = s.sampler(grid)?;
                gp_field(s, &sampler, grid, rng)
            }
            ScenarioSpec::Mixture(s) => {
                let raw = s.draw(grid, rng)?;
                finish(raw, s.noise_frac, grid, rng, GenerationInfo::default())
            }
        }
    }
}

/// A GP field from an already factorised kernel (the same steps as `generate`).
fn gp_field(
    spec: &GpDrawSpec,
    sampler: &GpSampler,
    grid: &Grid,
    rng: &mut Rng,
) -> Result<(Field, GenerationInfo)> {
    let raw = sampler.draw(rng);
    let info = GenerationInfo {
        jitter: Some(sampler.jitter()),
    };
    finish(raw, spec.noise_frac, grid, rng, info)
}

fn finish(
    mut values: Vec<f64>,
    noise_frac: f64,
    grid: &Grid,
    rng: &mut Rng,
    info: GenerationInfo,
) -> Result<(Field, GenerationInfo)> {
    add_uniform_noise(&mut values, noise_frac, rng);
    scale_to_range(&mut values)?;
    Ok((Field::new(*grid, values)?, info))
}

/// Scenarios per family in the paper (fields 1-6 GP draws, 7-12 mixtures).
pub const PAPER_PER_FAMILY: usize = 6;

/// The paper's twelve specs: six GP draws, then six mixtures, all with defaults.
pub fn paper_specs() -> Vec<ScenarioSpec> {
    let gp = (0..PAPER_PER_FAMILY).map(|_| ScenarioSpec::GpDraw(GpDrawSpec::default()));
    let mix = (0..PAPER_PER_FAMILY).map(|_| ScenarioSpec::Mixture(MixtureSpec::default()));
    gp.chain(mix).collect()
}

/// Settings of the mixture scenarios that the paper left open; `None` keeps the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MixtureOverrides {
    /// Blob size range (geometric-mean standard deviation), metres.
    pub sd_m: Option<Interval>,
    /// Number of blobs per mixture.
    pub components: Option<CountRange>,
    /// Blob elongation (major / minor sd) range.
    pub elongation: Option<Interval>,
}

/// `per_family` GP-draw specs then `per_family` mixture specs (the paper: 6 and 6), the
/// mixtures with `mix` applied, every spec validated.
pub fn study_specs(per_family: usize, mix: &MixtureOverrides) -> Result<Vec<ScenarioSpec>> {
    if per_family == 0 {
        return Err(Error::invalid(
            "scenarios",
            "at least 1 scenario per family is needed",
        ));
    }
    let gp = (0..per_family).map(|_| ScenarioSpec::GpDraw(GpDrawSpec::default()));
    let mixtures = (0..per_family).map(|_| {
        let mut m = MixtureSpec::default();
        if let Some(v) = mix.sd_m {
            m.sd_m = v;
        }
        if let Some(v) = mix.components {
            m.components = v;
        }
        if let Some(v) = mix.elongation {
            m.elongation = v;
        }
        ScenarioSpec::Mixture(m)
    });
    let specs: Vec<ScenarioSpec> = gp.chain(mixtures).collect();
    for s in &specs {
        s.validate()?;
    }
    Ok(specs)
}

/// One generated ground truth: its number in the study, how and from what seed it was made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Position in the study, 1-based (fields 1-12 of the paper).
    pub id: usize,
    /// How the field was made.
    pub spec: ScenarioSpec,
    /// The seed of the stream it was drawn from (`derive_seed(master, "scenario", id)`).
    pub seed: u64,
    /// The ground truth, scaled to 0..20.
    pub field: Field,
    /// Generation diagnostics (jitter of a GP draw).
    pub info: GenerationInfo,
}

/// Generates `specs` in order; scenario `id` (1-based) draws from
/// `stream(master_seed, "scenario", id)`. Kernel factorisations are shared between
/// equal GP specs, which changes nothing in the result, only the time.
pub fn generate_scenarios(
    specs: &[ScenarioSpec],
    master_seed: u64,
    grid: &Grid,
) -> Result<Vec<Scenario>> {
    let mut samplers: Vec<(&GpDrawSpec, GpSampler)> = Vec::new();
    let mut out = Vec::with_capacity(specs.len());
    for (i, spec) in specs.iter().enumerate() {
        let sampler = match spec {
            ScenarioSpec::GpDraw(s) => {
                let pos = match samplers.iter().position(|(k, _)| *k == s) {
                    Some(p) => p,
                    None => {
                        samplers.push((s, s.sampler(grid)?));
                        samplers.len() - 1
                    }
                };
                Some(&samplers[pos].1)
            }
            ScenarioSpec::Mixture(_) => None,
        };
        out.push(generate_scenario(spec, i + 1, master_seed, grid, sampler)?);
    }
    Ok(out)
}

/// Scenario `id` of a study from `master_seed`: `spec` drawn from
/// `stream(master_seed, "scenario", id)`, so any one scenario can be made on its own (a
/// sweep's unit). A GP draw uses `sampler` (the factorisation of `spec`'s kernel on `grid`)
/// when given, and makes its own otherwise.
pub fn generate_scenario(
    spec: &ScenarioSpec,
    id: usize,
    master_seed: u64,
    grid: &Grid,
    sampler: Option<&GpSampler>,
) -> Result<Scenario> {
    let mut rng = stream(master_seed, "scenario", id as u64);
    let (field, info) = match spec {
        ScenarioSpec::GpDraw(s) => match sampler {
            Some(sm) => gp_field(s, sm, grid, &mut rng)?,
            None => gp_field(s, &s.sampler(grid)?, grid, &mut rng)?,
        },
        ScenarioSpec::Mixture(_) => spec.generate_with_info(grid, &mut rng)?,
    };
    Ok(Scenario {
        id,
        spec: spec.clone(),
        seed: derive_seed(master_seed, "scenario", id as u64),
        field,
        info,
    })
}

/// The paper's twelve scenarios on `grid` from `master_seed` (see [`generate_scenarios`]).
pub fn paper_scenarios(master_seed: u64, grid: &Grid) -> Result<Vec<Scenario>> {
    generate_scenarios(&paper_specs(), master_seed, grid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::mixture::Interval;

    #[test]
    fn study_specs_apply_the_mixture_overrides_and_refuse_bad_ones() {
        let paper = study_specs(6, &MixtureOverrides::default()).unwrap();
        assert_eq!(paper, paper_specs());
        let mix = MixtureOverrides {
            sd_m: Some(Interval::new(20.0, 80.0)),
            ..MixtureOverrides::default()
        };
        let specs = study_specs(2, &mix).unwrap();
        assert_eq!(specs.len(), 4);
        assert!(matches!(specs[1], ScenarioSpec::GpDraw(_)));
        let ScenarioSpec::Mixture(m) = &specs[3] else {
            panic!("the last spec is a mixture: {:?}", specs[3]);
        };
        assert_eq!(m.sd_m, Interval::new(20.0, 80.0));
        assert!(study_specs(0, &mix).is_err());
        let bad = MixtureOverrides {
            sd_m: Some(Interval::new(80.0, 20.0)),
            ..MixtureOverrides::default()
        };
        let e = study_specs(1, &bad).unwrap_err().to_string();
        assert!(e.contains("sd"), "{e}");
    }

    #[test]
    fn paper_scenarios_are_reproducible_and_span_0_to_20() {
        let grid = Grid::paper();
        let a = paper_scenarios(7, &grid).unwrap();
        let b = paper_scenarios(7, &grid).unwrap();
        let c = paper_scenarios(8, &grid).unwrap();
        assert_eq!(a.len(), 12);
        for ((x, y), z) in a.iter().zip(&b).zip(&c) {
            let bits = |s: &Scenario| {
                s.field
                    .values()
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(x), bits(y), "scenario {}", x.id);
            assert_ne!(bits(x), bits(z), "scenario {}", x.id);
            assert_eq!(x.field.range(), (0.0, 20.0), "scenario {}", x.id);
            assert_eq!(x.seed, crate::rng::derive_seed(7, "scenario", x.id as u64));
        }
        let fams: Vec<Family> = a.iter().map(|s| s.spec.family()).collect();
        assert_eq!(fams[..6], [Family::Gp; 6]);
        assert_eq!(fams[6..], [Family::Mixture; 6]);
        assert!(
            a[..6]
                .iter()
                .all(|s| s.info.jitter.is_some_and(|j| j > 0.0))
        );
        assert!(a[6..].iter().all(|s| s.info.jitter.is_none()));
        // Distinct scenarios within one study are distinct fields.
        assert_ne!(a[0].field, a[1].field);
        assert_ne!(a[6].field, a[7].field);
    }

    #[test]
    fn shared_factorisation_gives_the_same_field_as_generate() {
        let grid = Grid::paper();
        let all = paper_scenarios(11, &grid).unwrap();
        for s in [&all[2], &all[9]] {
            let mut rng = stream(11, "scenario", s.id as u64);
            let (f, info) = s.spec.generate_with_info(&grid, &mut rng).unwrap();
            assert_eq!(f, s.field);
            assert_eq!(info, s.info);
        }
    }

    /// One minus the lag-one (10 m) autocorrelation, pooled over both axes: the share
    /// of the field's variance at the highest frequencies. (The mean squared gradient
    /// alone cannot tell blob sizes apart: a 2-D Gaussian's gradient energy does not
    /// depend on its width.)
    fn high_frequency_share(f: &Field) -> f64 {
        let g = f.grid();
        let n = f.values().len() as f64;
        let mean = f.values().iter().sum::<f64>() / n;
        let var = f.values().iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let (mut s, mut m) = (0.0, 0usize);
        for c in g.cells() {
            if c.col + 1 < g.cols() {
                let d = f.at(crate::Cell::new(c.col + 1, c.row)) - f.at(c);
                s += d * d;
                m += 1;
            }
            if c.row + 1 < g.rows() {
                let d = f.at(crate::Cell::new(c.col, c.row + 1)) - f.at(c);
                s += d * d;
                m += 1;
            }
        }
        s / m as f64 / (2.0 * var)
    }

    #[test]
    fn narrower_blobs_carry_more_high_frequency_energy() {
        let grid = Grid::paper();
        let mean_share = |sd: Interval| {
            let spec = ScenarioSpec::Mixture(MixtureSpec {
                sd_m: sd,
                noise_frac: 0.0,
                ..MixtureSpec::default()
            });
            (0..30)
                .map(|i| {
                    let f = spec
                        .generate(&grid, &mut stream(5, "roughness", i))
                        .unwrap();
                    high_frequency_share(&f)
                })
                .sum::<f64>()
                / 30.0
        };
        // The two regimes of the paper's finding (8-30 m vs 20-80 m blobs).
        let narrow = mean_share(Interval::new(8.0, 30.0));
        let wide = mean_share(Interval::new(20.0, 80.0));
        // For one bump of sd s, 1 - rho(h) ~ h^2 / (4 s^2), so the shares should differ by
        // about E[1/s^2] between the ranges, ~6.7 (less where 8 m bumps alias on the
        // 10 m grid); 4.5 is seen with this seed.
        assert!(narrow > 3.0 * wide, "narrow {narrow} wide {wide}");
    }

    #[test]
    fn invalid_specs_are_rejected_before_drawing() {
        let spec = ScenarioSpec::Mixture(MixtureSpec {
            sd_m: Interval::new(-5.0, 10.0),
            ..MixtureSpec::default()
        });
        let err = spec
            .generate(&Grid::paper(), &mut stream(1, "x", 0))
            .unwrap_err();
        assert!(err.to_string().contains("mixture.sd_m"), "{err}");
    }

    #[test]
    fn specs_round_trip_through_json_with_a_kind_tag() {
        let specs = paper_specs();
        let json = serde_json::to_string(&specs).unwrap();
        assert!(json.contains(r#""kind":"gp_draw""#) && json.contains(r#""kind":"mixture""#));
        let back: Vec<ScenarioSpec> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, specs);
        assert_eq!(Family::Gp.to_string(), "GP");
        assert_eq!(Family::Mixture.to_string(), "GMM");
    }
}
