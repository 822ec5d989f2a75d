//! The log marginal likelihood and its analytic gradient (Rasmussen & Williams 2006,
//! eqs. 2.30 and 5.9), computed in a reusable workspace so that the optimiser's
//! evaluation loop does not allocate.
//!
//! Everything is computed for the correlation form K = sf2 (R + r I) with r = sn2 / sf2:
//! one Cholesky of R + r I serves both the full three-parameter likelihood and the
//! profile likelihood in which sf2 takes its closed-form optimum y^T (R + r I)^-1 y / n.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Mat, Par};

use super::kernel::{
    Hyper, Kernel, Lattice, OffsetTable, PointTables, check_data, se_corrected, sq_dist,
};
use crate::linalg::{dot, mirror_lower, trace_of_square};
use crate::{Error, Result};

const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// How errors name the matrix the GP factors.
pub(crate) const GP_MATRIX: &str = "GP correlation matrix R + r I";

/// The LML for y^T (R + r I)^-1 y = `q`, log |R + r I| = `logdet` and signal variance
/// `sf2` (K = sf2 (R + r I)).
fn lml_at(n: usize, logdet: f64, q: f64, sf2: f64) -> f64 {
    let nf = n as f64;
    -0.5 * q / sf2 - 0.5 * (nf * sf2.ln() + logdet) - 0.5 * nf * LN_2PI
}

/// (R + r I)^-1 in full, C_1 = B / ell^2 in full, and their product: the Hessian's matrices.
struct HessianWork {
    inv_full: Mat<f64>,
    bt: Mat<f64>,
    m: Mat<f64>,
}

/// Sums over the data that the likelihood and its gradient are built from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Terms {
    /// log det(R + r I).
    pub logdet: f64,
    /// q = y^T a with a = (R + r I)^-1 y.
    pub q: f64,
    /// a^T a.
    pub a2: f64,
    /// tr((R + r I)^-1).
    pub t0: f64,
    /// tr((R + r I)^-1 B) with B = R o D, D the squared distances.
    pub tb: f64,
    /// a^T B a.
    pub aba: f64,
}

impl Terms {
    /// The full LML at (ell, sf2, sn2 = r sf2) and its gradient w.r.t. (ln sf2, ln ell, ln sn2).
    pub fn full(&self, n: usize, ell: f64, sf2: f64, r: f64) -> (f64, [f64; 3]) {
        let nf = n as f64;
        let lml = lml_at(n, self.logdet, self.q, sf2);
        let l2 = ell * ell;
        let g_sf2 = 0.5 * ((self.q - r * self.a2) / sf2 - (nf - r * self.t0));
        let g_ell = 0.5 * (self.aba / (sf2 * l2) - self.tb / l2);
        let g_sn2 = 0.5 * r * (self.a2 / sf2 - self.t0);
        (lml, [g_sf2, g_ell, g_sn2])
    }

    /// The closed-form optimal signal variance for this (ell, r).
    pub fn sf2_hat(&self, n: usize) -> f64 {
        self.q / n as f64
    }

    /// The profile LML (sf2 at its optimum) and its gradient w.r.t. (ln ell, ln r).
    /// The LML at the profiled signal variance, from the two terms a factorisation gives
    /// (no inverse needed): what a line search asks for.
    pub fn profile_value(n: usize, logdet: f64, q: f64) -> f64 {
        lml_at(n, logdet, q, q / n as f64)
    }

    pub fn profile(&self, n: usize, ell: f64, r: f64) -> (f64, [f64; 2]) {
        let (lml, g) = self.full(n, ell, self.sf2_hat(n), r);
        (lml, [g[1], g[2]])
    }
}

/// Training data, precomputed pair geometry, and the buffers one evaluation needs.
pub(crate) struct Workspace {
    /// Training points.
    pub x: Vec<[f64; 2]>,
    /// Training targets.
    pub y: Vec<f64>,
    /// The correlation function.
    pub kernel: Kernel,
    /// The lattice of the points, if they lie on one (for a Matern kernel, only an exact one).
    lattice: Option<Lattice>,
    tables: PointTables,
    offsets: OffsetTable,
    /// Squared distances (lower triangle used).
    d2: Mat<f64>,
    /// R + r I, then its Cholesky factor L (lower triangle).
    pub chol: Mat<f64>,
    /// B = ell^2 dR/d(ln ell) (lower triangle; R o D for SE).
    b: Mat<f64>,
    /// (R + r I)^-1 (lower triangle).
    inv: Mat<f64>,
    /// The Hessian's work matrices, made on its first use.
    hess: Option<HessianWork>,
    /// a = (R + r I)^-1 y.
    pub alpha: Mat<f64>,
    buf: MemBuffer,
}

impl Workspace {
    /// Validates the data and sets up the buffers for `n = x.len()` points.
    pub fn new(x: &[[f64; 2]], y: &[f64], kernel: Kernel) -> Result<Workspace> {
        check_data(x, y)?;
        let n = x.len();
        let d2 = Mat::from_fn(n, n, |i, j| if i >= j { sq_dist(x[i], x[j]) } else { 0.0 });
        let req = llt::factor::cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default())
            .or(llt::inverse::inverse_scratch::<f64>(n, Par::Seq))
            .or(llt::solve::solve_in_place_scratch::<f64>(n, 1, Par::Seq));
        Ok(Workspace {
            x: x.to_vec(),
            y: y.to_vec(),
            kernel,
            lattice: Lattice::detect(x).filter(|l| kernel == Kernel::Se || l.exact),
            tables: PointTables::new(),
            offsets: OffsetTable::default(),
            d2,
            chol: Mat::zeros(n, n),
            b: Mat::zeros(n, n),
            inv: Mat::zeros(n, n),
            hess: None,
            alpha: Mat::zeros(n, 1),
            buf: MemBuffer::new(req),
        })
    }

    /// The largest squared distance between two training points (0 for one point).
    pub fn max_sq_dist(&self) -> f64 {
        let n = self.n();
        (0..n)
            .flat_map(|j| self.d2.col_as_slice(j)[j..].iter().copied())
            .fold(0.0, f64::max)
    }

    /// Number of training points.
    pub fn n(&self) -> usize {
        self.x.len()
    }

    /// log |R + r I| and y^T (R + r I)^-1 y of the current factorisation: the profile LML
    /// without the inverse the gradient needs.
    pub fn value_terms(&self) -> (f64, f64) {
        let n = self.n();
        let logdet: f64 = 2.0 * (0..n).map(|i| self.chol[(i, i)].ln()).sum::<f64>();
        let a = self.alpha.col(0);
        let q: f64 = (0..n).map(|i| self.y[i] * a[i]).sum();
        (logdet, q)
    }

    /// The Hessian of f = -LML_profile / n in p = (ln ell, u), r = floor + e^u, at the current
    /// factorisation, after [`Workspace::terms`] (which leaves (R + r I)^-1 in the
    /// workspace). With C = R + r I, alpha = C^-1 y, q = y^T alpha and C_i = dC/dp_i
    /// (C_1 = R o D / ell^2 with D the squared distances, C_2 = e^u I):
    /// f_ij = (q_ij / q - q_i q_j / q^2) / 2 + (tr(C^-1 C_ij) - tr(C^-1 C_i C^-1 C_j)) / (2 n),
    /// q_i = -alpha^T C_i alpha, q_ij = 2 alpha^T C_i C^-1 C_j alpha - alpha^T C_ij alpha.
    /// One n^3 product (C^-1 C_1) on top of the gradient.
    pub fn profile_hessian(&mut self, t: &Terms, ell: f64, eu: f64) -> [[f64; 2]; 2] {
        let n = self.n();
        let mut hw = self.hess.take().unwrap_or_else(|| HessianWork {
            inv_full: Mat::zeros(n, n),
            bt: Mat::zeros(n, n),
            m: Mat::zeros(n, n),
        });
        let h = self.hessian_with(&mut hw, t, ell, eu);
        self.hess = Some(hw);
        h
    }

    fn hessian_with(&self, hw: &mut HessianWork, t: &Terms, ell: f64, eu: f64) -> [[f64; 2]; 2] {
        let n = self.n();
        let l2 = ell * ell;
        // Full symmetric copies of the lower triangles of C^-1 and of C_1 = B / ell^2.
        for j in 0..n {
            let (src_i, src_b) = (self.inv.col_as_slice(j), self.b.col_as_slice(j));
            let dst_i = &mut hw.inv_full.col_as_slice_mut(j)[j..];
            dst_i.copy_from_slice(&src_i[j..]);
            let dst_b = &mut hw.bt.col_as_slice_mut(j)[j..];
            dst_b[0] = 0.0;
            for (d, s) in dst_b[1..].iter_mut().zip(&src_b[j + 1..]) {
                *d = s / l2;
            }
        }
        mirror_lower(&mut hw.inv_full);
        mirror_lower(&mut hw.bt);
        let a = self.alpha.col_as_slice(0);
        // v = C_1 alpha, w = C^-1 alpha, and the R o D^2 / ell^4 part of C_11 = R o D~^2 - 2 C_1
        // (b = R o D, so R o D^2 / ell^4 = b o D / ell^4; symmetric: twice the lower half).
        let v: Vec<f64> = (0..n).map(|j| dot(hw.bt.col_as_slice(j), a)).collect();
        let w: Vec<f64> = (0..n)
            .map(|j| dot(hw.inv_full.col_as_slice(j), a))
            .collect();
        let inv_v: Vec<f64> = (0..n)
            .map(|j| dot(hw.inv_full.col_as_slice(j), &v))
            .collect();
        // alpha^T C_11 alpha and tr(C^-1 C_11), C_11 = d^2 R / d(ln ell)^2 (zero diagonal).
        let (mut a_c11_a, mut tr_inv_c11) = (0.0, 0.0);
        let mut c = vec![0.0; n];
        for j in 0..n {
            let (b, d2) = (
                &self.b.col_as_slice(j)[j + 1..],
                &self.d2.col_as_slice(j)[j + 1..],
            );
            let c = &mut c[..b.len()];
            if self.kernel == Kernel::Se {
                for ((c, b), d) in c.iter_mut().zip(b).zip(d2) {
                    *c = b * d;
                }
            } else {
                for (c, &d) in c.iter_mut().zip(d2) {
                    *c = self.kernel.c11(d, ell);
                }
            }
            let inv = &hw.inv_full.col_as_slice(j)[j + 1..];
            a_c11_a += 2.0 * a[j] * dot(&a[j + 1..], c);
            tr_inv_c11 += 2.0 * dot(inv, c);
        }
        if self.kernel == Kernel::Se {
            // C_11 = R o D^2 / ell^4 - 2 C_1: the sums so far are of the first part.
            let l4 = l2 * l2;
            a_c11_a = a_c11_a / l4 - 2.0 * (t.aba / l2);
            tr_inv_c11 = tr_inv_c11 / l4 - 2.0 * t.tb / l2;
        }
        faer::linalg::matmul::matmul(
            hw.m.as_mut(),
            faer::Accum::Replace,
            hw.inv_full.as_ref(),
            hw.bt.as_ref(),
            1.0,
            Par::Seq,
        );
        // tr(C^-1 M) = sum of C^-1 o M (C^-1 symmetric); tr(M M) needs M's transpose.
        let (mut tr_im, mut tr_ii) = (0.0, 0.0);
        for j in 0..n {
            let (mc, ic) = (hw.m.col_as_slice(j), hw.inv_full.col_as_slice(j));
            tr_im += dot(mc, ic);
            tr_ii += dot(ic, ic);
        }
        let tr_mm = trace_of_square(&hw.m);
        let vinv_v = dot(&v, &inv_v);
        let w_v = dot(&w, &v);
        let a_w = dot(a, &w);
        let (q, nf, e) = (t.q, n as f64, eu);
        let aba = t.aba / l2;
        let (q1, q2) = (-aba, -e * t.a2);
        let q11 = 2.0 * vinv_v - a_c11_a;
        let q12 = 2.0 * e * w_v;
        let q22 = 2.0 * e * e * a_w - e * t.a2;
        let t11 = tr_inv_c11 - tr_mm;
        let t12 = -e * tr_im;
        let t22 = e * t.t0 - e * e * tr_ii;
        let h = |qij: f64, qi: f64, qj: f64, tij: f64| {
            0.5 * (qij / q - qi * qj / (q * q)) + tij / (2.0 * nf)
        };
        let h12 = h(q12, q1, q2, t12);
        [[h(q11, q1, q1, t11), h12], [h12, h(q22, q2, q2, t22)]]
    }

    /// True when the lattice fast path is in use.
    #[cfg(test)]
    pub fn on_lattice(&self) -> bool {
        self.lattice.is_some()
    }

    /// Forms R + (r + jitter) I and B, and factors the former. `Err` if not positive definite.
    pub fn factor(&mut self, ell: f64, r: f64, jitter: f64) -> Result<()> {
        let n = self.n();
        let diag = 1.0 + r + jitter;
        if let (Some(lat), false) = (&self.lattice, self.kernel == Kernel::Se) {
            self.offsets.fill(lat, self.kernel, ell);
            for j in 0..n {
                self.chol[(j, j)] = diag;
                self.b[(j, j)] = 0.0;
                let qj = lat.idx[j];
                for i in j + 1..n {
                    self.chol[(i, j)] = self.offsets.corr(lat.idx[i], qj);
                    self.b[(i, j)] = self.offsets.b(lat.idx[i], qj);
                }
            }
        } else if let Some(lat) = &self.lattice {
            self.tables.fill(lat, &lat.idx, ell);
            let inv_2l2 = 0.5 / (ell * ell);
            for j in 0..n {
                let col = &mut self.chol.col_as_slice_mut(j)[j..];
                col[0] = diag;
                self.tables.column(lat.idx[j], j + 1, &mut col[1..]);
                let dcol = &self.d2.col_as_slice(j)[j + 1..];
                if !lat.exact {
                    let (qj, rest) = (lat.idx[j], &lat.idx[j + 1..]);
                    for ((c, &d), &qi) in col[1..].iter_mut().zip(dcol).zip(rest) {
                        *c = se_corrected(*c, d, lat.d2(qi, qj), inv_2l2);
                    }
                }
                let rcol = &col[1..];
                let bcol = &mut self.b.col_as_slice_mut(j)[j + 1..];
                for ((b, r), d) in bcol.iter_mut().zip(rcol).zip(dcol) {
                    *b = r * d;
                }
            }
        } else {
            for j in 0..n {
                self.chol[(j, j)] = diag;
                self.b[(j, j)] = 0.0;
                for i in j + 1..n {
                    let (k, b) = self.kernel.corr_b(self.d2[(i, j)], ell);
                    self.chol[(i, j)] = k;
                    self.b[(i, j)] = b;
                }
            }
        }
        let stack = MemStack::new(&mut self.buf);
        llt::factor::cholesky_in_place(
            self.chol.as_mut(),
            Default::default(),
            Par::Seq,
            stack,
            Default::default(),
        )
        .map_err(|e| {
            let llt::factor::LltError::NonPositivePivot { index } = e;
            Error::NotPositiveDefinite {
                matrix: GP_MATRIX,
                size: n,
                jitter_tried: vec![jitter],
                pivot: Some(index),
            }
        })?;
        for i in 0..n {
            self.alpha[(i, 0)] = self.y[i];
        }
        let stack = MemStack::new(&mut self.buf);
        llt::solve::solve_in_place(self.chol.as_ref(), self.alpha.as_mut(), Par::Seq, stack);
        Ok(())
    }

    /// After [`terms`](Self::terms): the diagonal of (R + r I)^-1.
    pub fn inv_diag(&self) -> Vec<f64> {
        (0..self.n()).map(|i| self.inv[(i, i)]).collect()
    }

    /// After [`factor`](Self::factor): the sums the likelihood and gradient need.
    pub fn terms(&mut self) -> Terms {
        let n = self.n();
        let (logdet, q) = self.value_terms();
        let a = self.alpha.col_as_slice(0);
        let a2 = dot(a, a);
        let stack = MemStack::new(&mut self.buf);
        llt::inverse::inverse(self.inv.as_mut(), self.chol.as_ref(), Par::Seq, stack);
        let mut t0 = 0.0;
        let mut tb = 0.0;
        let mut aba = 0.0;
        for j in 0..n {
            let (inv_col, b_col) = (self.inv.col_as_slice(j), self.b.col_as_slice(j));
            t0 += inv_col[j];
            let b_below = &b_col[j + 1..];
            tb += 2.0 * dot(&inv_col[j + 1..], b_below);
            aba += 2.0 * a[j] * dot(&a[j + 1..], b_below);
        }
        Terms {
            logdet,
            q,
            a2,
            t0,
            tb,
            aba,
        }
    }
}

/// The log marginal likelihood of `y` at `x` under hyperparameters `h`, and its gradient
/// w.r.t. (ln sf2, ln ell, ln sn2) — scikit-learn's theta order for
/// `ConstantKernel * RBF + WhiteKernel` (`Matern` in place of `RBF` for those kernels).
pub fn log_marginal_likelihood(
    x: &[[f64; 2]],
    y: &[f64],
    h: &Hyper,
    kernel: Kernel,
) -> Result<(f64, [f64; 3])> {
    h.check()?;
    let mut ws = Workspace::new(x, y, kernel)?;
    let r = h.sn2 / h.sf2;
    ws.factor(h.ell, r, 0.0)?;
    let t = ws.terms();
    Ok(t.full(ws.n(), h.ell, h.sf2, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, jiggle: bool) -> (Vec<[f64; 2]>, Vec<f64>) {
        let x: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let c = (i * 7) % 41;
                let r = (i * 3) % 21;
                let off = if jiggle { 0.37 * i as f64 } else { 0.0 };
                [c as f64 * 10.0 + off, r as f64 * 10.0]
            })
            .collect();
        let y = x
            .iter()
            .map(|p| 3.0 + (p[0] / 60.0).sin() * 4.0 + (p[1] / 45.0).cos() * 2.0)
            .collect();
        (x, y)
    }

    const KERNELS: [Kernel; 3] = [Kernel::Se, Kernel::Matern32, Kernel::Matern52];

    fn check_fd(x: &[[f64; 2]], y: &[f64], h: Hyper, kernel: Kernel) {
        let (_, g) = log_marginal_likelihood(x, y, &h, kernel).unwrap();
        let theta = [h.sf2.ln(), h.ell.ln(), h.sn2.ln()];
        let at = |t: [f64; 3]| {
            let h = Hyper {
                sf2: t[0].exp(),
                ell: t[1].exp(),
                sn2: t[2].exp(),
            };
            log_marginal_likelihood(x, y, &h, kernel).unwrap().0
        };
        for k in 0..3 {
            let e = 1e-5;
            let mut tp = theta;
            let mut tm = theta;
            tp[k] += e;
            tm[k] -= e;
            let fd = (at(tp) - at(tm)) / (2.0 * e);
            let tol = 1e-6 * (1.0 + g[k].abs());
            assert!(
                (fd - g[k]).abs() < tol,
                "{kernel:?} component {k}: analytic {} fd {fd}",
                g[k]
            );
        }
    }

    /// The profile objective's gradient and Hessian in (ln ell, u), r = floor + e^u.
    fn profile_at(ws: &mut Workspace, p: [f64; 2], floor: f64) -> ([f64; 2], [[f64; 2]; 2]) {
        let (ell, eu) = (p[0].exp(), p[1].exp());
        let r = floor + eu;
        ws.factor(ell, r, 0.0).unwrap();
        let t = ws.terms();
        let n = ws.n();
        let (_, g) = t.profile(n, ell, r);
        let nf = n as f64;
        let grad = [-g[0] / nf, -g[1] * (eu / r) / nf];
        (grad, ws.profile_hessian(&t, ell, eu))
    }

    #[test]
    fn profile_hessian_matches_finite_differences_of_the_gradient() {
        let cases = [
            (false, [55f64.ln(), -2.0]),
            (true, [30f64.ln(), -5.0]),
            (false, [120f64.ln(), 0.5]),
        ];
        for (kernel, (jiggle, p)) in KERNELS
            .into_iter()
            .flat_map(|k| cases.into_iter().map(move |c| (k, c)))
        {
            let (x, y) = data(40, jiggle);
            let mut ws = Workspace::new(&x, &y, kernel).unwrap();
            let floor = 1e-6;
            let (_, h) = profile_at(&mut ws, p, floor);
            for k in 0..2 {
                let e = 1e-5;
                let (mut pp, mut pm) = (p, p);
                pp[k] += e;
                pm[k] -= e;
                let (gp, _) = profile_at(&mut ws, pp, floor);
                let (gm, _) = profile_at(&mut ws, pm, floor);
                for i in 0..2 {
                    let fd = (gp[i] - gm[i]) / (2.0 * e);
                    let tol = 1e-6 * (1.0 + h[i][k].abs());
                    assert!(
                        (fd - h[i][k]).abs() < tol,
                        "{kernel:?} H[{i}][{k}] = {} vs fd {fd} at {p:?}",
                        h[i][k]
                    );
                }
            }
        }
    }

    #[test]
    fn gradient_matches_finite_differences() {
        for (kernel, jiggle) in KERNELS.into_iter().flat_map(|k| [(k, false), (k, true)]) {
            let (x, y) = data(40, jiggle);
            check_fd(
                &x,
                &y,
                Hyper {
                    ell: 55.0,
                    sf2: 20.0,
                    sn2: 0.135,
                },
                kernel,
            );
            check_fd(
                &x,
                &y,
                Hyper {
                    ell: 23.0,
                    sf2: 2.7,
                    sn2: 7.5,
                },
                kernel,
            );
        }
    }

    #[test]
    fn profile_gradient_matches_finite_differences() {
        let (x, y) = data(30, false);
        let mut ws = Workspace::new(&x, &y, Kernel::Se).unwrap();
        let at = |ws: &mut Workspace, le: f64, lr: f64| {
            ws.factor(le.exp(), lr.exp(), 0.0).unwrap();
            ws.terms().profile(30, le.exp(), lr.exp())
        };
        let (le, lr) = (60f64.ln(), 0.01f64.ln());
        let (_, g) = at(&mut ws, le, lr);
        let e = 1e-5;
        let fd0 = (at(&mut ws, le + e, lr).0 - at(&mut ws, le - e, lr).0) / (2.0 * e);
        let fd1 = (at(&mut ws, le, lr + e).0 - at(&mut ws, le, lr - e).0) / (2.0 * e);
        assert!(
            (fd0 - g[0]).abs() < 1e-6 * (1.0 + g[0].abs()),
            "{fd0} vs {}",
            g[0]
        );
        assert!(
            (fd1 - g[1]).abs() < 1e-6 * (1.0 + g[1].abs()),
            "{fd1} vs {}",
            g[1]
        );
    }

    #[test]
    fn profile_equals_full_at_optimal_signal_variance() {
        let (x, y) = data(25, true);
        let mut ws = Workspace::new(&x, &y, Kernel::Se).unwrap();
        ws.factor(40.0, 0.05, 0.0).unwrap();
        let t = ws.terms();
        let s = t.sf2_hat(25);
        let (lp, _) = t.profile(25, 40.0, 0.05);
        let h = Hyper {
            ell: 40.0,
            sf2: s,
            sn2: 0.05 * s,
        };
        let (lf, g) = log_marginal_likelihood(&x, &y, &h, Kernel::Se).unwrap();
        assert!((lp - lf).abs() < 1e-10 * lf.abs());
        // At the optimal scale the derivative along ln sf2 with r fixed vanishes.
        assert!((g[0] + g[2]).abs() < 1e-9);
    }

    /// The likelihood terms two paths must agree on, side by side.
    fn term_pairs(a: &Terms, b: &Terms) -> [(f64, f64); 4] {
        [
            (a.logdet, b.logdet),
            (a.q, b.q),
            (a.tb, b.tb),
            (a.aba, b.aba),
        ]
    }

    #[test]
    fn lattice_and_direct_paths_agree_for_every_kernel() {
        let (x, y) = data(50, false);
        for kernel in KERNELS {
            let mut lat = Workspace::new(&x, &y, kernel).unwrap();
            assert!(lat.on_lattice());
            let mut direct = Workspace::new(&x, &y, kernel).unwrap();
            direct.lattice = None;
            lat.factor(37.0, 0.02, 0.0).unwrap();
            direct.factor(37.0, 0.02, 0.0).unwrap();
            let (a, b) = (lat.terms(), direct.terms());
            for (u, v) in term_pairs(&a, &b) {
                assert!(
                    (u - v).abs() <= 1e-10 * v.abs().max(1.0),
                    "{kernel:?}: {u} vs {v}"
                );
            }
        }
    }

    #[test]
    fn a_matern_kernel_keeps_only_an_exact_lattice() {
        let (xm, y) = data(20, false);
        assert!(
            !Workspace::new(&crate::gp::in_degrees(&xm), &y, Kernel::Matern32)
                .unwrap()
                .on_lattice()
        );
        assert!(
            Workspace::new(&xm, &y, Kernel::Matern52)
                .unwrap()
                .on_lattice()
        );
    }

    #[test]
    fn degree_lattice_takes_the_tables_and_agrees_with_the_direct_path() {
        // The study grid in lon/lat degrees is a lattice only to rounding: the tables are
        // corrected to the actual distances and must reproduce the direct formula.
        let (xm, y) = data(50, false);
        let x = crate::gp::in_degrees(&xm);
        let mut lat = Workspace::new(&x, &y, Kernel::Se).unwrap();
        assert!(lat.on_lattice());
        assert!(!lat.lattice.as_ref().unwrap().exact);
        let mut direct = Workspace::new(&x, &y, Kernel::Se).unwrap();
        direct.lattice = None;
        let mut worst: f64 = 0.0;
        for (ell, r) in [(4e-4, 0.02), (1e-4, 0.5), (2e-3, 1e-3)] {
            lat.factor(ell, r, 0.0).unwrap();
            direct.factor(ell, r, 0.0).unwrap();
            let (a, b) = (lat.terms(), direct.terms());
            for (u, v) in term_pairs(&a, &b) {
                let gap = (u - v).abs() / v.abs().max(1.0);
                worst = worst.max(gap);
                assert!(gap <= 1e-10, "ell {ell}: {u} vs {v}");
            }
        }
        println!("degree lattice vs direct: worst relative gap {worst:.2e}");
    }

    #[test]
    fn duplicate_point_without_noise_is_not_positive_definite_with_size_jitter_and_pivot() {
        // A revisited cell: x[2] == x[0]. With sn2 / sf2 below the rounding of the unit
        // diagonal, rows 0 and 2 of R + r I are equal and the third pivot is exactly 0.
        let x = [[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]];
        let y = [1.0, 2.0, 1.5];
        for lattice in [true, false] {
            let mut ws = Workspace::new(&x, &y, Kernel::Se).unwrap();
            assert!(ws.on_lattice());
            if !lattice {
                ws.lattice = None;
            }
            let err = ws.factor(30.0, 1e-300, 0.0).unwrap_err();
            match &err {
                Error::NotPositiveDefinite {
                    matrix,
                    size,
                    jitter_tried,
                    pivot,
                } => {
                    assert_eq!(*matrix, GP_MATRIX);
                    assert_eq!(
                        (*size, jitter_tried.as_slice(), *pivot),
                        (3, &[0.0][..], Some(2))
                    );
                }
                other => panic!("lattice {lattice}: {other:?}"),
            }
            assert_eq!(
                err.to_string(),
                "GP correlation matrix R + r I (3x3) is not positive definite: \
                 Cholesky pivot 2 not positive with relative jitter 0e0"
            );
            // The smallest jitter of the fit's ladder is enough.
            ws.factor(30.0, 1e-300, 1e-10).unwrap();
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let h = Hyper {
            ell: 1.0,
            sf2: 1.0,
            sn2: 0.1,
        };
        assert!(log_marginal_likelihood(&[], &[], &h, Kernel::Se).is_err());
        assert!(log_marginal_likelihood(&[[0.0, 0.0]], &[1.0, 2.0], &h, Kernel::Se).is_err());
        assert!(log_marginal_likelihood(&[[f64::NAN, 0.0]], &[1.0], &h, Kernel::Se).is_err());
        assert!(log_marginal_likelihood(&[[0.0, 0.0]], &[f64::INFINITY], &h, Kernel::Se).is_err());
        let bad = Hyper { sn2: -1.0, ..h };
        assert!(log_marginal_likelihood(&[[0.0, 0.0]], &[1.0], &bad, Kernel::Se).is_err());
    }
}
