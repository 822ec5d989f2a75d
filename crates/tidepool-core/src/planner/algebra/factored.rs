//! Sigma and Sigma^2 over a grid too large to hold either (20,301 cells: 3.3 GB each), entry
//! by entry, for the cells a waypoint's candidates touch. With S = Sigma / sf2 =
//! R - C^T (LL^T)^-1 C (C = R(x, .), L L^T = R_xx + r I), the SE correlation separable over
//! the axes, v_c = L^-1 C e_c, p_c = L^-1 (R^2)(x, c) and u_c = L^-1 W L^-T v_c with
//! W = (R^2)(x, x):
//!
//!   S_ij   = R_ij - v_i . v_j,
//!   S^2_ij = (R^2)_ij - p_i . v_j - v_i . p_j + v_i . u_j,
//!
//! R^2 = R_rows^2 (x) R_cols^2 summing over the grid's cells, and R(x, .), (R^2)(x, .) as
//! products of the samples' correlations with the grid's rows and columns. The vectors are
//! formed in batches (triangular solves and products of n x |batch| blocks): O(n^2) per
//! touched cell, nothing of order n |grid| or |grid|^2.

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Mat, MatRef, Par};

use super::kronecker::AxisCorrelations;
use crate::gp::{Gp, Kernel};
use crate::linalg::dot;
use crate::{GRID_UNITS_PER_CELL, Grid};

/// The vectors of the cells touched so far at one waypoint (see the module documentation).
#[derive(Debug, Clone)]
pub(crate) struct Local<'g> {
    cols: usize,
    sf2: f64,
    axes: AxisCorrelations,
    squared: AxisCorrelations,
    /// Each sample's correlation with each grid row and column (n x rows, n x cols).
    ay: Mat<f64>,
    ax: Mat<f64>,
    /// The same summed against the axes' correlations: (R^2)(x, c) = by[x, row] bx[x, col].
    by: Mat<f64>,
    bx: Mat<f64>,
    /// W = (R^2)(x, x).
    w: Mat<f64>,
    /// The GP's Cholesky factor L.
    l: MatRef<'g, f64>,
    /// Each grid cell's column in `v`, `p` and `u` (`u32::MAX`: not formed).
    slot: Vec<u32>,
    v: Vec<f64>,
    p: Vec<f64>,
    u: Vec<f64>,
}

impl<'g> Local<'g> {
    /// Nothing formed yet, for `gp` (the SE kernel, samples anywhere) on `grid`.
    pub(crate) fn new(grid: &Grid, gp: &'g Gp) -> Local<'g> {
        debug_assert_eq!(gp.kernel, Kernel::Se);
        let h = gp.hyper();
        let axes = AxisCorrelations::se(grid, h.ell);
        let squared = AxisCorrelations {
            cols: &axes.cols * &axes.cols,
            rows: &axes.rows * &axes.rows,
        };
        let n = gp.x.len();
        let corr = |d: f64| Kernel::Se.corr(d * d, h.ell);
        let ax = Mat::from_fn(n, grid.cols(), |i, c| {
            corr(gp.x[i][0] - c as f64 * GRID_UNITS_PER_CELL)
        });
        let ay = Mat::from_fn(n, grid.rows(), |i, r| {
            corr(gp.x[i][1] - r as f64 * GRID_UNITS_PER_CELL)
        });
        let (bx, by) = (&ax * &axes.cols, &ay * &axes.rows);
        let (wx, wy) = (&ax * ax.transpose(), &ay * ay.transpose());
        let w = Mat::from_fn(n, n, |i, j| wx[(i, j)] * wy[(i, j)]);
        Local {
            cols: grid.cols(),
            sf2: h.sf2,
            axes,
            squared,
            ay,
            ax,
            by,
            bx,
            w,
            l: gp.chol.as_ref(),
            slot: vec![u32::MAX; grid.len()],
            v: Vec::new(),
            p: Vec::new(),
            u: Vec::new(),
        }
    }

    fn n(&self) -> usize {
        self.l.nrows()
    }

    /// Forms the vectors of every cell of `cells` not formed yet, in one batch.
    pub(crate) fn ensure(&mut self, cells: impl IntoIterator<Item = usize>) {
        let mut new: Vec<usize> = Vec::new();
        for c in cells {
            if self.slot[c] == u32::MAX {
                self.slot[c] = u32::MAX - 1;
                new.push(c);
            }
        }
        if new.is_empty() {
            return;
        }
        let (n, k, cols) = (self.n(), new.len(), self.cols);
        let at = |c: usize| (c / cols, c % cols);
        let mut v = Mat::from_fn(n, k, |x, t| {
            let (r, c) = at(new[t]);
            self.ay[(x, r)] * self.ax[(x, c)]
        });
        let mut p = Mat::from_fn(n, k, |x, t| {
            let (r, c) = at(new[t]);
            self.by[(x, r)] * self.bx[(x, c)]
        });
        let l = self.l;
        solve_lower_triangular_in_place(l, v.as_mut(), Par::Seq);
        solve_lower_triangular_in_place(l, p.as_mut(), Par::Seq);
        // u = L^-1 W L^-T v.
        let mut z = v.clone();
        solve_upper_triangular_in_place(l.transpose(), z.as_mut(), Par::Seq);
        let mut u = Mat::<f64>::zeros(n, k);
        matmul(u.as_mut(), Accum::Replace, &self.w, &z, 1.0, Par::Seq);
        solve_lower_triangular_in_place(l, u.as_mut(), Par::Seq);
        let first = self.v.len() / n.max(1);
        for (t, &c) in new.iter().enumerate() {
            self.slot[c] = (first + t) as u32;
            self.v.extend_from_slice(v.col_as_slice(t));
            self.p.extend_from_slice(p.col_as_slice(t));
            self.u.extend_from_slice(u.col_as_slice(t));
        }
    }

    #[inline(always)]
    fn col<'a>(&self, of: &'a [f64], c: usize) -> &'a [f64] {
        let n = self.n();
        let s = self.slot[c] as usize;
        debug_assert!(s < u32::MAX as usize - 1, "cell {c} not formed");
        &of[s * n..(s + 1) * n]
    }

    /// R_ij from the axes (`a` the axes or their squares).
    #[inline(always)]
    fn kron(&self, a: &AxisCorrelations, i: usize, j: usize) -> f64 {
        let (ri, ci, rj, cj) = (i / self.cols, i % self.cols, j / self.cols, j % self.cols);
        a.rows[(ri, rj)] * a.cols[(ci, cj)]
    }

    /// Sigma_ij, for cells already formed.
    #[inline(always)]
    pub(crate) fn cov(&self, i: usize, j: usize) -> f64 {
        let (vi, vj) = (self.col(&self.v, i), self.col(&self.v, j));
        self.sf2 * (self.kron(&self.axes, i, j) - dot(vi, vj))
    }

    /// (Sigma^2)_ij, for cells already formed.
    #[inline(always)]
    pub(crate) fn square(&self, i: usize, j: usize) -> f64 {
        let (vi, vj) = (self.col(&self.v, i), self.col(&self.v, j));
        let (pi, pj) = (self.col(&self.p, i), self.col(&self.p, j));
        let uj = self.col(&self.u, j);
        let s = self.kron(&self.squared, i, j) - dot(pi, vj) - dot(vi, pj) + dot(vi, uj);
        self.sf2 * self.sf2 * s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CoordFrame;
    use crate::gp::{GpConfig, Hyper};

    /// The entries equal Sigma and Sigma^2 formed whole, for samples on the grid's cells and
    /// off them, the cells formed in two batches.
    #[test]
    fn entries_from_the_samples_vectors_equal_sigma_and_its_square_formed_whole() {
        let grid = Grid::new(9, 6, 10.0, -118.5, 34.086).unwrap();
        let coords = grid.all_coords(CoordFrame::Grid);
        let on: Vec<[f64; 2]> = (0..20).map(|k| coords[(k * 7 + 3) % grid.len()]).collect();
        let off: Vec<[f64; 2]> = on.iter().map(|p| [p[0] + 3.7, p[1] - 2.1]).collect();
        for x in [on, off] {
            let y: Vec<f64> = x
                .iter()
                .map(|p| (p[0] / 30.0).sin() + p[1] / 50.0)
                .collect();
            let h = Hyper {
                ell: 25.0,
                sf2: 1.7,
                sn2: 0.04,
            };
            let gp = Gp::fit(&x, &y, &GpConfig::fixed(h)).unwrap();
            let mut local = Local::new(&grid, &gp);
            local.ensure((0..grid.len()).filter(|i| i % 3 == 0));
            local.ensure(0..grid.len());
            let sigma = gp.posterior_covariance(&coords);
            let square = &sigma * &sigma;
            for i in 0..grid.len() {
                for j in 0..grid.len() {
                    let (a, b) = (local.cov(i, j), sigma[(i, j)]);
                    assert!((a - b).abs() <= 1e-10, "Sigma {i} {j}: {a} {b}");
                    let (a, b) = (local.square(i, j), square[(i, j)]);
                    assert!((a - b).abs() <= 1e-9, "Sigma^2 {i} {j}: {a} {b}");
                }
            }
        }
    }
}
