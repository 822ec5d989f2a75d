//! The isotropic squared-exponential kernel, its hyperparameters, and a lattice fast path.
//!
//! On a lattice of spacings (hx, hy) the kernel separates,
//! exp(-(dx^2 + dy^2) / (2 ell^2)) = exp(-dx^2 / (2 ell^2)) * exp(-dy^2 / (2 ell^2)),
//! so a whole kernel matrix needs one `exp` per distinct offset along each axis (a few
//! dozen on the 41 x 21 grid) instead of one per pair.

use faer::Mat;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Hyperparameters of the SE + white-noise model: length scale, signal and noise variance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Hyper {
    /// Length scale, in the caller's coordinate units.
    pub ell: f64,
    /// Signal variance (prior variance of the latent function).
    pub sf2: f64,
    /// Noise variance added on the training diagonal.
    pub sn2: f64,
}

impl Hyper {
    /// Checks that every hyperparameter is finite and strictly positive.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [("ell", self.ell), ("sf2", self.sf2), ("sn2", self.sn2)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    &format!("hyper.{name}"),
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Squared Euclidean distance between two points.
#[inline]
pub(crate) fn sq_dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    dx * dx + dy * dy
}

/// The direct formula exp(-d2 / (2 ell^2)) for a squared distance `d2`.
#[inline]
pub(crate) fn se(d2: f64, ell: f64) -> f64 {
    (-0.5 * d2 / (ell * ell)).exp()
}

/// Points placed on a regular lattice: per-point integer offsets and the spacings.
#[derive(Debug, Clone)]
pub(crate) struct Lattice {
    /// Spacing along each axis.
    pub h: [f64; 2],
    /// Largest index along each axis (indices start at 0).
    pub span: [usize; 2],
    /// Integer position of each point.
    pub idx: Vec<[u32; 2]>,
}

/// Largest number of lattice steps along one axis we accept (bounds the table size).
const MAX_SPAN: usize = 8192;

/// How far (relative to the spacing) a coordinate may sit off the lattice. Chosen so that
/// the separable kernel agrees with the direct formula to about 1e-13 of sf2.
const LATTICE_TOL: f64 = 1e-13;

/// Integer positions of `values` on a lattice along one axis, with its spacing, or
/// `None` when they do not sit on one.
fn axis_lattice(values: &mut dyn Iterator<Item = f64>, scratch: &mut Vec<f64>) -> Option<f64> {
    scratch.clear();
    scratch.extend(values);
    scratch.sort_unstable_by(f64::total_cmp);
    let lo = *scratch.first()?;
    let hi = *scratch.last()?;
    let mut gap = f64::INFINITY;
    for w in scratch.windows(2) {
        let d = w[1] - w[0];
        if d > 0.0 && d < gap {
            gap = d;
        }
    }
    if !gap.is_finite() {
        // A single distinct value: any spacing will do; every index is 0.
        return Some(1.0);
    }
    let steps = ((hi - lo) / gap).round();
    if steps > MAX_SPAN as f64 {
        return None;
    }
    // Refit the spacing over the whole span so that rounding in one gap is not amplified.
    let h = (hi - lo) / steps;
    let ok = scratch.iter().all(|&v| {
        let k = ((v - lo) / h).round();
        (v - (lo + k * h)).abs() <= LATTICE_TOL * h
    });
    ok.then_some(h)
}

impl Lattice {
    /// Detects whether all `points` lie on one axis-aligned lattice (exact fallback: `None`).
    pub fn detect(points: &[[f64; 2]]) -> Option<Lattice> {
        if points.is_empty() {
            return None;
        }
        let mut scratch = Vec::with_capacity(points.len());
        let hx = axis_lattice(&mut points.iter().map(|p| p[0]), &mut scratch)?;
        let hy = axis_lattice(&mut points.iter().map(|p| p[1]), &mut scratch)?;
        let lo = points
            .iter()
            .fold([f64::INFINITY; 2], |m, p| [m[0].min(p[0]), m[1].min(p[1])]);
        let mut span = [0usize; 2];
        let idx = points
            .iter()
            .map(|p| {
                let ix = ((p[0] - lo[0]) / hx).round() as u32;
                let iy = ((p[1] - lo[1]) / hy).round() as u32;
                span[0] = span[0].max(ix as usize);
                span[1] = span[1].max(iy as usize);
                [ix, iy]
            })
            .collect();
        Some(Lattice {
            h: [hx, hy],
            span,
            idx,
        })
    }
}

/// Per-axis tables exp(-(k h)^2 / (2 ell^2)) for k = 0..=span.
#[derive(Debug, Default, Clone)]
pub(crate) struct SeTables {
    /// Table along x.
    pub tx: Vec<f64>,
    /// Table along y.
    pub ty: Vec<f64>,
}

impl SeTables {
    /// Refills the tables for length scale `ell` (reuses their storage).
    pub fn fill(&mut self, lat: &Lattice, ell: f64) {
        let fill = |t: &mut Vec<f64>, h: f64, span: usize| {
            t.clear();
            t.extend((0..=span).map(|k| {
                let d = k as f64 * h;
                se(d * d, ell)
            }));
        };
        fill(&mut self.tx, lat.h[0], lat.span[0]);
        fill(&mut self.ty, lat.h[1], lat.span[1]);
    }

    /// The SE correlation between lattice points `a` and `b`.
    #[cfg(test)]
    pub fn corr(&self, a: [u32; 2], b: [u32; 2]) -> f64 {
        self.tx[a[0].abs_diff(b[0]) as usize] * self.ty[a[1].abs_diff(b[1]) as usize]
    }
}

/// For a set of base points on a lattice: px[(i, a)] = exp(-((ix_i - a) hx)^2 / (2 ell^2))
/// and likewise py, so that the correlations of all base points with lattice point (a, b)
/// are the elementwise product of two contiguous columns.
#[derive(Debug, Clone)]
pub(crate) struct PointTables {
    t: SeTables,
    px: Mat<f64>,
    py: Mat<f64>,
}

impl PointTables {
    /// Empty tables; [`fill`](Self::fill) sizes them.
    pub fn new() -> Self {
        PointTables {
            t: SeTables::default(),
            px: Mat::zeros(0, 0),
            py: Mat::zeros(0, 0),
        }
    }

    /// Fills the tables for base points `base` (lattice indices) and length scale `ell`.
    pub fn fill(&mut self, lat: &Lattice, base: &[[u32; 2]], ell: f64) {
        self.t.fill(lat, ell);
        let n = base.len();
        for (axis, (m, table)) in [(&mut self.px, &self.t.tx), (&mut self.py, &self.t.ty)]
            .into_iter()
            .enumerate()
        {
            let cols = lat.span[axis] + 1;
            if m.nrows() != n || m.ncols() != cols {
                *m = Mat::zeros(n, cols);
            }
            for a in 0..cols {
                for (v, p) in m.col_as_slice_mut(a).iter_mut().zip(base) {
                    *v = table[p[axis].abs_diff(a as u32) as usize];
                }
            }
        }
    }

    /// `out[k] = R(base[from + k], q)` for the lattice point `q`.
    #[inline]
    pub fn column(&self, q: [u32; 2], from: usize, out: &mut [f64]) {
        let cx = &self.px.col_as_slice(q[0] as usize)[from..];
        let cy = &self.py.col_as_slice(q[1] as usize)[from..];
        for ((o, a), b) in out.iter_mut().zip(cx).zip(cy) {
            *o = a * b;
        }
    }
}

/// Checks a set of points: non-empty and finite coordinates.
pub(crate) fn check_points(field: &str, x: &[[f64; 2]]) -> Result<()> {
    if x.is_empty() {
        return Err(Error::invalid(field, "no points"));
    }
    if let Some(i) = x
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(Error::invalid(
            field,
            format!("point {i} is not finite: {:?}", x[i]),
        ));
    }
    Ok(())
}

/// Checks training data: points as in [`check_points`], targets finite and as many as points.
pub(crate) fn check_data(x: &[[f64; 2]], y: &[f64]) -> Result<()> {
    check_points("x", x)?;
    if x.len() != y.len() {
        return Err(Error::invalid(
            "y",
            format!("{} targets for {} points", y.len(), x.len()),
        ));
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(
            "y",
            format!("target {i} is not finite: {}", y[i]),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(scale: f64, offset: [f64; 2]) -> Vec<[f64; 2]> {
        (0..21)
            .flat_map(|r| {
                (0..41).map(move |c| {
                    [
                        offset[0] + c as f64 * 10.0 * scale,
                        offset[1] + r as f64 * 10.0 * scale,
                    ]
                })
            })
            .collect()
    }

    fn max_table_error(pts: &[[f64; 2]], ell: f64) -> f64 {
        let lat = Lattice::detect(pts).expect("lattice");
        let mut t = SeTables::default();
        t.fill(&lat, ell);
        let mut worst = 0.0f64;
        for (i, a) in pts.iter().enumerate().step_by(7) {
            for (j, b) in pts.iter().enumerate() {
                let direct = se(sq_dist(*a, *b), ell);
                worst = worst.max((t.corr(lat.idx[i], lat.idx[j]) - direct).abs());
            }
        }
        worst
    }

    #[test]
    fn point_tables_match_direct_formula() {
        let pts = grid(1.0, [5.0, -20.0]);
        let lat = Lattice::detect(&pts).unwrap();
        let mut t = PointTables::new();
        t.fill(&lat, &lat.idx[..100], 47.0);
        let mut col = vec![0.0; 100];
        for (j, q) in lat.idx.iter().enumerate() {
            t.column(*q, 0, &mut col);
            for (i, c) in col.iter().enumerate() {
                assert!((c - se(sq_dist(pts[i], pts[j]), 47.0)).abs() < 1e-12);
            }
            t.column(*q, 40, &mut col[..60]);
            assert!((col[0] - se(sq_dist(pts[40], pts[j]), 47.0)).abs() < 1e-12);
        }
    }

    #[test]
    fn lattice_tables_match_direct_formula() {
        assert!(max_table_error(&grid(1.0, [0.0, 0.0]), 55.0) < 1e-12);
        assert!(max_table_error(&grid(1e-4, [0.0, 0.0]), 55e-4) < 1e-12);
        assert!(max_table_error(&grid(1.0, [-30.0, 7.5]), 13.0) < 1e-12);
    }

    #[test]
    fn lattice_detection_rejects_off_lattice_points() {
        let mut pts = grid(1.0, [0.0, 0.0]);
        assert!(Lattice::detect(&pts).is_some());
        pts[5][0] += 0.37;
        assert!(Lattice::detect(&pts).is_none());
        // Every other cell: a coarser lattice, still detected.
        let even: Vec<_> = grid(1.0, [0.0, 0.0]).into_iter().step_by(2).collect();
        let lat = Lattice::detect(&even).expect("lattice");
        assert_eq!(lat.h, [10.0, 10.0]);
        // One point: trivially a lattice.
        assert!(Lattice::detect(&[[3.0, 4.0]]).is_some());
        // Degrees far from the origin are not exactly regular: exact fallback.
        let lonlat: Vec<_> = (0..41)
            .map(|c| [-118.5 + c as f64 * 10.0 / 92_385.0, 34.086])
            .collect();
        if let Some(lat) = Lattice::detect(&lonlat) {
            // If detected, it must still reproduce the direct formula.
            let mut t = SeTables::default();
            t.fill(&lat, 4e-4);
            for (i, a) in lonlat.iter().enumerate() {
                let d = se(sq_dist(*a, lonlat[0]), 4e-4);
                assert!((t.corr(lat.idx[i], lat.idx[0]) - d).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn hyper_check_rejects_non_positive() {
        assert!(
            Hyper {
                ell: 1.0,
                sf2: 1.0,
                sn2: 1.0
            }
            .check()
            .is_ok()
        );
        for h in [
            Hyper {
                ell: 0.0,
                sf2: 1.0,
                sn2: 1.0,
            },
            Hyper {
                ell: 1.0,
                sf2: -1.0,
                sn2: 1.0,
            },
            Hyper {
                ell: 1.0,
                sf2: 1.0,
                sn2: 0.0,
            },
            Hyper {
                ell: f64::NAN,
                sf2: 1.0,
                sn2: 1.0,
            },
            Hyper {
                ell: 1.0,
                sf2: f64::INFINITY,
                sn2: 1.0,
            },
        ] {
            assert!(h.check().is_err(), "{h:?}");
        }
    }
}
