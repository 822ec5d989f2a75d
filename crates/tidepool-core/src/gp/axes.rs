//! Products T C with C separable over a lattice's axes, for samples and queries on one
//! exact lattice (a mission's samples are cells of its grid): the posterior factor
//! V = L^-1 C(x, xq) of the SE kernel, with T = L^-1.
//!
//! With C(p, q) = t_0(p_0, q_0) t_1(p_1, q_1), one table per axis, and the samples grouped
//! by their index a on one axis g, summing along the other axis l first:
//!
//!   W[:, a, b] = sum_{p: p_g = a} T[:, p] t_l(p_l, b)     for every lattice index b on l,
//!   (T C)[:, q] = sum_a W[:, a, q_l] t_g(a, q_g),
//!
//! n^2 (span_l + 1) + n A |xq| multiply-adds (A the distinct sample indices on g) instead
//! of n^2 |xq| for a triangular solve per query: at 1,000 samples on a 201 x 101 grid a
//! tenth of the work and a third of the time (the first product's inner dimensions are a
//! few samples each). Both steps are matrix products. The result equals the solve's to rounding (the
//! products round differently), so the paper's 861-cell grid keeps the solve and its runs:
//! [`AXES_MIN_QUERIES`].

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_inverse::invert_lower_triangular;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Fewest queries for which a factor is formed by the axes: above the paper's grid, so that
/// its runs keep the triangular solve bit for bit.
pub(crate) const AXES_MIN_QUERIES: usize = 2048;

/// Numbers of W formed at once (a block of lattice indices b): 8 M doubles, 64 MB.
const W_BLOCK: usize = 1 << 23;

/// The order of the sums for one set of samples and queries (see the module docs).
pub(crate) struct Axes<'a> {
    /// The samples' lattice indices and the queries'.
    x: &'a [[u32; 2]],
    q: &'a [[u32; 2]],
    /// The axis summed first (l; the other, g = 1 - l, is grouped).
    l: usize,
    span: [usize; 2],
}

impl<'a> Axes<'a> {
    /// The cheaper order of the sums for samples at lattice indices `x` and queries at `q`
    /// (indices up to `span` on each axis); `None` without samples or queries.
    pub fn plan(x: &'a [[u32; 2]], q: &'a [[u32; 2]], span: [usize; 2]) -> Option<Axes<'a>> {
        if x.is_empty() || q.is_empty() {
            return None;
        }
        let at = |l| Axes { x, q, l, span };
        let (a, b) = (at(0), at(1));
        Some(if a.cost() <= b.cost() { a } else { b })
    }

    /// Multiply-adds of [`Axes::blocks`] (compare n^2 |q| for a triangular solve per query).
    pub fn cost(&self) -> f64 {
        let n = self.x.len() as f64;
        let g = 1 - self.l;
        let mut v: Vec<u32> = self.x.iter().map(|p| p[g]).collect();
        v.sort_unstable();
        v.dedup();
        n * n * (self.span[self.l] + 1) as f64 + n * v.len() as f64 * self.q.len() as f64
    }

    /// Hands every query's column of `left` C to `sink`, a block at a time: the block's
    /// query indices (into `q`) and their columns (n x block). `left` is n x n (its columns
    /// the samples'); `tables[axis][k]` is C's factor on that axis between a sample and a
    /// query k lattice steps apart.
    pub fn blocks(
        &self,
        left: MatRef<'_, f64>,
        tables: [&[f64]; 2],
        mut sink: impl FnMut(&[usize], MatRef<'_, f64>),
    ) {
        let (l, g) = (self.l, 1 - self.l);
        let n = self.x.len();
        let (tl, tg) = (tables[l], tables[g]);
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
        let grouped = Mat::<f64>::from_fn(n, n, |i, j| left[(i, order[j])]);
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
                    grouped.subcols(s, e - s),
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

/// T = L^-1 for a lower Cholesky factor `chol` (upper triangle zero).
pub(crate) fn lower_inverse(chol: MatRef<'_, f64>) -> Mat<f64> {
    let mut t = Mat::<f64>::zeros(chol.nrows(), chol.ncols());
    invert_lower_triangular(t.as_mut(), chol, Par::Seq);
    t
}

/// Column `m` of a block that [`Axes::blocks`] hands over (contiguous by construction).
pub(crate) fn block_col<'m>(cols: &MatRef<'m, f64>, m: usize) -> &'m [f64] {
    cols.col(m)
        .try_as_col_major()
        .expect("a block is column-major")
        .as_slice()
}
