//! Scenarios 7-12: sums of randomly placed, rotated, elongated Gaussian bumps. The
//! paper gives no ranges for them, so every range is a spec field: the blob size in
//! particular decides whether entropy planners beat random sampling at all.

use rand::Rng as _;
use serde::{Deserialize, Serialize};

use super::post::check_noise_frac;
use crate::rng::Rng;
use crate::{Error, Grid, Result};

/// A closed range `[min, max]` of real numbers, sampled uniformly.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interval {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Interval {
    /// The range `[min, max]`.
    pub const fn new(min: f64, max: f64) -> Self {
        Interval { min, max }
    }

    /// A uniform draw; exactly `min` when `min == max`. Consumes one `f64`.
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        let u: f64 = rng.random();
        self.min + (self.max - self.min) * u
    }

    /// Errors (naming `field`) unless both ends are finite, `min <= max` and `min >= floor`
    /// (or `min > floor` when `strict`).
    fn check(&self, field: &str, floor: f64, strict: bool) -> Result<()> {
        if !self.min.is_finite() || !self.max.is_finite() {
            return Err(Error::invalid(field, "bounds must be finite"));
        }
        if self.min > self.max {
            return Err(Error::invalid(
                field,
                format!("min {} is greater than max {}", self.min, self.max),
            ));
        }
        let below = if strict {
            self.min <= floor
        } else {
            self.min < floor
        };
        if below {
            let rel = if strict { ">" } else { ">=" };
            return Err(Error::invalid(
                field,
                format!("min must be {rel} {floor}, got {}", self.min),
            ));
        }
        Ok(())
    }
}

/// A closed range `[min, max]` of counts, sampled uniformly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CountRange {
    /// Smallest count.
    pub min: usize,
    /// Largest count.
    pub max: usize,
}

/// Most components a mixture may have: far beyond any sensible field, and it keeps a
/// mistyped spec from running for minutes.
pub const MAX_COMPONENTS: usize = 1000;

/// A Gaussian-mixture field. Each component is drawn, in this order: centre x and y
/// uniform over the grid's extent, orientation of its major axis uniform in [0, pi),
/// size `s` from `sd_m`, elongation `e` from `elongation`, peak height from `amplitude`.
/// Its standard deviations are `s sqrt(e)` along the major axis and `s / sqrt(e)` along
/// the minor one, so `s` is the blob's geometric-mean radius whatever its shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixtureSpec {
    /// Number of components (default 3-8).
    pub components: CountRange,
    /// Geometric-mean standard deviation of a component, metres. Default 8-30 m (0.8 to
    /// 3 cells), narrower than the planners' GP length scale: the paper found every
    /// method near random on its mixtures, and blobs this narrow reproduce that
    /// (entropy/random GP-model RMSE 1.79/2.25 over seeds 1-5), while 20-80 m blobs
    /// let entropy win clearly (1.01/1.59). Set it with `--mixture-sd` to study both.
    pub sd_m: Interval,
    /// Ratio of major to minor standard deviation (default 1-3; 1 is round).
    pub elongation: Interval,
    /// Peak height of a component before scaling (default 0.3-1); positive, so blobs
    /// are high-algae patches on a low background.
    pub amplitude: Interval,
    /// Half-width of the uniform per-cell noise as a fraction of the mixture's largest
    /// absolute value (paper: 0.05).
    pub noise_frac: f64,
}

impl Default for MixtureSpec {
    fn default() -> Self {
        MixtureSpec {
            components: CountRange { min: 3, max: 8 },
            sd_m: Interval::new(8.0, 30.0),
            elongation: Interval::new(1.0, 3.0),
            amplitude: Interval::new(0.3, 1.0),
            noise_frac: super::gp_draw::PAPER_NOISE_FRAC,
        }
    }
}

/// One drawn component of a mixture, in metres and radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Component {
    /// Centre, metres east and north of the south-west cell.
    pub centre: [f64; 2],
    /// Angle of the major axis from east, counter-clockwise, radians.
    pub angle: f64,
    /// Standard deviation along the major axis, metres.
    pub sd_major: f64,
    /// Standard deviation along the minor axis, metres.
    pub sd_minor: f64,
    /// Peak height.
    pub amplitude: f64,
}

impl Component {
    /// The component's value at a point in metres.
    pub fn value(&self, p: [f64; 2]) -> f64 {
        let (dx, dy) = (p[0] - self.centre[0], p[1] - self.centre[1]);
        let (s, c) = self.angle.sin_cos();
        let u = (dx * c + dy * s) / self.sd_major;
        let v = (-dx * s + dy * c) / self.sd_minor;
        self.amplitude * (-0.5 * (u * u + v * v)).exp()
    }
}

impl MixtureSpec {
    /// Checks every range; errors name the field, e.g. `mixture.sd_m`.
    pub fn validate(&self) -> Result<()> {
        let c = self.components;
        if c.min == 0 {
            return Err(Error::invalid(
                "mixture.components",
                "min must be at least 1",
            ));
        }
        if c.min > c.max {
            return Err(Error::invalid(
                "mixture.components",
                format!("min {} is greater than max {}", c.min, c.max),
            ));
        }
        if c.max > MAX_COMPONENTS {
            return Err(Error::invalid(
                "mixture.components",
                format!("max must be at most {MAX_COMPONENTS}, got {}", c.max),
            ));
        }
        self.sd_m.check("mixture.sd_m", 0.0, true)?;
        self.elongation.check("mixture.elongation", 1.0, false)?;
        self.amplitude.check("mixture.amplitude", 0.0, true)?;
        check_noise_frac("mixture.noise_frac", self.noise_frac)
    }

    /// Draws the components for `grid` (see the type's doc for the order of draws).
    pub fn draw_components(&self, grid: &Grid, rng: &mut Rng) -> Result<Vec<Component>> {
        self.validate()?;
        if grid.is_empty() {
            return Err(Error::invalid("grid", "has no cells"));
        }
        let extent = Interval::new(0.0, (grid.cols() - 1) as f64 * grid.dx_m());
        let north = Interval::new(0.0, (grid.rows() - 1) as f64 * grid.dy_m());
        let angle = Interval::new(0.0, std::f64::consts::PI);
        let k = rng.random_range(self.components.min..=self.components.max);
        Ok((0..k)
            .map(|_| {
                let centre = [extent.sample(rng), north.sample(rng)];
                let angle = angle.sample(rng);
                let s = self.sd_m.sample(rng);
                let e = self.elongation.sample(rng).sqrt();
                Component {
                    centre,
                    angle,
                    sd_major: s * e,
                    sd_minor: s / e,
                    amplitude: self.amplitude.sample(rng),
                }
            })
            .collect())
    }

    /// The raw mixture (no noise, no scaling) on `grid`, in flat-index order.
    pub fn draw(&self, grid: &Grid, rng: &mut Rng) -> Result<Vec<f64>> {
        let comps = self.draw_components(grid, rng)?;
        Ok(grid
            .cells()
            .map(|cell| {
                let p = grid.xy_m(cell);
                comps.iter().map(|c| c.value(p)).sum()
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    fn err_of(spec: MixtureSpec) -> String {
        spec.validate().unwrap_err().to_string()
    }

    #[test]
    fn validate_rejects_bad_ranges_by_name() {
        assert!(MixtureSpec::default().validate().is_ok());
        let d = MixtureSpec::default;
        let m = err_of(MixtureSpec {
            sd_m: Interval::new(30.0, 10.0),
            ..d()
        });
        assert!(m.contains("mixture.sd_m") && m.contains("greater"), "{m}");
        let m = err_of(MixtureSpec {
            sd_m: Interval::new(0.0, 10.0),
            ..d()
        });
        assert!(m.contains("mixture.sd_m"), "{m}");
        let m = err_of(MixtureSpec {
            components: CountRange { min: 0, max: 4 },
            ..d()
        });
        assert!(m.contains("mixture.components"), "{m}");
        let m = err_of(MixtureSpec {
            components: CountRange { min: 5, max: 4 },
            ..d()
        });
        assert!(m.contains("mixture.components"), "{m}");
        let m = err_of(MixtureSpec {
            elongation: Interval::new(0.5, 2.0),
            ..d()
        });
        assert!(m.contains("mixture.elongation"), "{m}");
        let m = err_of(MixtureSpec {
            amplitude: Interval::new(-1.0, 1.0),
            ..d()
        });
        assert!(m.contains("mixture.amplitude"), "{m}");
        let m = err_of(MixtureSpec {
            amplitude: Interval::new(0.5, f64::INFINITY),
            ..d()
        });
        assert!(m.contains("mixture.amplitude"), "{m}");
        let m = err_of(MixtureSpec {
            noise_frac: 1.5,
            ..d()
        });
        assert!(m.contains("mixture.noise_frac"), "{m}");
    }

    #[test]
    fn components_respect_their_ranges() {
        let spec = MixtureSpec::default();
        let grid = Grid::paper();
        let mut rng = stream(3, "mixture-ranges", 0);
        let mut counts = std::collections::BTreeSet::new();
        for _ in 0..200 {
            let comps = spec.draw_components(&grid, &mut rng).unwrap();
            counts.insert(comps.len());
            for c in comps {
                assert!((0.0..=400.0).contains(&c.centre[0]));
                assert!((0.0..=200.0).contains(&c.centre[1]));
                assert!((0.0..std::f64::consts::PI).contains(&c.angle));
                let s = (c.sd_major * c.sd_minor).sqrt();
                let e = c.sd_major / c.sd_minor;
                assert!((8.0 - 1e-9..=30.0 + 1e-9).contains(&s), "{s}");
                assert!((1.0 - 1e-12..=3.0 + 1e-9).contains(&e), "{e}");
                assert!((0.3..=1.0).contains(&c.amplitude));
            }
        }
        assert_eq!(counts, (3..=8).collect());
    }

    #[test]
    fn a_rotated_component_is_elongated_along_its_angle() {
        let c = Component {
            centre: [100.0, 100.0],
            angle: std::f64::consts::FRAC_PI_2,
            sd_major: 40.0,
            sd_minor: 10.0,
            amplitude: 1.0,
        };
        assert_eq!(c.value([100.0, 100.0]), 1.0);
        // One sd along the major axis (north) equals one sd along the minor one (east).
        assert!((c.value([100.0, 140.0]) - c.value([110.0, 100.0])).abs() < 1e-12);
        assert!((c.value([100.0, 140.0]) - (-0.5f64).exp()).abs() < 1e-12);
    }
}
