//! Scenarios 1-6: random draws from a zero-mean GP with a squared-exponential kernel
//! (SPEC.md, "The 12 scenarios"), sampled as `f = L z` with `L L^T = K + jitter I`.

use faer::Mat;
use faer::Par;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{
    LltError, LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::post::check_noise_frac;
use crate::grid::{LAT_DEG_M, LON_DEG_M};
use crate::rng::Rng;
use crate::{Error, Grid, Result};

/// The paper's GPML log length scale of the ground-truth GP, in log degrees.
pub const PAPER_LOG_ELL_DEG: f64 = -7.81;
/// The paper's log signal variance (`sigma_f^2 = exp(1.68)`).
pub const PAPER_LOG_SF2: f64 = 1.68;
/// The paper's noise level: noise up to 5% of the field's maximum absolute value.
pub const PAPER_NOISE_FRAC: f64 = 0.05;

/// First jitter tried, relative to `sigma_f^2`. The SE kernel on a 10 m grid with a
/// ~40 m length scale is numerically singular (faer's Cholesky of the paper's matrix
/// fails without jitter and at 1e-16, succeeds from 1e-14); 1e-12 succeeds at the
/// first try for length scales from the paper's up to kilometres.
const JITTER_START_REL: f64 = 1e-12;
/// Largest jitter tried, relative to `sigma_f^2`, before giving up: beyond this the
/// draw would carry visible white noise that is not part of the kernel.
const JITTER_MAX_REL: f64 = 1e-4;

/// A draw from a zero-mean GP whose SE kernel is isotropic in lon/lat degrees, as in
/// the paper; in metres that is anisotropic (the degree of longitude is shorter).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpDrawSpec {
    /// Natural log of the length scale in degrees (paper: -7.81, i.e. 4.05e-4 deg,
    /// about 37.4 m east and 45.0 m north).
    pub log_ell_deg: f64,
    /// Natural log of the signal variance `sigma_f^2` (paper: 1.68).
    pub log_sf2: f64,
    /// Half-width of the uniform per-cell noise as a fraction of the draw's largest
    /// absolute value (paper: "up to 5% of the maximum", so 0.05).
    pub noise_frac: f64,
}

impl Default for GpDrawSpec {
    fn default() -> Self {
        GpDrawSpec {
            log_ell_deg: PAPER_LOG_ELL_DEG,
            log_sf2: PAPER_LOG_SF2,
            noise_frac: PAPER_NOISE_FRAC,
        }
    }
}

impl GpDrawSpec {
    /// Length scales in metres, `[east, north]`: `ell_deg` times metres per degree.
    pub fn ell_m(&self) -> [f64; 2] {
        let ell = self.log_ell_deg.exp();
        [ell * LON_DEG_M, ell * LAT_DEG_M]
    }

    /// The signal variance `sigma_f^2`.
    pub fn sf2(&self) -> f64 {
        self.log_sf2.exp()
    }

    /// The kernel between two points given in metres.
    pub fn kernel(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        let [lx, ly] = self.ell_m();
        let (dx, dy) = ((a[0] - b[0]) / lx, (a[1] - b[1]) / ly);
        self.sf2() * (-0.5 * (dx * dx + dy * dy)).exp()
    }

    /// Checks that the parameters are finite and in range; errors name the field.
    pub fn validate(&self) -> Result<()> {
        // exp() of values outside this window under- or overflows the length scale or
        // makes the kernel matrix all-ones or the identity, neither of which is a field.
        if !self.log_ell_deg.is_finite() || !(-30.0..=10.0).contains(&self.log_ell_deg) {
            return Err(Error::invalid(
                "gp.log_ell_deg",
                format!("must be finite and in [-30, 10], got {}", self.log_ell_deg),
            ));
        }
        if !self.log_sf2.is_finite() || !(-50.0..=50.0).contains(&self.log_sf2) {
            return Err(Error::invalid(
                "gp.log_sf2",
                format!("must be finite and in [-50, 50], got {}", self.log_sf2),
            ));
        }
        check_noise_frac("gp.noise_frac", self.noise_frac)
    }

    /// Factorises the kernel on `grid`: as one matrix of order |grid| up to
    /// [`DENSE_MAX_CELLS`] cells (the paper's grid and every grid drawn before larger ones
    /// could be), else as the Kronecker product of its two axes' factors (the kernel is
    /// separable: a dense factor of 20,301 cells would be 3.3 GB). Jitter escalates tenfold
    /// from `1e-12 sigma_f^2` until the Cholesky succeeds (up to `1e-4 sigma_f^2`).
    pub fn sampler(&self, grid: &Grid) -> Result<GpSampler> {
        if grid.len() > DENSE_MAX_CELLS {
            self.axis_sampler(grid, JITTER_START_REL)
        } else {
            self.sampler_from(grid, JITTER_START_REL)
        }
    }

    fn sampler_from(&self, grid: &Grid, start_rel: f64) -> Result<GpSampler> {
        self.validate()?;
        let n = grid.len();
        if n == 0 {
            return Err(Error::invalid("grid", "has no cells"));
        }
        let xy = grid.all_coords(crate::CoordFrame::M);
        let k = Mat::from_fn(n, n, |i, j| {
            if i >= j {
                self.kernel(xy[i], xy[j])
            } else {
                0.0
            }
        });
        let (l, rel) =
            factor_with_jitter(&k, self.sf2(), start_rel, "scenario GP kernel matrix K")?;
        Ok(GpSampler {
            factor: Factor::Dense(l),
            jitter: rel * self.sf2(),
        })
    }

    /// The factor as Lx (x) Ly: K = sf2 R_rows (x) R_cols, each axis's correlation
    /// factorised with the same jitter ladder (the draw's covariance is then
    /// sf2 (R_rows + j I) (x) (R_cols + j I), within j of K's entries).
    fn axis_sampler(&self, grid: &Grid, start_rel: f64) -> Result<GpSampler> {
        self.validate()?;
        let [lx, ly] = self.ell_m();
        let axis = |n: usize, spacing: f64, ell: f64| {
            Mat::from_fn(n, n, |i, j| {
                let d = (i as f64 - j as f64) * spacing / ell;
                if i >= j { (-0.5 * d * d).exp() } else { 0.0 }
            })
        };
        let rc = axis(grid.cols(), grid.dx_m(), lx);
        let rr = axis(grid.rows(), grid.dy_m(), ly);
        // One jitter for both axes: the larger of the two each needs (the axis that needed
        // less is factorised again at it).
        let (cols, jc) = factor_with_jitter(&rc, 1.0, start_rel, "scenario GP kernel, columns")?;
        let (rows, jr) = factor_with_jitter(&rr, 1.0, start_rel, "scenario GP kernel, rows")?;
        let rel = jc.max(jr);
        let cols = if jc < rel {
            factor_with_jitter(&rc, 1.0, rel, "scenario GP kernel, columns")?.0
        } else {
            cols
        };
        let rows = if jr < rel {
            factor_with_jitter(&rr, 1.0, rel, "scenario GP kernel, rows")?.0
        } else {
            rows
        };
        Ok(GpSampler {
            factor: Factor::Axes {
                cols: cols * faer::Scale(self.sf2().sqrt()),
                rows,
            },
            jitter: rel * self.sf2(),
        })
    }
}

/// Grids up to this many cells are drawn with one dense factor of the kernel (861 cells:
/// the paper's), larger ones by the Kronecker product of the axes' factors.
pub const DENSE_MAX_CELLS: usize = 5000;

/// The Cholesky factor (strict upper triangle zero) of `k + rel scale I` (`k`'s lower
/// triangle is read) for the first `rel` of the tenfold ladder from `start_rel` that
/// succeeds, with that `rel`.
fn factor_with_jitter(
    k: &Mat<f64>,
    scale: f64,
    start_rel: f64,
    matrix: &'static str,
) -> Result<(Mat<f64>, f64)> {
    let n = k.nrows();
    let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(
        n,
        Par::Seq,
        Default::default(),
    ));
    let (mut rel, mut tried, mut pivot) = (start_rel, Vec::new(), None);
    while rel <= JITTER_MAX_REL * (1.0 + 1e-9) {
        tried.push(rel);
        let jitter = rel * scale;
        let mut l = k.clone();
        for i in 0..n {
            l[(i, i)] += jitter;
        }
        let stack = MemStack::new(&mut mem);
        let ok = cholesky_in_place(
            l.as_mut(),
            LltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        if let Err(LltError::NonPositivePivot { index }) = ok {
            pivot = Some(index);
        } else {
            // The factorisation leaves the strict upper triangle untouched; zero it
            // so that a plain product with L is the triangular one.
            for j in 1..n {
                for i in 0..j {
                    l[(i, j)] = 0.0;
                }
            }
            return Ok((l, rel));
        }
        rel *= 10.0;
    }
    Err(Error::NotPositiveDefinite {
        matrix,
        size: n,
        jitter_tried: tried,
        pivot,
    })
}

/// The kernel's factor: one matrix, or the two axes' (the draw is L_cols Z L_rows^T).
#[derive(Clone, Debug)]
enum Factor {
    Dense(Mat<f64>),
    Axes { cols: Mat<f64>, rows: Mat<f64> },
}

/// A factorised kernel matrix that turns standard-normal vectors into GP draws.
#[derive(Clone, Debug)]
pub struct GpSampler {
    factor: Factor,
    jitter: f64,
}

impl GpSampler {
    /// The jitter that was added to the kernel's diagonal (absolute, not relative; for a
    /// large grid, to each axis's correlation times sigma_f^2).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// Number of cells of a draw.
    pub fn len(&self) -> usize {
        match &self.factor {
            Factor::Dense(l) => l.nrows(),
            Factor::Axes { cols, rows } => cols.nrows() * rows.nrows(),
        }
    }

    /// True for a sampler over no cells (never built by [`GpDrawSpec::sampler`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// One raw draw (no noise, no scaling), in flat-index order; consumes `len()`
    /// standard normals from `rng`.
    pub fn draw(&self, rng: &mut Rng) -> Vec<f64> {
        let n = self.len();
        let mut z = Mat::<f64>::from_fn(n, 1, |_, _| StandardNormal.sample(rng));
        let matmul = faer::linalg::matmul::matmul;
        match &self.factor {
            Factor::Dense(l) => {
                let mut f = Mat::<f64>::zeros(n, 1);
                matmul(
                    f.as_mut(),
                    faer::Accum::Replace,
                    l.as_ref(),
                    z.as_ref(),
                    1.0,
                    Par::Seq,
                );
                (0..n).map(|i| f[(i, 0)]).collect()
            }
            Factor::Axes { cols, rows } => {
                // Cell (c, r) is flat index c + r cols: z as a cols x rows matrix Z, and
                // (L_rows (x) L_cols) vec(Z) = vec(L_cols Z L_rows^T).
                let (nc, nr) = (cols.nrows(), rows.nrows());
                let zm = faer::MatMut::from_column_major_slice_mut(z.col_as_slice_mut(0), nc, nr);
                let mut lz = Mat::<f64>::zeros(nc, nr);
                matmul(
                    lz.as_mut(),
                    faer::Accum::Replace,
                    cols.as_ref(),
                    zm.as_ref(),
                    1.0,
                    Par::Seq,
                );
                let mut f = Mat::<f64>::zeros(nc, nr);
                matmul(
                    f.as_mut(),
                    faer::Accum::Replace,
                    lz.as_ref(),
                    rows.transpose(),
                    1.0,
                    Par::Seq,
                );
                (0..n).map(|i| f[(i % nc, i / nc)]).collect()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn paper_length_scales_in_metres() {
        let [lx, ly] = GpDrawSpec::default().ell_m();
        assert!((lx - 37.437).abs() < 0.001, "{lx}");
        assert!((ly - 44.997).abs() < 0.001, "{ly}");
    }

    #[test]
    fn jitter_is_recorded_and_small() {
        let s = GpDrawSpec::default().sampler(&Grid::paper()).unwrap();
        let sf2 = GpDrawSpec::default().sf2();
        assert!(s.jitter() >= JITTER_START_REL * sf2 * 0.999);
        assert!(s.jitter() <= JITTER_MAX_REL * sf2 * 1.001);
        assert_eq!(s.len(), 861);
    }

    /// The semivariogram at one 10 m lag along x and along y, pooled over 300 raw
    /// draws (fixed seed), against the kernel's `sf2 (1 - rho(10 m))`. Neighbouring
    /// increments are correlated over about one length scale, so one draw holds about
    /// 50 independent increments per direction and the pooled estimate has a relative
    /// standard error near sqrt(2 / (300 * 50)) ~ 1.2%; the 8% bound is over 6 sigma
    /// while the x/y difference it must resolve is 43%.
    #[test]
    fn draws_match_the_kernel_variogram_and_are_anisotropic() {
        let spec = GpDrawSpec::default();
        let grid = Grid::paper();
        let sampler = spec.sampler(&grid).unwrap();
        let mut rng = stream(42, "gp-variogram-test", 0);
        let draws = 300;
        let (mut gx, mut nx, mut gy, mut ny, mut var) = (0.0, 0usize, 0.0, 0usize, 0.0);
        for _ in 0..draws {
            let f = sampler.draw(&mut rng);
            for c in grid.cells() {
                let v = f[grid.index(c)];
                var += v * v;
                if c.col + 1 < grid.cols() {
                    let d = f[grid.index(crate::Cell::new(c.col + 1, c.row))] - v;
                    gx += 0.5 * d * d;
                    nx += 1;
                }
                if c.row + 1 < grid.rows() {
                    let d = f[grid.index(crate::Cell::new(c.col, c.row + 1))] - v;
                    gy += 0.5 * d * d;
                    ny += 1;
                }
            }
        }
        let (gx, gy) = (gx / nx as f64, gy / ny as f64);
        let var = var / (draws * grid.len()) as f64;
        let sf2 = spec.sf2();
        let o = [0.0, 0.0];
        let want_x = sf2 - spec.kernel(o, [10.0, 0.0]);
        let want_y = sf2 - spec.kernel(o, [0.0, 10.0]);
        assert!((gx / want_x - 1.0).abs() < 0.08, "gx {gx} vs {want_x}");
        assert!((gy / want_y - 1.0).abs() < 0.08, "gy {gy} vs {want_y}");
        // Correlation at 10 m is lower east (shorter length scale in metres).
        assert!(gx > 1.2 * gy, "gx {gx} gy {gy}");
        // The marginal variance has about the same effective sample size.
        assert!((var / sf2 - 1.0).abs() < 0.08, "var {var} vs {sf2}");
    }

    #[test]
    fn jitter_escalates_until_the_factorisation_succeeds() {
        // From 1e-16 (too small for the paper's matrix) the loop must climb to 1e-14.
        let spec = GpDrawSpec::default();
        let s = spec.sampler_from(&Grid::paper(), 1e-16).unwrap();
        let rel = s.jitter() / spec.sf2();
        assert!((rel / 1e-14 - 1.0).abs() < 1e-9, "{rel:e}");
        // A start above the ceiling tries nothing and reports the failure with its data.
        let err = spec.sampler_from(&Grid::paper(), 1.0).unwrap_err();
        match &err {
            Error::NotPositiveDefinite {
                size,
                jitter_tried,
                pivot,
                ..
            } => assert_eq!((*size, jitter_tried.len(), *pivot), (861, 0, None)),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            err.to_string(),
            "scenario GP kernel matrix K (861x861) is not positive definite: \
             no jitter in range was tried"
        );
    }

    /// On a grid small enough for both, the axes' factor gives the kernel's covariance
    /// (L L^T = K within the jitter) and a draw is that factor times the stream's normals.
    #[test]
    fn the_axes_factor_is_the_kernels_and_draws_by_it() {
        let spec = GpDrawSpec::default();
        let grid = Grid::new(13, 7, 10.0, -118.5, 34.086).unwrap();
        let s = spec.axis_sampler(&grid, JITTER_START_REL).unwrap();
        let Factor::Axes { cols, rows } = &s.factor else {
            panic!("not the axes' factor")
        };
        let n = grid.len();
        let nc = grid.cols();
        let l = Mat::from_fn(n, n, |i, j| rows[(i / nc, j / nc)] * cols[(i % nc, j % nc)]);
        let cov = &l * l.transpose();
        let xy = grid.all_coords(crate::CoordFrame::M);
        let sf2 = spec.sf2();
        for i in 0..n {
            for j in 0..n {
                let k = spec.kernel(xy[i], xy[j]);
                assert!(
                    (cov[(i, j)] - k).abs() <= 4.0 * s.jitter() + 1e-12 * sf2,
                    "({i}, {j}): {} vs {k}",
                    cov[(i, j)]
                );
            }
        }
        let draw = s.draw(&mut stream(5, "axes", 0));
        let mut rng = stream(5, "axes", 0);
        let z: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        for (i, d) in draw.iter().enumerate() {
            let want: f64 = (0..n).map(|j| l[(i, j)] * z[j]).sum();
            assert!(
                (d - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{i}: {d} vs {want}"
            );
        }
        // Grids above the dense limit take this factor; the paper's keeps the dense one.
        let big = Grid::new(101, 51, 10.0, -118.5, 34.086).unwrap();
        assert!(matches!(
            spec.sampler(&big).unwrap().factor,
            Factor::Axes { .. }
        ));
        assert!(matches!(
            spec.sampler(&Grid::paper()).unwrap().factor,
            Factor::Dense(_)
        ));
    }

    #[test]
    fn validate_names_the_field() {
        let bad = GpDrawSpec {
            log_ell_deg: f64::NAN,
            ..GpDrawSpec::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("gp.log_ell_deg")
        );
        let bad = GpDrawSpec {
            noise_frac: -0.1,
            ..GpDrawSpec::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("gp.noise_frac")
        );
        let bad = GpDrawSpec {
            log_sf2: f64::INFINITY,
            ..GpDrawSpec::default()
        };
        assert!(bad.sampler(&Grid::paper()).is_err());
    }
}
