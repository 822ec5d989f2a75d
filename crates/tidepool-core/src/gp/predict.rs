//! Posterior mean and variance at query points (Rasmussen & Williams 2006, Algorithm 2.1).

use std::collections::HashMap;

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, Mat, MatRef, Par};

use super::axes::{AXES_MIN_QUERIES, Axes, block_col, lower_inverse};
use super::fit::Gp;
use super::kernel::{Kernel, Lattice, OffsetTable, PointTables, SeTables, se_corrected, sq_dist};
use super::warp::Warp;
use crate::linalg::dot;

/// Points closer than this (squared distance) coincide, as in GPML's covNoise (`tol = eps`).
const COINCIDE_D2: f64 = f64::EPSILON * f64::EPSILON;

/// Posterior at query points.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// Posterior mean (under a [`Warp`]: the median, the warped mean mapped back).
    pub mean: Vec<f64>,
    /// Posterior variance of the latent function (GPML's fs2 when `coincident_noise`), in
    /// warped units under a warp.
    pub var: Vec<f64>,
    /// Noise variance that [`var_with_noise`](Self::var_with_noise) adds (0 when
    /// `coincident_noise` already put it into `var`).
    pub sn2: f64,
    /// The warp of the model, to map quantiles back ([`Prediction::upper`]).
    pub warp: Warp,
}

impl Prediction {
    /// Predictive variance of a new observation: `var + sn2`.
    pub fn var_with_noise(&self) -> Vec<f64> {
        self.var.iter().map(|v| v + self.sn2).collect()
    }

    /// Posterior standard deviation of the latent function.
    pub fn std(&self) -> Vec<f64> {
        self.var.iter().map(|v| v.sqrt()).collect()
    }

    /// The latent function's upper bound mean + `beta` sd at every query, formed in warped
    /// units and mapped back (without a warp, mean + beta sd).
    pub fn upper(&self, beta: f64) -> Vec<f64> {
        self.mean
            .iter()
            .zip(&self.var)
            .map(|(&m, &v)| self.warp.shifted(m, beta * v.sqrt()))
            .collect()
    }
}

/// The posterior factor V of the last GP and queries it was solved for, kept to extend by
/// the rows of new samples ([`Gp::posterior_factor_cached`]).
#[derive(Debug, Clone)]
pub struct FactorCache {
    /// Kernel, coincident noise, length scale and ratio bits of the GP that solved V.
    key: Option<(Kernel, bool, u64, u64)>,
    /// Its training points, in order.
    x: Vec<[f64; 2]>,
    xq: Vec<[f64; 2]>,
    v: Mat<f64>,
}

impl Default for FactorCache {
    fn default() -> Self {
        FactorCache {
            key: None,
            x: Vec::new(),
            xq: Vec::new(),
            v: Mat::zeros(0, 0),
        }
    }
}

/// Queries per block: keeps the cross-correlation block (n x BLOCK) in cache and avoids
/// one large allocation per call.
const BLOCK: usize = 128;

/// How cross-correlations are computed for one call.
enum CrossPlan {
    /// Training and query points share a lattice: per-axis tables, the lattice (with the
    /// training indices) and the query indices.
    Lattice(Box<PointTables>, Lattice, Vec<[u32; 2]>),
    /// A Matern kernel on an exact lattice: the table by offset, the lattice, the query
    /// indices.
    Offsets(Box<OffsetTable>, Lattice, Vec<[u32; 2]>),
    /// Direct formula.
    Direct,
}

/// The axes' form of one GP's factor: the order of the sums, T = L^-1, and the SE kernel's
/// table by offset on each axis of the lattice.
struct AxesFactor<'a> {
    axes: Axes<'a>,
    t: Mat<f64>,
    se: SeTables,
}

impl AxesFactor<'_> {
    /// Hands every query's column of V to `sink` ([`Axes::blocks`]).
    fn blocks(&self, sink: impl FnMut(&[usize], MatRef<'_, f64>)) {
        let tables = [self.se.tx.as_slice(), self.se.ty.as_slice()];
        self.axes.blocks(self.t.as_ref(), tables, sink);
    }
}

impl Gp {
    /// The axes' form of V for `plan`'s queries ([`Axes`]), where it applies and pays.
    fn axes<'a>(&'a self, plan: &'a CrossPlan) -> Option<AxesFactor<'a>> {
        let CrossPlan::Lattice(_, lat, q) = plan else {
            return None;
        };
        if self.coincident_noise || !lat.exact || q.len() < AXES_MIN_QUERIES {
            return None;
        }
        // Against the solve's n^2 per query, the products and T = L^-1 (n^3 / 3).
        let n = self.x.len() as f64;
        let axes = Axes::plan(&lat.idx, q, lat.span)
            .filter(|a| a.cost() + n * n * n / 3.0 < n * n * q.len() as f64)?;
        let mut se = SeTables::default();
        se.fill(lat, self.report.hyper.ell);
        Some(AxesFactor {
            axes,
            t: lower_inverse(self.chol.as_ref()),
            se,
        })
    }

    fn plan(&self, xq: &[[f64; 2]]) -> CrossPlan {
        let n = self.x.len();
        let mut all = Vec::with_capacity(n + xq.len());
        all.extend_from_slice(&self.x);
        all.extend_from_slice(xq);
        let ell = self.report.hyper.ell;
        match Lattice::detect(&all) {
            Some(mut lat) if self.kernel == Kernel::Se => {
                let q = lat.idx.split_off(n);
                let mut t = PointTables::new();
                t.fill(&lat, &lat.idx, ell);
                CrossPlan::Lattice(Box::new(t), lat, q)
            }
            Some(mut lat) if lat.exact => {
                let q = lat.idx.split_off(n);
                let mut t = OffsetTable::default();
                t.fill(&lat, self.kernel, ell);
                CrossPlan::Offsets(Box::new(t), lat, q)
            }
            _ => CrossPlan::Direct,
        }
    }

    /// Column of C for query `j`: R(x_i, xq_j), plus r where they coincide when
    /// `coincident_noise` is on. K* = sf2 C.
    fn cross_column(&self, plan: &CrossPlan, xq: &[[f64; 2]], j: usize, out: &mut [f64]) {
        match plan {
            CrossPlan::Lattice(t, lat, q) => {
                t.column(q[j], 0, out);
                if !lat.exact {
                    let ell = self.report.hyper.ell;
                    let inv_2l2 = 0.5 / (ell * ell);
                    for ((o, p), &qi) in out.iter_mut().zip(&self.x).zip(&lat.idx) {
                        let d2 = sq_dist(*p, xq[j]);
                        *o = se_corrected(*o, d2, lat.d2(qi, q[j]), inv_2l2);
                    }
                }
            }
            CrossPlan::Offsets(t, lat, q) => {
                for (o, &qi) in out.iter_mut().zip(&lat.idx) {
                    *o = t.corr(qi, q[j]);
                }
            }
            CrossPlan::Direct => {
                let ell = self.report.hyper.ell;
                for (o, p) in out.iter_mut().zip(&self.x) {
                    *o = self.kernel.corr(sq_dist(*p, xq[j]), ell);
                }
            }
        }
        if self.coincident_noise {
            for (o, p) in out.iter_mut().zip(&self.x) {
                if sq_dist(*p, xq[j]) < COINCIDE_D2 {
                    *o += self.ratio;
                }
            }
        }
    }

    /// For each query, a training point at exactly the same place (if any).
    fn training_twins(&self, xq: &[[f64; 2]]) -> Vec<Option<usize>> {
        let key = |p: &[f64; 2]| ((p[0] + 0.0).to_bits(), (p[1] + 0.0).to_bits());
        let at: HashMap<_, usize> = self
            .x
            .iter()
            .enumerate()
            .map(|(i, p)| (key(p), i))
            .collect();
        xq.iter().map(|q| at.get(&key(q)).copied()).collect()
    }

    /// Posterior mean and latent variance at every query point: NaN for both at a query with
    /// a non-finite coordinate, and a variance that rounding takes below zero is 0 (a NaN one
    /// stays NaN).
    ///
    /// A query that coincides with a training point i needs no solve: with
    /// C = R e_i, mean = y_i - r a_i and var = sf2 r (1 - r [(R + r I)^-1]_ii).
    pub fn predict(&self, xq: &[[f64; 2]]) -> Prediction {
        let h = self.report.hyper;
        let r = self.ratio;
        let n = self.x.len();
        let prior = if self.coincident_noise {
            h.sf2 + h.sn2
        } else {
            h.sf2
        };
        let mut mean = vec![0.0; xq.len()];
        let mut var = vec![0.0; xq.len()];
        let twins = if self.coincident_noise {
            vec![None; xq.len()]
        } else {
            self.training_twins(xq)
        };
        let mut rest = Vec::with_capacity(xq.len());
        for (j, t) in twins.iter().enumerate() {
            match *t {
                Some(i) => {
                    mean[j] = self.y[i] - r * self.alpha[i];
                    var[j] = non_negative(h.sf2 * r * (1.0 - r * self.inv_diag[i]));
                }
                None if !(xq[j][0].is_finite() && xq[j][1].is_finite()) => {
                    mean[j] = f64::NAN;
                    var[j] = f64::NAN;
                }
                None => rest.push(j),
            }
        }
        let plan = self.plan(xq);
        let axes = (rest.len() >= AXES_MIN_QUERIES)
            .then(|| self.axes(&plan))
            .flatten();
        if let Some(axes) = axes {
            let mut col = vec![0.0; n];
            let mut solved = vec![false; xq.len()];
            for &j in &rest {
                self.cross_column(&plan, xq, j, &mut col);
                mean[j] = dot(&col, &self.alpha);
                solved[j] = true;
            }
            axes.blocks(|js, cols| {
                for (m, &j) in js.iter().enumerate() {
                    if solved[j] {
                        let v: f64 = block_col(&cols, m).iter().map(|a| a * a).sum();
                        var[j] = non_negative(prior - h.sf2 * v);
                    }
                }
            });
            rest.clear();
        }
        let mut c = Mat::<f64>::zeros(n, BLOCK.min(rest.len()));
        for block in rest.chunks(BLOCK) {
            for (k, &j) in block.iter().enumerate() {
                let col = c.col_as_slice_mut(k);
                self.cross_column(&plan, xq, j, col);
                mean[j] = dot(col, &self.alpha);
            }
            let cb = c.as_mut().subcols_mut(0, block.len());
            solve_lower_triangular_in_place(self.chol.as_ref(), cb, Par::Seq);
            for (k, &j) in block.iter().enumerate() {
                let v: f64 = c.col_as_slice(k).iter().map(|a| a * a).sum();
                var[j] = non_negative(prior - h.sf2 * v);
            }
        }
        for m in &mut mean {
            *m = self.warp.back(*m);
        }
        Prediction {
            mean,
            var,
            sn2: if self.coincident_noise { 0.0 } else { h.sn2 },
            warp: self.warp,
        }
    }

    /// The posterior covariance of the latent function between every pair of query points
    /// (`xq.len()` squared entries, column-major), with the same cross-correlations as
    /// [`Gp::predict`], whose variance is its diagonal: sf2 (R_qq - V^T V), V = L^-1 C(x, xq).
    /// Planners that score what a set of new samples would remove from the posterior use it.
    pub fn posterior_covariance(&self, xq: &[[f64; 2]]) -> Mat<f64> {
        let mut cov = Mat::<f64>::zeros(xq.len(), xq.len());
        self.posterior_covariance_into(xq, &mut cov);
        cov
    }

    /// [`Gp::posterior_covariance`] into `cov`, resized to `xq.len()` squared (so a caller
    /// that asks again and again reuses one allocation).
    pub fn posterior_covariance_into(&self, xq: &[[f64; 2]], cov: &mut Mat<f64>) {
        let v = self.posterior_factor(xq);
        self.posterior_covariance_from_factor(xq, &v, cov);
    }

    /// V = L^-1 C(x, xq) (n x `xq.len()`): the posterior covariance is sf2 (R_qq - V^T V).
    /// A planner that needs more than the covariance itself (its square, say) uses this
    /// rank-n form beside it.
    pub fn posterior_factor(&self, xq: &[[f64; 2]]) -> Mat<f64> {
        let mut v = Mat::<f64>::zeros(0, 0);
        self.posterior_factor_into(xq, &mut v);
        v
    }

    /// [`Gp::posterior_factor`] into `v`, resized in place (rows reserved to the next power
    /// of two), so that a planner asking at every waypoint of a mission reuses one
    /// allocation of n |xq| numbers instead of faulting in a new one.
    pub fn posterior_factor_into(&self, xq: &[[f64; 2]], v: &mut Mat<f64>) {
        let (n, q) = (self.x.len(), xq.len());
        v.reserve(n.next_power_of_two(), q);
        v.resize_with(n, q, |_, _| 0.0);
        let plan = self.plan(xq);
        match self.axes(&plan) {
            Some(axes) => axes.blocks(|js, cols| {
                for (m, &j) in js.iter().enumerate() {
                    v.col_as_slice_mut(j).copy_from_slice(block_col(&cols, m));
                }
            }),
            None => self.solve_factor(&plan, xq, v),
        }
    }

    /// [`Gp::posterior_factor_into`] by the triangular solve, whatever the points (`v` is
    /// n x |xq|).
    fn solve_factor(&self, plan: &CrossPlan, xq: &[[f64; 2]], v: &mut Mat<f64>) {
        for j in 0..xq.len() {
            self.cross_column(plan, xq, j, v.col_as_slice_mut(j));
        }
        solve_lower_triangular_in_place(self.chol.as_ref(), v.as_mut(), Par::Seq);
    }

    /// [`Gp::predict`] from the factor `v` of the same `xq` ([`Gp::posterior_factor`] or
    /// its cached form): mean = V^T L^-1 y, var = prior - sf2 |V e_j|^2, O(n |xq|) beside
    /// V. A query at a training point gets this form too, not [`Gp::predict`]'s closed one
    /// (the same value up to rounding).
    pub fn predict_from_factor(&self, xq: &[[f64; 2]], v: &Mat<f64>) -> Prediction {
        let h = self.report.hyper;
        let n = self.x.len();
        assert_eq!(
            (v.nrows(), v.ncols()),
            (n, xq.len()),
            "the factor is not of this GP and these queries"
        );
        let prior = if self.coincident_noise {
            h.sf2 + h.sn2
        } else {
            h.sf2
        };
        let mut w = Mat::<f64>::from_fn(n, 1, |i, _| self.y[i]);
        solve_lower_triangular_in_place(self.chol.as_ref(), w.as_mut(), Par::Seq);
        let w = w.col_as_slice(0);
        let (mut mean, mut var) = (Vec::with_capacity(xq.len()), Vec::with_capacity(xq.len()));
        for (j, q) in xq.iter().enumerate() {
            if !(q[0].is_finite() && q[1].is_finite()) {
                mean.push(f64::NAN);
                var.push(f64::NAN);
                continue;
            }
            let col = v.col_as_slice(j);
            mean.push(self.warp.back(dot(col, w)));
            var.push(non_negative(prior - h.sf2 * dot(col, col)));
        }
        Prediction {
            mean,
            var,
            sn2: if self.coincident_noise { 0.0 } else { h.sn2 },
            warp: self.warp,
        }
    }

    /// [`Gp::posterior_factor`] at `xq` through `cache`: when this GP has the kernel,
    /// length scale and noise ratio of the one before and its samples extend that one's
    /// (a planner holding its hyperparameters between refits, [`Refit`]), only the new
    /// samples' rows are solved, V_2 = L_22^-1 (C_2 - L_21 V_1): O(m n |xq|) for m new
    /// samples instead of O(n^2 |xq|); otherwise V is solved whole.
    ///
    /// [`Refit`]: crate::planner::Refit
    pub fn posterior_factor_cached<'c>(
        &self,
        xq: &[[f64; 2]],
        cache: &'c mut FactorCache,
    ) -> &'c Mat<f64> {
        let key = (
            self.kernel,
            self.coincident_noise,
            self.report.hyper.ell.to_bits(),
            self.ratio.to_bits(),
        );
        let (n0, n) = (cache.x.len(), self.x.len());
        let extends =
            cache.key == Some(key) && cache.xq == xq && n >= n0 && self.x[..n0] == cache.x[..];
        if !extends {
            self.posterior_factor_into(xq, &mut cache.v);
            cache.key = Some(key);
            cache.x = self.x.clone();
            cache.xq = xq.to_vec();
            return &cache.v;
        }
        let (m, q) = (n - n0, xq.len());
        if m == 0 {
            return &cache.v;
        }
        let ell = self.report.hyper.ell;
        let mut c2 = Mat::<f64>::from_fn(m, q, |i, j| {
            let d2 = sq_dist(self.x[n0 + i], xq[j]);
            let c = self.kernel.corr(d2, ell);
            if self.coincident_noise && d2 < COINCIDE_D2 {
                c + self.ratio
            } else {
                c
            }
        });
        let l = self.chol.as_ref();
        matmul(
            c2.as_mut(),
            Accum::Add,
            l.submatrix(n0, 0, m, n0),
            cache.v.as_ref(),
            -1.0,
            Par::Seq,
        );
        solve_lower_triangular_in_place(l.submatrix(n0, n0, m, m), c2.as_mut(), Par::Seq);
        // Rows are appended in place: room for twice as many, so that the old rows move
        // only when the capacity doubles.
        cache.v.reserve(n.next_power_of_two().max(64), q);
        cache.v.resize_with(n, q, |i, j| c2[(i - n0, j)]);
        cache.x.extend_from_slice(&self.x[n0..]);
        &cache.v
    }

    /// [`Gp::posterior_covariance_into`] from the factor `v` that
    /// [`Gp::posterior_factor`] gave for the same `xq`.
    pub fn posterior_covariance_from_factor(
        &self,
        xq: &[[f64; 2]],
        v: &Mat<f64>,
        cov: &mut Mat<f64>,
    ) {
        let h = self.report.hyper;
        let m = xq.len();
        assert_eq!(
            (v.nrows(), v.ncols()),
            (self.x.len(), m),
            "the factor is not of this GP and these queries"
        );
        if cov.nrows() != m || cov.ncols() != m {
            *cov = Mat::<f64>::zeros(m, m);
        }
        // The SE correlation factorises over the axes: on a grid of few distinct coordinates
        // per axis, two small tables of exponentials replace m^2 of them.
        let axis = |k: usize| -> Option<(Vec<f64>, Vec<usize>)> {
            let mut v: Vec<f64> = xq.iter().map(|p| p[k]).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            (v.len() * v.len() * 8 <= m * m).then(|| {
                let idx = xq
                    .iter()
                    .map(|p| v.partition_point(|&a| a < p[k]))
                    .collect();
                (v, idx)
            })
        };
        let se = self.kernel == Kernel::Se;
        let axes = if se { axis(0).zip(axis(1)) } else { None };
        // A Matern kernel on an exact lattice: one value per offset.
        let offsets = if se {
            None
        } else {
            Lattice::detect(xq).filter(|l| l.exact)
        };
        // The prior's lower triangle only: the product below updates only that, and the
        // mirror fills the rest.
        match (axes, offsets) {
            (_, Some(lat)) => {
                let mut t = OffsetTable::default();
                t.fill(&lat, self.kernel, h.ell);
                for j in 0..m {
                    let col = &mut cov.col_as_slice_mut(j)[j..];
                    for (i, c) in (j..).zip(col.iter_mut()) {
                        *c = h.sf2 * t.corr(lat.idx[i], lat.idx[j]);
                    }
                }
            }
            (Some(((vx, ix), (vy, iy))), None) => {
                let table = |v: &[f64]| -> Vec<f64> {
                    let w = v.len();
                    let mut t = vec![0.0; w * w];
                    for a in 0..w {
                        for b in 0..w {
                            let d = v[a] - v[b];
                            t[a * w + b] = (-0.5 * d * d / (h.ell * h.ell)).exp();
                        }
                    }
                    t
                };
                let (tx, ty) = (table(&vx), table(&vy));
                let (wx, wy) = (vx.len(), vy.len());
                for j in 0..m {
                    let col = &mut cov.col_as_slice_mut(j)[j..];
                    let (rx, ry) = (&tx[ix[j] * wx..][..wx], &ty[iy[j] * wy..][..wy]);
                    for (i, c) in (j..).zip(col.iter_mut()) {
                        *c = h.sf2 * (rx[ix[i]] * ry[iy[i]]);
                    }
                }
            }
            _ => {
                for j in 0..m {
                    let col = &mut cov.col_as_slice_mut(j)[j..];
                    for (i, c) in (j..).zip(col.iter_mut()) {
                        *c = h.sf2 * self.kernel.corr(sq_dist(xq[i], xq[j]), h.ell);
                    }
                }
            }
        }
        // V^T V is symmetric: form its lower triangle only, then mirror it.
        faer::linalg::matmul::triangular::matmul(
            cov.as_mut(),
            faer::linalg::matmul::triangular::BlockStructure::TriangularLower,
            faer::Accum::Add,
            v.transpose(),
            faer::linalg::matmul::triangular::BlockStructure::Rectangular,
            v.as_ref(),
            faer::linalg::matmul::triangular::BlockStructure::Rectangular,
            -h.sf2,
            Par::Seq,
        );
        crate::linalg::mirror_lower(cov);
    }

    /// Posterior mean only: skips the triangular solve that the variance needs (NaN at a
    /// query with a non-finite coordinate, as [`Gp::predict`]).
    pub fn predict_mean(&self, xq: &[[f64; 2]]) -> Vec<f64> {
        let plan = self.plan(xq);
        let mut col = vec![0.0; self.x.len()];
        (0..xq.len())
            .map(|j| {
                if !(xq[j][0].is_finite() && xq[j][1].is_finite()) {
                    return f64::NAN;
                }
                self.cross_column(&plan, xq, j, &mut col);
                self.warp.back(dot(&col, &self.alpha))
            })
            .collect()
    }
}

/// `v`, or 0 when rounding took it below zero; NaN stays NaN (f64::max would make it 0).
fn non_negative(v: f64) -> f64 {
    if v < 0.0 { 0.0 } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::{GpConfig, Hyper};

    #[test]
    fn posterior_covariance_has_the_predicted_variance_on_its_diagonal_and_is_symmetric() {
        let (x, y) = train();
        let gp = Gp::fit(&x, &y, &GpConfig::planner()).unwrap();
        let xq: Vec<[f64; 2]> = (0..30)
            .map(|i| [(i % 6) as f64 * 17.0, (i / 6) as f64 * 23.0])
            .collect();
        let cov = gp.posterior_covariance(&xq);
        let pred = gp.predict(&xq);
        for i in 0..xq.len() {
            let scale = pred.var[i].abs().max(1e-12);
            assert!(
                (cov[(i, i)] - pred.var[i]).abs() <= 1e-10 * scale.max(1.0),
                "{i}"
            );
            for j in 0..i {
                assert!((cov[(i, j)] - cov[(j, i)]).abs() <= 1e-12, "{i} {j}");
            }
        }
    }

    #[test]
    fn matern_predictions_and_covariance_on_the_grid_equal_a_dense_solve() {
        // Training cells and queries on the grid in metres take the offset tables; the
        // reference is sf2 (R_qq - R_qx (R + r I)^-1 R_xq) from the direct formula.
        use faer::linalg::solvers::Solve;
        let (x, y) = train();
        let xq: Vec<[f64; 2]> = (0..60)
            .map(|i| [((i * 7) % 41) as f64 * 10.0, ((i * 11) % 21) as f64 * 10.0])
            .collect();
        for kernel in [Kernel::Matern32, Kernel::Matern52] {
            let h = Hyper {
                ell: 48.0,
                sf2: 3.0,
                sn2: 0.2,
            };
            let gp = Gp::fit(
                &x,
                &y,
                &GpConfig {
                    kernel,
                    ..GpConfig::fixed(h)
                },
            )
            .unwrap();
            let r = h.sn2 / h.sf2;
            let k = |a: [f64; 2], b: [f64; 2]| kernel.corr(sq_dist(a, b), h.ell);
            let c = Mat::from_fn(x.len(), x.len(), |i, j| {
                k(x[i], x[j]) + if i == j { r } else { 0.0 }
            });
            let cq = Mat::from_fn(x.len(), xq.len(), |i, j| k(x[i], xq[j]));
            let w = c
                .as_ref()
                .llt(faer::Side::Lower)
                .unwrap()
                .solve(cq.as_ref());
            let ym = Mat::from_fn(x.len(), 1, |i, _| y[i]);
            let a = c
                .as_ref()
                .llt(faer::Side::Lower)
                .unwrap()
                .solve(ym.as_ref());
            let pred = gp.predict(&xq);
            let cov = gp.posterior_covariance(&xq);
            for j in 0..xq.len() {
                let mean: f64 = (0..x.len()).map(|i| cq[(i, j)] * a[(i, 0)]).sum();
                assert!((pred.mean[j] - mean).abs() < 1e-10, "{kernel:?} mean {j}");
                for i in 0..xq.len() {
                    let s: f64 = (0..x.len()).map(|t| cq[(t, i)] * w[(t, j)]).sum();
                    let want = h.sf2 * (k(xq[i], xq[j]) - s);
                    assert!((cov[(i, j)] - want).abs() < 1e-10, "{kernel:?} cov {i} {j}");
                }
                assert!(
                    (pred.var[j] - cov[(j, j)]).abs() < 1e-10,
                    "{kernel:?} var {j}"
                );
            }
        }
    }

    fn train() -> (Vec<[f64; 2]>, Vec<f64>) {
        let x: Vec<[f64; 2]> = (0..30)
            .map(|i| [((i * 13) % 41) as f64 * 10.0, ((i * 5) % 21) as f64 * 10.0])
            .collect();
        let y = x
            .iter()
            .map(|p| 5.0 + 3.0 * (p[0] / 70.0).sin() - 2.0 * (p[1] / 50.0).cos())
            .collect();
        (x, y)
    }

    /// Queries on the grid in metres, some at training points.
    fn grid_queries() -> Vec<[f64; 2]> {
        (0..80)
            .map(|i| [((i * 7) % 41) as f64 * 10.0, ((i * 3) % 21) as f64 * 10.0])
            .collect()
    }

    fn max_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
        let mut d: f64 = 0.0;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                d = d.max((a[(i, j)] - b[(i, j)]).abs());
            }
        }
        d
    }

    /// A mission-like case above [`AXES_MIN_QUERIES`]: `n` samples on a 61 x 41 grid of
    /// 10 m cells, clustered on a few rows and columns as along a vehicle's segments, and
    /// every cell as a query.
    fn axes_case(n: usize) -> (Gp, Vec<[f64; 2]>) {
        let (cols, rows) = (61usize, 41usize);
        let x: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let (c, r) = match i % 3 {
                    0 => ((i * 7) % cols, 5),
                    1 => (17, (i * 11) % rows),
                    _ => ((i * 29) % cols, (i * 13) % rows),
                };
                [c as f64 * 10.0, r as f64 * 10.0]
            })
            .collect();
        let y: Vec<f64> = x
            .iter()
            .map(|p| (p[0] / 90.0).sin() + 0.5 * (p[1] / 40.0).cos())
            .collect();
        let h = Hyper {
            ell: 55.0,
            sf2: 2.0,
            sn2: 2e-4,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let xq = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| [c as f64 * 10.0, r as f64 * 10.0]))
            .collect();
        (gp, xq)
    }

    #[test]
    fn the_factor_by_the_axes_equals_the_triangular_solve() {
        for n in [40, 300] {
            let (gp, xq) = axes_case(n);
            let plan = gp.plan(&xq);
            assert!(
                gp.axes(&plan).is_some(),
                "n {n}: the axes' form is not taken"
            );
            let mut solved = Mat::zeros(gp.x.len(), xq.len());
            gp.solve_factor(&plan, &xq, &mut solved);
            let d = max_diff(&gp.posterior_factor(&xq), &solved);
            assert!(d <= 1e-9, "n {n}: {d:e}");
            // Into a matrix of another shape (a waypoint before, with fewer samples).
            let mut v = Mat::from_fn(n / 2, xq.len() + 9, |i, j| (i + j) as f64);
            gp.posterior_factor_into(&xq, &mut v);
            assert_eq!(max_diff(&v, &gp.posterior_factor(&xq)), 0.0, "n {n}");
            let (a, b) = (gp.predict(&xq), gp.predict_from_factor(&xq, &solved));
            for j in 0..xq.len() {
                assert!((a.mean[j] - b.mean[j]).abs() <= 1e-9, "n {n} query {j}");
                assert!((a.var[j] - b.var[j]).abs() <= 1e-9, "n {n} query {j}");
            }
        }
    }

    #[test]
    fn the_axes_form_is_left_to_the_solve_where_it_does_not_hold_or_pay() {
        let (gp, xq) = axes_case(300);
        // Too few queries (the paper's grid keeps the solve), queries off the lattice,
        // GPML's coincident noise, a Matern kernel.
        assert!(gp.axes(&gp.plan(&xq[..AXES_MIN_QUERIES - 1])).is_none());
        let mut off = xq.clone();
        off[7][0] += 0.25;
        assert!(gp.axes(&gp.plan(&off)).is_none());
        let (x, y) = (gp.x.clone(), gp.y.clone());
        let h = gp.hyper();
        for cfg in [
            GpConfig {
                coincident_noise: true,
                ..GpConfig::fixed(h)
            },
            GpConfig {
                kernel: Kernel::Matern32,
                ..GpConfig::fixed(h)
            },
        ] {
            let other = Gp::fit(&x, &y, &cfg).unwrap();
            assert!(other.axes(&other.plan(&xq)).is_none(), "{cfg:?}");
        }
    }

    #[test]
    fn a_kept_factor_extended_by_new_samples_equals_the_factor_solved_whole() {
        let (x, y) = train();
        let xq = grid_queries();
        for coincident_noise in [false, true] {
            let h = Hyper {
                ell: 45.0,
                sf2: 2.0,
                sn2: 0.05,
            };
            let cfg = GpConfig {
                coincident_noise,
                ..GpConfig::fixed(h)
            };
            let mut cache = FactorCache::default();
            // Prefixes of the samples at held hyperparameters extend the factor; a new
            // length scale solves it whole again, and so does a sample set that is not an
            // extension (the first 12 after the first 20).
            let steps: [(usize, f64); 6] = [
                (5, 45.0),
                (6, 45.0),
                (12, 45.0),
                (20, 45.0),
                (30, 60.0),
                (12, 60.0),
            ];
            for (n, ell) in steps {
                let cfg = GpConfig {
                    init: Hyper { ell, ..h },
                    ..cfg
                };
                let gp = Gp::fit(&x[..n], &y[..n], &cfg).unwrap();
                let whole = gp.posterior_factor(&xq);
                let kept = gp.posterior_factor_cached(&xq, &mut cache);
                let d = max_diff(kept, &whole);
                assert!(
                    d <= 1e-10,
                    "n {n} ell {ell} noise {coincident_noise}: {d:e}"
                );
            }
        }
    }

    #[test]
    fn predictions_from_the_factor_equal_predict() {
        let (x, y) = train();
        let mut xq = grid_queries();
        xq.push([f64::NAN, 3.0]);
        for (coincident_noise, warp) in [
            (false, Warp::None),
            (true, Warp::None),
            (false, Warp::Log { offset: 1.0 }),
        ] {
            let cfg = GpConfig {
                coincident_noise,
                warp,
                ..GpConfig::planner()
            };
            let gp = Gp::fit(&x, &y, &cfg).unwrap();
            let v = gp.posterior_factor(&xq);
            let (a, b) = (gp.predict_from_factor(&xq, &v), gp.predict(&xq));
            assert_eq!((a.sn2, a.warp), (b.sn2, b.warp));
            for j in 0..xq.len() - 1 {
                let tol = 1e-9 * (1.0 + b.mean[j].abs());
                assert!((a.mean[j] - b.mean[j]).abs() <= tol, "{j}");
                assert!(
                    (a.var[j] - b.var[j]).abs() <= 1e-9 * (1.0 + b.var[j]),
                    "{j}"
                );
            }
            let last = xq.len() - 1;
            assert!(a.mean[last].is_nan() && a.var[last].is_nan());
        }
    }

    #[test]
    fn a_query_with_a_non_finite_coordinate_predicts_nan_not_the_prior() {
        let (x, y) = train();
        let h = Hyper {
            ell: 30.0,
            sf2: 10.0,
            sn2: 0.1,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let q = [
            [f64::INFINITY, 0.0],
            [5.0, f64::NAN],
            [10.0, 20.0],
            [f64::NEG_INFINITY, 1.0],
        ];
        let p = gp.predict(&q);
        let m = gp.predict_mean(&q);
        for j in [0, 1, 3] {
            assert!(
                p.mean[j].is_nan() && p.var[j].is_nan() && m[j].is_nan(),
                "query {j}"
            );
        }
        assert!(p.mean[2].is_finite() && p.var[2] >= 0.0 && p.var[2] < h.sf2);
        assert_eq!(m[2], p.mean[2]);
        assert!(non_negative(f64::NAN).is_nan());
        assert_eq!(non_negative(-1e-17), 0.0);
    }

    #[test]
    fn interpolates_with_tiny_noise() {
        let (x, y) = train();
        let h = Hyper {
            ell: 30.0,
            sf2: 10.0,
            sn2: 1e-9,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let p = gp.predict(&x);
        for ((m, v), t) in p.mean.iter().zip(&p.var).zip(&y) {
            assert!((m - t).abs() < 1e-6, "{m} vs {t}");
            assert!(*v < 1e-6 * h.sf2, "var {v}");
        }
        // predict_mean uses the general formula everywhere; predict takes the
        // training-point shortcut: both must agree.
        for (a, b) in gp.predict_mean(&x).iter().zip(&p.mean) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn far_from_data_reverts_to_prior() {
        let (x, y) = train();
        let h = Hyper {
            ell: 30.0,
            sf2: 4.0,
            sn2: 0.1,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let p = gp.predict(&[[1e5, -1e5], [-3e4, 2e4]]);
        for k in 0..2 {
            assert!(p.mean[k].abs() < 1e-12);
            assert!((p.var[k] - h.sf2).abs() < 1e-12);
        }
        assert_eq!(p.var_with_noise()[0], p.var[0] + h.sn2);
        // No queries: empty answers, not a panic.
        let empty = gp.predict(&[]);
        assert!(empty.mean.is_empty() && empty.var.is_empty());
        assert!(gp.predict_mean(&[]).is_empty());
    }

    #[test]
    fn symmetric_in_training_order_and_kernel() {
        let (x, y) = train();
        let h = Hyper {
            ell: 40.0,
            sf2: 4.0,
            sn2: 0.2,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let (xr, yr): (Vec<_>, Vec<_>) = x.iter().rev().zip(y.iter().rev()).unzip();
        let gr = Gp::fit(&xr, &yr, &GpConfig::fixed(h)).unwrap();
        let q = [[13.0, 17.0], [200.0, 100.0], [55.5, 190.0]];
        let (a, b) = (gp.predict(&q), gr.predict(&q));
        for k in 0..q.len() {
            assert!((a.mean[k] - b.mean[k]).abs() < 1e-10);
            assert!((a.var[k] - b.var[k]).abs() < 1e-10);
        }
        // A single point: mean and variance depend only on the distance to it.
        let one = Gp::fit(&[[100.0, 100.0]], &[2.0], &GpConfig::fixed(h)).unwrap();
        let p = one.predict(&[[130.0, 140.0], [70.0, 60.0], [140.0, 130.0]]);
        assert!((p.mean[0] - p.mean[1]).abs() < 1e-14 && (p.mean[0] - p.mean[2]).abs() < 1e-14);
        assert!((p.var[0] - p.var[1]).abs() < 1e-14);
    }

    #[test]
    fn lattice_and_off_lattice_queries_agree() {
        let (x, y) = train();
        let h = Hyper {
            ell: 40.0,
            sf2: 4.0,
            sn2: 0.2,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let grid: Vec<[f64; 2]> = (0..861)
            .map(|i| [(i % 41) as f64 * 10.0, (i / 41) as f64 * 10.0])
            .collect();
        let on = gp.predict(&grid);
        // Appending one off-lattice point forces the direct formula for all of them.
        let mut off = grid.clone();
        off.push([1.234, 5.678]);
        let direct = gp.predict(&off);
        for k in 0..grid.len() {
            assert!((on.mean[k] - direct.mean[k]).abs() < 1e-11);
            assert!((on.var[k] - direct.var[k]).abs() < 1e-11);
        }
    }

    #[test]
    fn degree_lattice_and_off_lattice_queries_agree() {
        // In lon/lat degrees the grid is a lattice only to rounding: the corrected tables
        // must give the direct formula's predictions.
        let (xm, y) = train();
        let x = crate::gp::in_degrees(&xm);
        let h = Hyper {
            ell: 4e-4,
            sf2: 4.0,
            sn2: 0.2,
        };
        let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
        let grid = crate::Grid::paper().all_coords(crate::CoordFrame::Deg);
        assert!(matches!(gp.plan(&grid), CrossPlan::Lattice(..)));
        let on = gp.predict(&grid);
        let mut off = grid.clone();
        off.push([-118.0, 34.0]);
        assert!(matches!(gp.plan(&off), CrossPlan::Direct));
        let direct = gp.predict(&off);
        for k in 0..grid.len() {
            assert!((on.mean[k] - direct.mean[k]).abs() < 1e-11);
            assert!((on.var[k] - direct.var[k]).abs() < 1e-11);
        }
    }

    #[test]
    fn coincident_noise_follows_gpml() {
        let (x, y) = train();
        let h = Hyper {
            ell: 40.0,
            sf2: 4.0,
            sn2: 0.5,
        };
        let mut cfg = GpConfig::fixed(h);
        let plain = Gp::fit(&x, &y, &cfg).unwrap();
        cfg.coincident_noise = true;
        let gpml = Gp::fit(&x, &y, &cfg).unwrap();
        let q = [x[3], [1.0, 2.0]];
        let (a, b) = (plain.predict(&q), gpml.predict(&q));
        // Away from data only the prior variance changes, by sn2.
        assert!((a.mean[1] - b.mean[1]).abs() < 1e-12);
        assert!((b.var[1] - (a.var[1] + h.sn2)).abs() < 1e-12);
        assert_eq!(b.sn2, 0.0);
        // At a training point with covNoise the mean moves towards the observation.
        assert!((b.mean[0] - y[3]).abs() < (a.mean[0] - y[3]).abs());
        // GPML: k* = K row, so fmu = y exactly there and fs2 = 0 when K is the full covariance.
        assert!((b.mean[0] - y[3]).abs() < 1e-9);
        assert!(b.var[0] < 1e-9);
    }
}
