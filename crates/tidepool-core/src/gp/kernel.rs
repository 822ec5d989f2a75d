//! The isotropic kernels (squared-exponential, the paper's, and Matern 3/2 and 5/2), their
//! hyperparameters, and the lattice fast paths.
//!
//! The SE kernel on a lattice of spacings (hx, hy) separates,
//! exp(-(dx^2 + dy^2) / (2 ell^2)) = exp(-dx^2 / (2 ell^2)) * exp(-dy^2 / (2 ell^2)),
//! so a whole kernel matrix needs one `exp` per distinct offset along each axis (a few
//! dozen on the 41 x 21 grid) instead of one per pair.
//!
//! The lattice comes from the detector V4 shares ([`crate::grid::lattice`]), which admits
//! coordinates within rounding of the lattice (degrees are not exact multiples of the step).
//! Where d2, the squared distance of the stored coordinates, differs from the lattice's
//! D = (di hx)^2 + (dj hy)^2, a pair's table value t = exp(-D / (2 ell^2)) is corrected to
//! first order, t (1 - (d2 - D) / (2 ell^2)) ([`se_corrected`]); the neglected term is
//! t e^2 / 2 with e = (d2 - D) / (2 ell^2), below 1e-17 for deviations the detector admits.
//!
//! The Matern kernels do not separate; on an exact lattice (integral coordinates in units
//! of the step, e.g. cells in metres) they take one table entry per distinct offset
//! (di, dj) instead ([`OffsetTable`]), elsewhere the direct formula.

use faer::Mat;
use serde::{Deserialize, Serialize};

use crate::grid::lattice::detect_axis;
use crate::{Error, Result};

/// The correlation function R(d) of the GP (unit variance, length scale ell), as
/// scikit-learn's `RBF` and `Matern(nu=1.5)` / `Matern(nu=2.5)` define them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Kernel {
    /// Squared exponential exp(-d^2 / (2 ell^2)) (the paper's).
    #[default]
    Se,
    /// Matern 3/2: (1 + s) e^-s with s = sqrt(3) d / ell (once differentiable fields).
    Matern32,
    /// Matern 5/2: (1 + s + s^2 / 3) e^-s with s = sqrt(5) d / ell.
    Matern52,
}

impl Kernel {
    /// The name on the command line and in records (`se`, `matern32`, `matern52`).
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Se => "se",
            Kernel::Matern32 => "matern32",
            Kernel::Matern52 => "matern52",
        }
    }

    /// s = sqrt(nu * 2) d / ell for the Matern kernels.
    #[inline]
    fn s(self, d2: f64, ell: f64) -> f64 {
        let c = match self {
            Kernel::Matern32 => 3.0,
            _ => 5.0,
        };
        (c * d2).sqrt() / ell
    }

    /// R at squared distance `d2`.
    #[inline]
    pub(crate) fn corr(self, d2: f64, ell: f64) -> f64 {
        match self {
            Kernel::Se => se(d2, ell),
            Kernel::Matern32 => {
                let s = self.s(d2, ell);
                (1.0 + s) * (-s).exp()
            }
            Kernel::Matern52 => {
                let s = self.s(d2, ell);
                (1.0 + s + s * s / 3.0) * (-s).exp()
            }
        }
    }

    /// R and B = ell^2 dR/d(ln ell) at `d2` (for SE, B = R d2: the form the likelihood's
    /// gradient uses).
    #[inline]
    pub(crate) fn corr_b(self, d2: f64, ell: f64) -> (f64, f64) {
        match self {
            Kernel::Se => {
                let k = se(d2, ell);
                (k, k * d2)
            }
            Kernel::Matern32 => {
                let s = self.s(d2, ell);
                let e = (-s).exp();
                ((1.0 + s) * e, 3.0 * d2 * e)
            }
            Kernel::Matern52 => {
                let s = self.s(d2, ell);
                let e = (-s).exp();
                ((1.0 + s + s * s / 3.0) * e, 5.0 / 3.0 * d2 * (1.0 + s) * e)
            }
        }
    }

    /// d^2 R / d(ln ell)^2 at `d2` (the Hessian's second derivative of the kernel).
    #[inline]
    pub(crate) fn c11(self, d2: f64, ell: f64) -> f64 {
        match self {
            Kernel::Se => {
                let s2 = d2 / (ell * ell);
                (s2 * s2 - 2.0 * s2) * se(d2, ell)
            }
            Kernel::Matern32 => {
                let s = self.s(d2, ell);
                (s * s * s - 2.0 * s * s) * (-s).exp()
            }
            Kernel::Matern52 => {
                let s = self.s(d2, ell);
                let s2 = s * s;
                (s2 * s2 - 2.0 * s2 * s - 2.0 * s2) / 3.0 * (-s).exp()
            }
        }
    }
}

/// R and ell^2 dR/d(ln ell) for every offset (di, dj) of an exact lattice: one kernel
/// evaluation per distinct offset for kernels that do not separate over the axes.
#[derive(Debug, Default, Clone)]
pub(crate) struct OffsetTable {
    w: usize,
    r: Vec<f64>,
    b: Vec<f64>,
}

impl OffsetTable {
    /// Fills the table for `kernel` and length scale `ell` (reuses its storage).
    pub fn fill(&mut self, lat: &Lattice, kernel: Kernel, ell: f64) {
        self.w = lat.span[0] + 1;
        let len = self.w * (lat.span[1] + 1);
        self.r.clear();
        self.b.clear();
        for k in 0..len {
            let d2 = lat.d2([0, 0], [(k % self.w) as u32, (k / self.w) as u32]);
            let (r, b) = kernel.corr_b(d2, ell);
            self.r.push(r);
            self.b.push(b);
        }
    }

    #[inline]
    fn at(&self, a: [u32; 2], b: [u32; 2]) -> usize {
        a[0].abs_diff(b[0]) as usize + self.w * a[1].abs_diff(b[1]) as usize
    }

    /// R between lattice points `a` and `b`.
    #[inline]
    pub fn corr(&self, a: [u32; 2], b: [u32; 2]) -> f64 {
        self.r[self.at(a, b)]
    }

    /// ell^2 dR/d(ln ell) between lattice points `a` and `b`.
    #[inline]
    pub fn b(&self, a: [u32; 2], b: [u32; 2]) -> f64 {
        self.b[self.at(a, b)]
    }
}

/// Hyperparameters of the kernel + white-noise model: length scale, signal and noise variance.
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

/// `ell=55,sf2=20,sn2=0.1` (the keys in any order, each once, every value finite and > 0),
/// as the command line and scripts give fixed hyperparameters.
impl std::str::FromStr for Hyper {
    type Err = Error;

    fn from_str(text: &str) -> Result<Hyper> {
        let bad = |message: String| Error::invalid("hyper", message);
        let (mut ell, mut sf2, mut sn2) = (None, None, None);
        for part in text.split(',') {
            let (k, v) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("expected key=value, got {part:?}")))?;
            let v: f64 = v
                .trim()
                .parse()
                .map_err(|_| bad(format!("{} is not a number: {v:?}", k.trim())))?;
            let slot = match k.trim() {
                "ell" => &mut ell,
                "sf2" => &mut sf2,
                "sn2" => &mut sn2,
                other => return Err(bad(format!("unknown key {other:?} (ell, sf2, sn2)"))),
            };
            if slot.replace(v).is_some() {
                return Err(bad(format!("{} given twice", k.trim())));
            }
        }
        let missing = |name: &str| bad(format!("{name} missing (give ell, sf2 and sn2)"));
        let h = Hyper {
            ell: ell.ok_or_else(|| missing("ell"))?,
            sf2: sf2.ok_or_else(|| missing("sf2"))?,
            sn2: sn2.ok_or_else(|| missing("sn2"))?,
        };
        h.check()?;
        Ok(h)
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
    /// Both axes integral: d2 == D bit for bit for every pair, so no correction is needed.
    pub exact: bool,
}

/// The first-order correction of a table value `t` = exp(-D / (2 ell^2)) to the actual
/// squared distance `d2`: t exp(-(d2 - D) / (2 ell^2)) ~ t - t (d2 - D) `inv_2l2`, with
/// `inv_2l2` = 1 / (2 ell^2). Exactly `t` when d2 == D.
#[inline]
pub(crate) fn se_corrected(t: f64, d2: f64, dl2: f64, inv_2l2: f64) -> f64 {
    t - t * ((d2 - dl2) * inv_2l2)
}

impl Lattice {
    /// Detects whether all `points` lie on one axis-aligned lattice (exact fallback: `None`).
    pub fn detect(points: &[[f64; 2]]) -> Option<Lattice> {
        if points.is_empty() {
            return None;
        }
        let (mut ix, mut iy) = (
            Vec::with_capacity(points.len()),
            Vec::with_capacity(points.len()),
        );
        let ax = detect_axis(points.iter().map(|p| p[0]), &mut ix)?;
        let ay = detect_axis(points.iter().map(|p| p[1]), &mut iy)?;
        Some(Lattice {
            h: [ax.step, ay.step],
            span: [ax.steps, ay.steps],
            idx: ix.into_iter().zip(iy).map(|(i, j)| [i, j]).collect(),
            exact: ax.integral && ay.integral,
        })
    }

    /// The lattice's squared distance D = (di hx)^2 + (dj hy)^2 between indices `a` and `b`,
    /// formed as the tables form their offsets.
    #[inline]
    pub fn d2(&self, a: [u32; 2], b: [u32; 2]) -> f64 {
        let dx = a[0].abs_diff(b[0]) as f64 * self.h[0];
        let dy = a[1].abs_diff(b[1]) as f64 * self.h[1];
        dx * dx + dy * dy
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

    #[test]
    fn hyperparameters_read_from_key_value_text_and_bad_text_is_refused() {
        let h: Hyper = "ell=55,sf2=2.5, sn2=0.1".parse().unwrap();
        assert_eq!((h.ell, h.sf2, h.sn2), (55.0, 2.5, 0.1));
        for (text, says) in [
            ("ell=55,sf2=2.5", "sn2 missing"),
            ("ell=-1,sf2=2.5,sn2=0.1", "hyper.ell"),
            ("ell=x,sf2=2.5,sn2=0.1", "ell is not a number"),
            ("foo=1,ell=55,sf2=2.5,sn2=0.1", "unknown key \"foo\""),
            ("ell=1,ell=2,sf2=2.5,sn2=0.1", "ell given twice"),
            ("ell", "expected key=value"),
        ] {
            let e = text.parse::<Hyper>().unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }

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
    }

    #[test]
    fn degree_lattice_is_detected_and_corrected_to_the_direct_formula() {
        // Degrees far from the origin are regular only to rounding: detected, not exact.
        let lonlat: Vec<_> = (0..861)
            .map(|i| {
                let (c, r) = ((i % 41) as f64, (i / 41) as f64);
                [-118.5 + c * 10.0 / 92_385.0, 34.086 + r * 10.0 / 110_924.0]
            })
            .collect();
        let lat = Lattice::detect(&lonlat).expect("lattice");
        assert!(!lat.exact);
        assert_eq!(lat.span, [40, 20]);
        let mut t = SeTables::default();
        let mut worst = [0.0f64; 2];
        for ell in [4e-4, 1e-4, 3e-3] {
            t.fill(&lat, ell);
            let inv_2l2 = 0.5 / (ell * ell);
            for (i, a) in lonlat.iter().enumerate().step_by(5) {
                for (j, b) in lonlat.iter().enumerate() {
                    let (ia, ib) = (lat.idx[i], lat.idx[j]);
                    let d2 = sq_dist(*a, *b);
                    let direct = se(d2, ell);
                    let raw = t.corr(ia, ib);
                    let fixed = se_corrected(raw, d2, lat.d2(ia, ib), inv_2l2);
                    worst[0] = worst[0].max((raw - direct).abs());
                    worst[1] = worst[1].max((fixed - direct).abs());
                }
            }
        }
        // The correction matters (the raw table is off by more than rounding) and leaves
        // only rounding: a few ulp of 1.
        assert!(worst[0] > 1e-13, "{worst:?}");
        assert!(worst[1] < 2e-15, "{worst:?}");
    }

    #[test]
    fn correction_is_exactly_zero_where_the_distances_agree() {
        let t = se(300.0, 17.0);
        assert_eq!(se_corrected(t, 300.0, 300.0, 0.5 / 289.0), t);
        // And first order otherwise: exp(-x) ~ 1 - x.
        let (d2, dl2, ell) = (300.0 + 1e-6, 300.0, 17.0);
        let got = se_corrected(t, d2, dl2, 0.5 / (ell * ell));
        assert!(
            (got - se(d2, ell)).abs() < 1e-16,
            "{got} vs {}",
            se(d2, ell)
        );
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
