//! Cholesky work on small k x k blocks of a posterior covariance Sigma over the grid's
//! cells: forward substitution, the log-determinant of a symmetric positive definite
//! matrix, and the reduction Delta(S) = tr((Sigma_SS + sn2 I)^-1 (Sigma^2)_SS) of growing
//! cell sequences S by an incremental Cholesky ([`Growing`], [`reductions`]), in AVX2 where
//! the processor has it.

use multiversion::multiversion;

use crate::linalg::dot;

/// x <- L^-1 x for L lower, row-major k x k.
#[inline(always)]
pub(crate) fn forward(l: &[f64], k: usize, x: &mut [f64]) {
    for i in 0..k {
        x[i] = (x[i] - dot(&l[i * k..i * k + i], &x[..i])) / l[i * k + i];
    }
}

/// Completes row j of a Cholesky factor whose rows before it are done (row-major, stride
/// `k`, row j holding m_j,<j): L_j,<j by forward substitution, then L_jj from the diagonal
/// entry `d`; returns the pivot d - |L_j,<j|^2 (not positive: the factorisation failed).
#[inline]
pub(crate) fn forward_row(l: &mut [f64], k: usize, j: usize, d: f64) -> f64 {
    let (done, row) = l.split_at_mut(j * k);
    let row = &mut row[..j + 1];
    for i in 0..j {
        let li = &done[i * k..i * k + i + 1];
        row[i] = (row[i] - dot(&li[..i], &row[..i])) / li[i];
    }
    let pivot = d - dot(&row[..j], &row[..j]);
    row[j] = pivot.max(0.0).sqrt();
    pivot
}

/// log det of the k x k symmetric positive definite matrix with entries `a(i, j)` (only
/// i >= j asked), by a Cholesky in `work`; `None` if it is not numerically positive definite.
#[cfg(test)]
pub(crate) fn logdet_spd(
    k: usize,
    a: impl Fn(usize, usize) -> f64,
    work: &mut Vec<f64>,
) -> Option<f64> {
    work.clear();
    work.resize(k * k, 0.0);
    let mut logdet = 0.0;
    for i in 0..k {
        for j in 0..i {
            work[i * k + j] = a(i, j);
        }
        let pivot = forward_row(work, k, i, a(i, i));
        if pivot.is_nan() || pivot <= 0.0 {
            return None;
        }
        logdet += pivot.ln();
    }
    Some(logdet)
}

/// What [`Growing`] reads: entries of a posterior covariance Sigma and of Sigma^2.
pub(crate) trait Entries {
    /// Readies what entries in column `c` need (called before a cell is appended).
    fn prepare(&mut self, c: usize);
    /// Sigma_pc.
    fn cov(&mut self, p: usize, c: usize) -> f64;
    /// (Sigma^2)_pc.
    fn square(&mut self, p: usize, c: usize) -> f64;
    /// Sigma_pc and (Sigma^2)_pc for every p of `path`, into `cov` and `sq` (cleared first).
    fn column(&mut self, path: &[usize], c: usize, cov: &mut Vec<f64>, sq: &mut Vec<f64>);
}

/// Reductions of growing cell sequences, one appended cell at a time. With
/// A = Sigma_SS + sn2 I = L L^T and G = (Sigma^2)_SS, appending cell c, where
/// a = Sigma_Sc, u = A^-1 a, s = Sigma_cc + sn2 - a^T u and g = (Sigma^2)_Sc, gives by the
/// block inverse Delta(S + c) = Delta(S) + (u^T G u - 2 u^T g + (Sigma^2)_cc) / s:
/// O(k^2) per cell instead of O(k^3) per sequence, and sequences that share a prefix share
/// its work.
#[derive(Debug, Clone, Default)]
pub(crate) struct Growing {
    /// Rows of L, row-major with stride `cap`.
    l: Vec<f64>,
    /// 1 / L_ii.
    inv: Vec<f64>,
    /// G, row-major with stride `cap` (lower triangle and diagonal kept).
    g: Vec<f64>,
    /// Delta after each prefix length (index k: the first k cells).
    delta: Vec<f64>,
    /// The cells of the current sequence.
    path: Vec<usize>,
    cap: usize,
    z: Vec<f64>,
    u: Vec<f64>,
    gcol: Vec<f64>,
}

impl Growing {
    fn reset(&mut self, cap: usize) {
        if self.cap < cap {
            self.cap = cap;
            self.l = vec![0.0; cap * cap];
            self.g = vec![0.0; cap * cap];
        }
        self.path.clear();
        self.delta.clear();
        self.delta.push(0.0);
    }

    /// Keeps the first `k` cells.
    fn truncate(&mut self, k: usize) {
        self.path.truncate(k);
        self.delta.truncate(k + 1);
    }

    /// Appends cell `c`; `None` (and nothing appended) if A would lose positive definiteness.
    #[inline(always)]
    fn push<E: Entries>(&mut self, e: &mut E, c: usize, sn2: f64) -> Option<f64> {
        let (k, cap) = (self.path.len(), self.cap);
        e.prepare(c);
        e.column(&self.path, c, &mut self.z, &mut self.gcol);
        // z = L^-1 a in place, a = Sigma_Sc (by the diagonal's reciprocals: a division's
        // latency would stall each row's substitution).
        for i in 0..k {
            self.z[i] =
                (self.z[i] - dot(&self.l[i * cap..i * cap + i], &self.z[..i])) * self.inv[i];
        }
        let s = e.cov(c, c) + sn2 - dot(&self.z, &self.z);
        if s.is_nan() || s <= 0.0 {
            return None;
        }
        // u = L^-T z.
        self.u.clear();
        self.u.extend_from_slice(&self.z);
        for i in (0..k).rev() {
            self.u[i] *= self.inv[i];
            let ui = self.u[i];
            for (x, li) in self.u[..i].iter_mut().zip(&self.l[i * cap..i * cap + i]) {
                *x -= li * ui;
            }
        }
        // u^T G u with G symmetric, lower triangle stored by rows.
        let mut ugu = 0.0;
        for i in 0..k {
            let row = &self.g[i * cap..i * cap + i];
            ugu += self.u[i] * (2.0 * dot(row, &self.u[..i]) + self.g[i * cap + i] * self.u[i]);
        }
        let gamma = e.square(c, c);
        let d = self.delta[k] + (ugu - 2.0 * dot(&self.u, &self.gcol) + gamma) / s;
        self.l[k * cap..k * cap + k].copy_from_slice(&self.z);
        self.l[k * cap + k] = s.sqrt();
        self.inv.truncate(k);
        self.inv.push(1.0 / s.sqrt());
        self.g[k * cap..k * cap + k].copy_from_slice(&self.gcol);
        self.g[k * cap + k] = gamma;
        self.path.push(c);
        self.delta.push(d);
        Some(d)
    }
}

/// Delta of every sequence (`None` where A is not positive definite), visiting them in
/// lexicographic order so that each shares the work of its common prefix with the last.
/// Its short dot products and substitutions run in AVX2 where the processor has it (the
/// portable build would run them in SSE2, and they are most of a suggestion's time): the
/// same operations in the same order, so the same numbers.
#[multiversion(targets("x86_64+avx+avx2"))]
pub(crate) fn reductions<E: Entries>(
    e: &mut E,
    grow: &mut Growing,
    seqs: &[Vec<usize>],
    sn2: f64,
) -> Vec<Option<f64>> {
    let mut order: Vec<usize> = (0..seqs.len()).collect();
    order.sort_by(|&a, &b| seqs[a].cmp(&seqs[b]));
    let cap = seqs.iter().map(Vec::len).max().unwrap_or(0);
    grow.reset(cap);
    let mut out = vec![None; seqs.len()];
    for j in order {
        let seq = &seqs[j];
        let common = grow
            .path
            .iter()
            .zip(seq)
            .take_while(|(a, b)| a == b)
            .count();
        grow.truncate(common);
        let mut ok = true;
        for &c in &seq[common..] {
            if grow.push(e, c, sn2).is_none() {
                ok = false;
                break;
            }
        }
        if ok && !seq.is_empty() {
            out[j] = Some(grow.delta[seq.len()]);
        }
    }
    out
}
