//! The SE correlation of a grid's cells (cell i = row * cols + col) is the Kronecker product
//! R = R_rows (x) R_cols of its rows' and its columns' correlations, so products by R and
//! the inverse of sf2 R + sn2 I follow from the two small axis matrices instead of
//! order-|grid| ones: `variance_rate` forms Sigma^2 by them ([`square_on_grid`]), `mi` the
//! precision of the unrevealed cells ([`GridInverse`]).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use super::{pair_count, pair_index};
use crate::gp::{Gp, Kernel};
use crate::{GRID_UNITS_PER_CELL, Grid};

/// The SE correlation between the `n` cells of one grid axis, `spacing` m apart, at length
/// scale `ell`.
pub(crate) fn se_axis_correlation(n: usize, spacing: f64, ell: f64) -> Mat<f64> {
    Mat::from_fn(n, n, |i, j| {
        let d = (i as f64 - j as f64) * spacing;
        Kernel::Se.corr(d * d, ell)
    })
}

/// The SE correlations along a grid's two axes, whose Kronecker product R = rows (x) cols
/// is the correlation of the grid's cells.
#[derive(Debug, Clone)]
pub(crate) struct AxisCorrelations {
    /// Between the columns (cells along x).
    pub(crate) cols: Mat<f64>,
    /// Between the rows (cells along y).
    pub(crate) rows: Mat<f64>,
}

impl AxisCorrelations {
    /// The axes' SE correlations on `grid` at length scale `ell`.
    pub(crate) fn se(grid: &Grid, ell: f64) -> AxisCorrelations {
        AxisCorrelations {
            cols: se_axis_correlation(grid.cols(), GRID_UNITS_PER_CELL, ell),
            rows: se_axis_correlation(grid.rows(), GRID_UNITS_PER_CELL, ell),
        }
    }

    /// alpha A R for `a` with one column per grid cell, column-major (entry (i, j) at
    /// i + a.nrows() j), as (A (I (x) R_cols)) (R_rows (x) I): one product by R_cols per
    /// grid row's block of columns, then one by R_rows.
    pub(crate) fn right_product(&self, a: MatRef<'_, f64>, alpha: f64) -> Vec<f64> {
        let (n, cols, rows) = (a.nrows(), self.cols.nrows(), self.rows.nrows());
        debug_assert_eq!(a.ncols(), cols * rows);
        // The columns of grid row r are the block r cols..(r+1) cols.
        let mut q = vec![0.0; n * cols * rows];
        for (r, block) in q.chunks_exact_mut(n * cols).enumerate() {
            matmul(
                MatMut::from_column_major_slice_mut(block, n, cols),
                Accum::Replace,
                a.subcols(r * cols, cols),
                &self.cols,
                1.0,
                Par::Seq,
            );
        }
        // Q's entry (i, r cols + c) sits at (i + n c) + (n cols) r: row i + n c, column r.
        let mut out = vec![0.0; n * cols * rows];
        matmul(
            MatMut::from_column_major_slice_mut(&mut out, n * cols, rows),
            Accum::Replace,
            MatRef::from_column_major_slice(&q, n * cols, rows),
            &self.rows,
            alpha,
            Par::Seq,
        );
        out
    }
}

/// All of Sigma^2 for `gp`'s posterior `sigma` = sf2 (R - V^T V) over every cell of `grid`
/// (factor `v`), as sf2 (Sigma R - (Sigma V^T) V), column-major (entry (i, j) at i + m j),
/// Sigma R by [`AxisCorrelations::right_product`]. About 38 M + 2 n |grid|^2 multiply-adds
/// in a few large matrix products (many small ones cost more in their calls than in their
/// arithmetic), in place of the dot products of 861-long columns (|grid| per entry, from
/// memory). `None` for another kernel or a grid of another shape.
pub(crate) fn square_on_grid(
    grid: &Grid,
    gp: &Gp,
    v: &Mat<f64>,
    sigma: &Mat<f64>,
) -> Option<Vec<f64>> {
    let m = grid.len();
    if gp.kernel != Kernel::Se || sigma.nrows() != m || sigma.ncols() != m || v.ncols() != m {
        return None;
    }
    let h = gp.hyper();
    let mut sq = AxisCorrelations::se(grid, h.ell).right_product(sigma.as_ref(), h.sf2);
    // (V Sigma)^T = Sigma V^T, Sigma being symmetric: the large factor on the left, where
    // the product reads it by columns.
    let mut sv = Mat::<f64>::zeros(m, v.nrows());
    matmul(
        sv.as_mut(),
        Accum::Replace,
        sigma,
        v.transpose(),
        1.0,
        Par::Seq,
    );
    matmul(
        MatMut::from_column_major_slice_mut(&mut sq, m, m),
        Accum::Add,
        &sv,
        v,
        -h.sf2,
        Par::Seq,
    );
    Some(sq)
}

/// Below this sn2 / sf2 [`GridInverse`] is refused: the error of its eigenvalues, about
/// 1e-13 of sf2, would no longer be small beside the noise (the planner GP's noise floor is
/// 1e-6, so its fits all qualify).
const MIN_NOISE_RATIO: f64 = 5e-7;

/// J^-1 for J = sf2 R + sn2 I over the whole grid, R = R_rows (x) R_cols, from the
/// eigendecompositions R_cols = Qc diag(mu) Qc^T and R_rows = Qr diag(lam) Qr^T:
///
///   J^-1[(c1, r1), (c2, r2)] = sum_q Qr[r1, q] Qr[r2, q] N_q[c1, c2],
///   N_q = Qc diag(1 / (sf2 mu_p lam_q + sn2)) Qc^T,
///
/// a few million flops against a Cholesky and an inverse of order |grid|.
#[derive(Debug, Clone)]
pub(crate) struct GridInverse {
    /// Qc: eigenvectors of the correlation between columns.
    qc: Mat<f64>,
    /// Qr: eigenvectors of the correlation between rows.
    qr: Mat<f64>,
    /// 1 / (sf2 mu_p lam_q + sn2) at (p, q).
    inv_d: Mat<f64>,
}

impl GridInverse {
    /// The eigendecompositions of `axes` for signal variance `sf2` and noise `sn2`, or
    /// `None` when the noise is below [`MIN_NOISE_RATIO`] of the signal or an
    /// eigendecomposition fails.
    pub(crate) fn new(axes: &AxisCorrelations, sf2: f64, sn2: f64) -> Option<GridInverse> {
        if sn2 < MIN_NOISE_RATIO * sf2 {
            return None;
        }
        let eig = |r: &Mat<f64>| -> Option<(Mat<f64>, Vec<f64>)> {
            let e = r.self_adjoint_eigen(faer::Side::Lower).ok()?;
            let values = e.S().column_vector().iter().copied().collect();
            Some((e.U().to_owned(), values))
        };
        let (qc, mu) = eig(&axes.cols)?;
        let (qr, lam) = eig(&axes.rows)?;
        let inv_d = Mat::from_fn(mu.len(), lam.len(), |p, q| {
            1.0 / (sf2 * mu[p] * lam[q] + sn2)
        });
        // Rounding can leave an eigenvalue a little below zero, never by as much as this.
        if !inv_d
            .col_iter()
            .flat_map(|c| c.iter())
            .all(|&v| v.is_finite() && v > 0.0 && v <= 2.0 / sn2)
        {
            return None;
        }
        Some(GridInverse { qc, qr, inv_d })
    }

    /// Entries of J^-1 on demand ([`InverseEntries`]): the row pairs' weights
    /// T_{r1 r2}[p] = sum_q Qr[r1, q] Qr[r2, q] / (sf2 mu_p lam_q + sn2) in one product
    /// (cols x rows x rows(rows + 1)/2 multiply-adds: 1e8 on a 201 x 101 grid), after which
    /// an entry is a sum over the columns' eigenvectors.
    pub(crate) fn entries(&self) -> InverseEntries {
        let (cols, rows) = (self.qc.nrows(), self.qr.nrows());
        let pairs = pair_count(rows);
        let mut w = Mat::<f64>::zeros(rows, pairs);
        for r1 in 0..rows {
            for r2 in 0..=r1 {
                let col = w.col_as_slice_mut(pair_index(r1, r2));
                for (q, c) in col.iter_mut().enumerate() {
                    *c = self.qr[(r1, q)] * self.qr[(r2, q)];
                }
            }
        }
        let mut t = Mat::<f64>::zeros(cols, pairs);
        matmul(
            t.as_mut(),
            Accum::Replace,
            self.inv_d.as_ref(),
            w.as_ref(),
            1.0,
            Par::Seq,
        );
        // Qc by rows, each row contiguous.
        let qc_rows = (0..cols)
            .flat_map(|c| (0..cols).map(move |p| (c, p)))
            .map(|(c, p)| self.qc[(c, p)])
            .collect();
        InverseEntries { cols, qc_rows, t }
    }
}

/// J^-1 of [`GridInverse`], entry by entry:
/// J^-1[(c1, r1), (c2, r2)] = sum_p Qc[c1, p] Qc[c2, p] T_{r1 r2}[p], `cols` multiply-adds
/// each, for planners that read a few of its entries rather than all |grid|^2 of them.
#[derive(Debug, Clone)]
pub(crate) struct InverseEntries {
    cols: usize,
    /// Qc, row-major.
    qc_rows: Vec<f64>,
    /// T_{r1 r2} in column [`pair_index`]`(r1, r2)`, r1 >= r2.
    t: Mat<f64>,
}

impl InverseEntries {
    /// J^-1 between the grid cells of flat indices `a` and `b` (cell i = row cols + col).
    #[inline]
    pub(crate) fn get(&self, a: usize, b: usize) -> f64 {
        let n = self.cols;
        let ((r1, c1), (r2, c2)) = ((a / n, a % n), (b / n, b % n));
        let pair = if r1 >= r2 {
            pair_index(r1, r2)
        } else {
            pair_index(r2, r1)
        };
        let t = self.t.col_as_slice(pair);
        let (x, y) = (&self.qc_rows[c1 * n..][..n], &self.qc_rows[c2 * n..][..n]);
        // Eight partial sums, so that the multiply-adds do not wait on one another.
        let mut acc = [0.0; 8];
        let (cx, cy, ct) = (x.chunks_exact(8), y.chunks_exact(8), t.chunks_exact(8));
        let tail: f64 = (cx
            .remainder()
            .iter()
            .zip(cy.remainder())
            .zip(ct.remainder()))
        .map(|((a, b), c)| a * b * c)
        .sum();
        for ((a, b), c) in cx.zip(cy).zip(ct) {
            for l in 0..8 {
                acc[l] += a[l] * b[l] * c[l];
            }
        }
        acc.iter().sum::<f64>() + tail
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CoordFrame;
    use crate::gp::{GpConfig, Hyper, Tuning};
    use crate::linalg::dot;

    /// Sigma^2 by the grid's Kronecker structure equals the dot products of Sigma's columns,
    /// on the paper's grid with few samples and many, and at a long length scale.
    #[test]
    fn sigma_squared_on_the_grid_equals_the_products_of_sigmas_columns() {
        let g = Grid::paper();
        let coords = g.all_coords(CoordFrame::Grid);
        for (n, ell) in [(3usize, None), (40, None), (40, Some(800.0)), (190, None)] {
            let x: Vec<[f64; 2]> = (0..n).map(|i| coords[(i * 397) % g.len()]).collect();
            let y: Vec<f64> = x
                .iter()
                .map(|&[a, b]| 10.0 + 5.0 * (a / 80.0).sin() * (b / 60.0).cos())
                .collect();
            let cfg = match ell {
                Some(ell) => GpConfig {
                    tuning: Tuning::Fixed,
                    init: Hyper {
                        ell,
                        sf2: 3.0,
                        sn2: 1e-3,
                    },
                    ..GpConfig::planner()
                },
                None => GpConfig::planner(),
            };
            let gp = Gp::fit(&x, &y, &cfg).unwrap();
            let v = gp.posterior_factor(&coords);
            let sigma = gp.posterior_covariance(&coords);
            let full = square_on_grid(&g, &gp, &v, &sigma).unwrap();
            // Both forms round Sigma's entries, each good to about eps sf2, so an entry of
            // Sigma^2 is good to about eps sf2 |Sigma_j|_1 (its column's 1-norm).
            let cols: Vec<&[f64]> = (0..g.len()).map(|i| sigma.col_as_slice(i)).collect();
            let norm1 = cols
                .iter()
                .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
                .fold(0.0, f64::max);
            let unit = f64::EPSILON * gp.hyper().sf2 * norm1;
            let mut worst = 0.0f64;
            for i in (0..g.len()).step_by(7) {
                for j in (0..g.len()).step_by(5) {
                    let entry = full[i + g.len() * j];
                    worst = worst.max((entry - dot(cols[i], cols[j])).abs() / unit);
                }
            }
            assert!(worst <= 64.0, "n = {n}, ell {ell:?}: {worst} units");
        }
    }

    /// The entries are the inverse of sf2 R + sn2 I formed in full on a small grid of
    /// unequal sides, R the Kronecker product of the axes' correlations.
    #[test]
    fn the_entries_are_the_inverse_of_the_noisy_correlation() {
        let g = Grid::new(5, 3, 10.0, -118.5, 34.086).unwrap();
        let (sf2, sn2) = (2.0, 0.1);
        let axes = AxisCorrelations::se(&g, 18.0);
        let (cols, m) = (g.cols(), g.len());
        let j = Mat::from_fn(m, m, |a, b| {
            let r = axes.rows[(a / cols, b / cols)] * axes.cols[(a % cols, b % cols)];
            sf2 * r + if a == b { sn2 } else { 0.0 }
        });
        let entries = GridInverse::new(&axes, sf2, sn2).unwrap().entries();
        // J J^-1 = I, with J^-1's entries read from the blocks.
        let inv = Mat::from_fn(m, m, |a, b| entries.get(a, b));
        let product = &j * &inv;
        for a in 0..m {
            for b in 0..m {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!(
                    (product[(a, b)] - want).abs() <= 1e-10,
                    "({a}, {b}): {}",
                    product[(a, b)]
                );
            }
        }
        // Noise too small beside the signal for the eigenvalues' rounding.
        assert!(GridInverse::new(&axes, sf2, 1e-7 * sf2).is_none());
    }
}
