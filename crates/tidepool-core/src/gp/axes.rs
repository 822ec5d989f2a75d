//! The posterior factor V = L^-1 C(x, xq) by the grid's axes, for samples and queries on
//! one exact lattice under the SE kernel (a mission's samples are cells of its grid).
//!
//! The SE correlation separates, C(p, q) = t_0(p_0, q_0) t_1(p_1, q_1) with one table per
//! axis, so with T = L^-1 and the samples grouped by their index a on one axis g, summing
//! along the other axis l first:
//!
//!   W[:, a, b] = sum_{p: p_g = a} T[:, p] t_l(p_l, b)     for every lattice index b on l,
//!   V[:, q]    = sum_a W[:, a, q_l] t_g(a, q_g),
//!
//! n^2 (span_l + 1) + n A |xq| multiply-adds (A the distinct sample indices on g) instead
//! of the triangular solve's n^2 |xq|: at 1,000 samples on a 201 x 101 grid about a tenth.
//! Both steps are matrix products; the explicit T = L^-1 costs n^3 / 3 once. V equals the
//! solve's to rounding (the products round differently), so the paper's 861-cell grid
//! keeps the solve and its runs: [`AXES_MIN_QUERIES`].

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_inverse::invert_lower_triangular;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use super::kernel::{Lattice, SeTables};

/// Fewest queries for which the factor is formed by the axes: above the paper's grid, so
/// that its runs keep the triangular solve bit for bit.
pub(crate) const AXES_MIN_QUERIES: usize = 2048;

/// Numbers of W formed at once (a block of lattice indices b): 8 M doubles, 64 MB.
const W_BLOCK: usize = 1 << 23;

/// The sums of the axes' form for one GP and one set of queries (see the module docs).
pub(crate) struct Axes<'a> {
    chol: MatRef<'a, f64>,
    /// The samples' lattice indices and the queries'.
    x: &'a [[u32; 2]],
    q: &'a [[u32; 2]],
    /// The axis summed first (l) and the axis grouped (g = 1 - l).
    l: usize,
    tables: SeTables,
    span: [usize; 2],
}

impl<'a> Axes<'a> {
    /// The axes' form for the Cholesky factor `chol` of the samples at lattice indices `x`
    /// (of `lat`, length scale `ell`) and the queries at `q`, when it costs less than the
    /// triangular solve (and there are at least [`AXES_MIN_QUERIES`] queries).
    pub fn plan(
        chol: MatRef<'a, f64>,
        lat: &Lattice,
        x: &'a [[u32; 2]],
        q: &'a [[u32; 2]],
        ell: f64,
    ) -> Option<Axes<'a>> {
        if !lat.exact || q.len() < AXES_MIN_QUERIES || x.is_empty() {
            return None;
        }
        let n = x.len() as f64;
        let distinct = |axis: usize| {
            let mut v: Vec<u32> = x.iter().map(|p| p[axis]).collect();
            v.sort_unstable();
            v.dedup();
            v.len() as f64
        };
        let cost =
            |l: usize| n * n * (lat.span[l] + 1) as f64 + n * distinct(1 - l) * q.len() as f64;
        let l = if cost(0) <= cost(1) { 0 } else { 1 };
        if cost(l) >= n * n * q.len() as f64 {
            return None;
        }
        let mut tables = SeTables::default();
        tables.fill(lat, ell);
        Some(Axes {
            chol,
            x,
            q,
            l,
            tables,
            span: lat.span,
        })
    }

    /// Hands every query's column of V to `sink`, a block at a time: the block's query
    /// indices (into `q`) and their columns (n x block).
    pub fn blocks(&self, mut sink: impl FnMut(&[usize], MatRef<'_, f64>)) {
        let (l, g) = (self.l, 1 - self.l);
        let n = self.x.len();
        let table = |axis: usize| -> &[f64] {
            if axis == 0 {
                &self.tables.tx
            } else {
                &self.tables.ty
            }
        };
        let (tl, tg) = (table(l), table(g));
        let mut t = Mat::<f64>::zeros(n, n);
        invert_lower_triangular(t.as_mut(), self.chol, Par::Seq);
        // The samples in the order of their index on g: group k is order[starts[k]..starts[k + 1]].
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&p| self.x[p][g]);
        let mut groups: Vec<u32> = Vec::new();
        let mut starts: Vec<usize> = Vec::new();
        for (i, &p) in order.iter().enumerate() {
            if groups.last() != Some(&self.x[p][g]) {
                groups.push(self.x[p][g]);
                starts.push(i);
            }
        }
        starts.push(n);
        let a = groups.len();
        let tg_cols = Mat::<f64>::from_fn(n, n, |i, j| t[(i, order[j])]);
        drop(t);
        let lines = self.span[l] + 1;
        let ml = Mat::<f64>::from_fn(n, lines, |i, b| {
            tl[self.x[order[i]][l].abs_diff(b as u32) as usize]
        });
        // The queries by their index on l.
        let mut by_line: Vec<Vec<usize>> = vec![Vec::new(); lines];
        for (j, p) in self.q.iter().enumerate() {
            by_line[p[l] as usize].push(j);
        }
        let width = (W_BLOCK / (n * a)).clamp(1, lines);
        let mut w = vec![0.0; n * a * width];
        let mut out = Mat::<f64>::zeros(0, 0);
        let mut b0 = 0;
        while b0 < lines {
            let b1 = (b0 + width).min(lines);
            let wide = b1 - b0;
            if by_line[b0..b1].iter().all(Vec::is_empty) {
                b0 = b1;
                continue;
            }
            // W[:, k, b] for b in b0..b1 at w[n (k + a (b - b0))..].
            for k in 0..a {
                let (s, e) = (starts[k], starts[k + 1]);
                let dst = MatMut::from_column_major_slice_with_stride_mut(
                    &mut w[n * k..n * (k + a * (wide - 1)) + n],
                    n,
                    wide,
                    n * a,
                );
                matmul(
                    dst,
                    Accum::Replace,
                    tg_cols.subcols(s, e - s),
                    ml.submatrix(s, b0, e - s, wide),
                    1.0,
                    Par::Seq,
                );
            }
            for b in b0..b1 {
                let js = &by_line[b];
                if js.is_empty() {
                    continue;
                }
                let wb = MatRef::from_column_major_slice(&w[n * a * (b - b0)..][..n * a], n, a);
                let gq = Mat::<f64>::from_fn(a, js.len(), |k, m| {
                    tg[groups[k].abs_diff(self.q[js[m]][g]) as usize]
                });
                if out.nrows() != n || out.ncols() < js.len() {
                    out = Mat::zeros(n, js.len());
                }
                matmul(
                    out.as_mut().subcols_mut(0, js.len()),
                    Accum::Replace,
                    wb,
                    gq.as_ref(),
                    1.0,
                    Par::Seq,
                );
                sink(js, out.as_ref().subcols(0, js.len()));
            }
            b0 = b1;
        }
    }
}
