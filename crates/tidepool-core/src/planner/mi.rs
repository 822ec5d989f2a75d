//! `mi`: the waypoint whose segment's new cells share the most information with the rest of
//! the unrevealed water, per newly revealed cell (the mutual-information criterion of
//! Krause, Singh & Guestrin 2008, applied to segments).
//!
//! Before each waypoint the planner GP is refitted from the paper's start (as `entropy` and
//! `variance_rate` do) and its hyperparameters are held fixed for the decision. Let Sigma be
//! the latent posterior covariance given the samples so far (formed over the unrevealed
//! cells only, the only ones the score reads), sn2 the
//! fitted noise variance, B the cells not yet revealed and S ⊂ B the cells a candidate
//! segment newly reveals. The score is the mutual information between noisy observations of
//! S and of the rest of the unrevealed cells, given the data, per new cell:
//!
//!   I(y_S; y_{B\S} | data) = 1/2 log det(Sigma_SS + sn2 I) + 1/2 log det(P_SS),
//!   with P = (Sigma_BB + sn2 I)^-1,
//!
//! since Cov(y_S | y_{B\S}, data) = (P_SS)^-1 (the inverse of a block of a precision matrix
//! is the conditional covariance); the score is I / |S|. A segment scores well when its cells
//! are uncertain *and* tell much about cells that stay unrevealed: unlike entropy, which
//! favours the most uncertain cells (often on the border of the grid, with few neighbours),
//! MI favours the interior of unexplored areas.
//!
//! The noise sn2 is what makes this computable: the latent SE posterior on a 10 m grid with
//! ell ~ 55 m is numerically singular, so the latent form I(f_S; f_{B\S}) of the paper
//! cannot be evaluated stably, while Sigma_BB + sn2 I has its eigenvalues bounded below by
//! sn2. Should its Cholesky still fail (a tiny fitted sn2, rounding in Sigma), an
//! escalating jitter is added to the noise, used in both terms so that the score remains a
//! mutual information, and the decision's note says so; if no jitter helps, the waypoint is
//! random, with the reason.
//!
//! Nothing of order |B|^2 is formed where the grid's structure allows (what makes 20,301
//! cells affordable). Per waypoint: V = L^-1 C(x, B), one column per unrevealed cell
//! (n |B| numbers), so that Sigma_ij = sf2 (R_ij - V_i . V_j) costs n; and, when the samples
//! are exactly the revealed cells and there is no land (the missions' rule), P is the B
//! block of the inverse of the noisy prior covariance over the whole grid, which the SE
//! kernel's Kronecker structure gives entry by entry from two small eigendecompositions
//! ([`GridInverse`], [`InverseEntries`]: cols multiply-adds an entry); with land, less a
//! correction of rank |L| when there is less land than unrevealed water. Otherwise (more
//! land than water left, a Matern kernel, jitter in the fit) P is formed by one Cholesky and
//! one inverse of order |B|, refused above [`DENSE_MAX_CELLS`].
//!
//! Each candidate's score needs the |S| x |S| blocks of both; with five thousand to twenty
//! thousand candidates of up to a hundred cells and more, scoring all of them exactly is
//! most of a decision. So the planner bounds them first ([`bounds`]): the chain rule writes
//! each log-determinant as a sum over S's cells of log conditional variances given the
//! cells before them, and given only the few cells before each (a window) every term is
//! at least the exact one. The candidates are then scored exactly in the order of their
//! bounds until no bound can reach the best score found, each bounded again with a wider
//! window first and given up, cell by cell, as soon as its exact terms so far plus the
//! bounds of the rest fall below the best ([`contenders`]). The choice is exactly the
//! argmax over every candidate (tested against the direct form on every state of several
//! missions, land included).
//!
//! Candidates keep `variance_rate`'s pace (at least ceil(budget left / waypoints left) new
//! cells), ties go to the first candidate in cell order, and the first waypoint (no data
//! yet) is random.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Mat, MatRef, Par};

use super::algebra::cholesky::forward_row;
#[cfg(test)]
use super::algebra::cholesky::logdet_spd;
use super::algebra::kronecker::{AxisCorrelations, GridInverse, InverseEntries};
use super::variance_rate::paced_candidates;
use super::{Decision, Planner, Refit, StepNote, best_scored, random_cell};
use crate::gp::sq_dist;
use crate::gp::{Gp, GpConfig, Kernel};
use crate::linalg::dot;
use crate::path::MissionView;
use crate::rng::Rng;
use crate::{Cell, CoordFrame, Grid, Result};

/// Plans by mutual information with the unrevealed cells per newly revealed cell (see the
/// module documentation).
#[derive(Debug, Clone)]
pub struct Mi {
    /// The planner's GP (the paper's planner GP), refitted as `refit` says.
    pub gp: GpConfig,
    /// When its GP's hyperparameters are optimised (every waypoint unless set).
    pub refit: Refit,
    sigma: Mat<f64>,
    /// V over B at the paper's protocol, kept for its allocation.
    factor: Mat<f64>,
}

impl Mi {
    /// An MI planner with GP configuration `gp`.
    pub fn new(gp: GpConfig) -> Self {
        Mi {
            gp,
            refit: Refit::default(),
            sigma: Mat::zeros(0, 0),
            factor: Mat::zeros(0, 0),
        }
    }
}

impl Default for Mi {
    fn default() -> Self {
        Mi::new(GpConfig::planner())
    }
}

/// Jitters tried on top of sn2, relative to the mean prior-plus-noise variance of B.
const JITTERS: [f64; 6] = [0.0, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2];

/// The precision of the noisy observations of the unrevealed cells B given the data,
/// P = (Sigma_BB + noise I)^-1, from which every candidate's MI follows.
#[derive(Debug, Clone)]
struct Precision {
    /// Position of each grid cell in B (`usize::MAX` for a revealed cell).
    #[cfg(test)]
    pos: Vec<usize>,
    /// P, lower triangle (faer's inverse writes only it).
    p: Mat<f64>,
    /// sn2 plus the jitter that was needed.
    noise: f64,
    /// The jitter added to sn2 (0 when none was needed).
    jitter: f64,
}

impl Precision {
    /// P for the cells `b` (flat indices into `sigma`) with noise variance `sn2`, adding the
    /// first of [`JITTERS`] that lets the Cholesky succeed; `None` if none does.
    fn new(sigma: MatRef<'_, f64>, b: &[usize], sn2: f64) -> Option<Precision> {
        let nb = b.len();
        #[cfg(test)]
        let mut pos = vec![usize::MAX; sigma.nrows()];
        #[cfg(test)]
        for (k, &i) in b.iter().enumerate() {
            pos[i] = k;
        }
        let scale = b.iter().map(|&i| sigma[(i, i)]).sum::<f64>() / nb.max(1) as f64 + sn2;
        let req = llt::factor::cholesky_in_place_scratch::<f64>(nb, Par::Seq, Default::default())
            .or(llt::inverse::inverse_scratch::<f64>(nb, Par::Seq));
        let mut buf = MemBuffer::new(req);
        let mut chol = Mat::<f64>::zeros(nb, nb);
        for rel in JITTERS {
            let jitter = rel * scale;
            let noise = sn2 + jitter;
            if !(noise.is_finite() && noise > 0.0) {
                continue;
            }
            for j in 0..nb {
                for i in j..nb {
                    chol[(i, j)] = sigma[(b[i], b[j])];
                }
                chol[(j, j)] += noise;
            }
            let ok = llt::factor::cholesky_in_place(
                chol.as_mut(),
                Default::default(),
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .is_ok();
            // faer's Cholesky stops at a non-positive pivot but lets NaN through.
            if ok && (0..nb).all(|j| chol[(j, j)].is_finite() && chol[(j, j)] > 0.0) {
                let mut p = Mat::<f64>::zeros(nb, nb);
                llt::inverse::inverse(p.as_mut(), chol.as_ref(), Par::Seq, MemStack::new(&mut buf));
                return Some(Precision {
                    #[cfg(test)]
                    pos,
                    p,
                    noise,
                    jitter,
                });
            }
        }
        None
    }

    /// I(y_S; y_{B\S} | data) for the cells `s` (flat indices, all in B, distinct);
    /// `None` if a cell is not in B or a small factorisation fails. The direct form from a
    /// whole Sigma, against which the planner's is checked.
    #[cfg(test)]
    fn mutual_information(&self, sigma: MatRef<'_, f64>, s: &[usize]) -> Option<f64> {
        let at: Vec<usize> = s.iter().map(|&i| self.pos[i]).collect();
        if at.contains(&usize::MAX) {
            return None;
        }
        let mut work = Vec::new();
        let prior = logdet_spd(
            s.len(),
            |i, j| sigma[(s[i], s[j])] + if i == j { self.noise } else { 0.0 },
            &mut work,
        )?;
        let given_rest = logdet_spd(
            s.len(),
            |i, j| {
                let (a, b) = (at[i].max(at[j]), at[i].min(at[j]));
                self.p[(a, b)]
            },
            &mut work,
        )?;
        Some(0.5 * (prior + given_rest))
    }

    /// The score: the mutual information per new cell (`None` for no cells).
    #[cfg(test)]
    fn score(&self, sigma: MatRef<'_, f64>, s: &[usize]) -> Option<f64> {
        if s.is_empty() {
            return None;
        }
        self.mutual_information(sigma, s)
            .map(|mi| mi / s.len() as f64)
    }
}

/// True when the training points `x` are the centres of exactly the revealed cells, each
/// once (then data and unrevealed cells partition the grid).
fn samples_are_the_revealed_cells(grid: &Grid, x: &[[f64; 2]], revealed: &[bool]) -> bool {
    let mut seen = vec![false; grid.len()];
    let s = crate::GRID_UNITS_PER_CELL;
    for p in x {
        let (c, r) = ((p[0] / s).round(), (p[1] / s).round());
        let Some(cell) = grid.checked_cell(c as i64, r as i64) else {
            return false;
        };
        let i = grid.index(cell);
        if grid.xy_grid(cell) != *p || !revealed[i] || seen[i] {
            return false;
        }
        seen[i] = true;
    }
    x.len() == revealed.iter().filter(|&&r| r).count()
}

/// Unrevealed cells up to which `mi` may form P by a Cholesky of order |B| when the grid's
/// structure does not give it (more land than unrevealed water, a Matern kernel, jitter in
/// the fit, samples off the revealed cells): Sigma_BB and its inverse are then 2 x 8 |B|^2 bytes (0.6 GB here)
/// and the factorisation |B|^3 / 3 multiply-adds per waypoint.
pub const DENSE_MAX_CELLS: usize = 6000;

/// Land cells up to which P keeps the grid's structure with land: its correction is
/// |L| x |B| numbers (0.5 GB at this many land cells beside 16,000 of water) and a Cholesky
/// of order |L| per waypoint.
pub const LAND_MAX_CELLS: usize = 4000;

/// The precision P of the unrevealed cells' noisy observations given the data, entry by
/// entry, indexed by place in B.
enum Prec {
    /// The B block of J^-1 over the whole grid (see [`grid_precision`]); B's cells' flat
    /// indices to look it up.
    Grid(InverseEntries, Vec<usize>),
    /// With land L: that block less the land's Schur correction, W_i . W_j with
    /// W = chol(Q_LL)^-1 Q_LB (one column per cell of B).
    GridLand(InverseEntries, Vec<usize>, Mat<f64>),
    /// Formed by a Cholesky of order |B| ([`Precision::new`]).
    Dense(Precision),
}

impl Prec {
    #[inline]
    fn get(&self, k1: usize, k2: usize) -> f64 {
        match self {
            Prec::Grid(e, cells) => e.get(cells[k1], cells[k2]),
            Prec::GridLand(e, cells, w) => {
                e.get(cells[k1], cells[k2]) - dot(w.col_as_slice(k1), w.col_as_slice(k2))
            }
            Prec::Dense(p) => p.p[(k1.max(k2), k1.min(k2))],
        }
    }
}

/// P by the grid's structure instead of a Cholesky of order |B|. When the samples are
/// exactly the revealed cells (one each, at the cell centres, no jitter in the fit), the
/// data D and B are the water W, and P = (Sigma_BB + sn2 I)^-1, the inverse of a Schur
/// complement, is the B block of J_WW^-1, J = sf2 R + sn2 I over the whole grid. Without
/// land that is the B block of Q = J^-1 ([`GridInverse`]), which does not depend on which
/// cells are revealed; with land L (whose fictitious observations J's marginal over W
/// leaves out), J_WW^-1 = Q_WW - Q_WL Q_LL^-1 Q_LW, whose correction costs |L|^2 |B|: taken
/// when |L| < |B| (else the Cholesky of order |B| is cheaper) and |L| is at most
/// [`LAND_MAX_CELLS`]. `None` when the identity
/// does not apply (a kernel other than SE, jitter in the fit, training points other than
/// the revealed cells), there is more land than unrevealed water, or a factorisation
/// refuses.
fn grid_precision(
    grid: &Grid,
    gp: &Gp,
    unrevealed: &[usize],
    revealed: &[bool],
    land: Option<&[bool]>,
) -> Option<Prec> {
    let h = gp.hyper();
    let revealed_count = revealed.iter().filter(|&&r| r).count();
    let land_cells: Vec<usize> =
        land.map_or_else(Vec::new, |l| (0..grid.len()).filter(|&i| l[i]).collect());
    if gp.kernel != Kernel::Se
        || unrevealed.len() + revealed_count + land_cells.len() != grid.len()
        || land_cells.len() >= unrevealed.len().max(1)
        || land_cells.len() > LAND_MAX_CELLS
        || gp.report().jitter != 0.0
        || !samples_are_the_revealed_cells(grid, &gp.x, revealed)
    {
        return None;
    }
    let e = GridInverse::new(&AxisCorrelations::se(grid, h.ell), h.sf2, h.sn2)?.entries();
    if land_cells.is_empty() {
        return Some(Prec::Grid(e, unrevealed.to_vec()));
    }
    let nl = land_cells.len();
    let qll = Mat::from_fn(nl, nl, |i, j| {
        if i >= j {
            e.get(land_cells[i], land_cells[j])
        } else {
            0.0
        }
    });
    let chol = qll.llt(faer::Side::Lower).ok()?;
    let mut w = Mat::from_fn(nl, unrevealed.len(), |i, k| {
        e.get(land_cells[i], unrevealed[k])
    });
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(chol.L(), w.as_mut(), Par::Seq);
    Some(Prec::GridLand(e, unrevealed.to_vec(), w))
}

/// What a candidate's MI is computed from at one waypoint: the posterior covariance of the
/// unrevealed cells B as sf2 (R - V^T V) (V = L^-1 C(x, B), one column per cell of B, in
/// B's order) and P, entry by entry; nothing of order |B|^2 is formed on a grid where P
/// has its structure.
struct Model<'a> {
    /// Grid coordinates of B's cells.
    coords: Vec<[f64; 2]>,
    v: &'a Mat<f64>,
    /// The column of `v` of each of B's cells.
    col: Vec<usize>,
    kernel: Kernel,
    ell: f64,
    sf2: f64,
    /// The jitter P needed on top of sn2 (in both terms).
    jitter: f64,
    prec: Prec,
    /// A_kk = Sigma_kk + noise and P_kk for every cell of B.
    diag_a: Vec<f64>,
    diag_p: Vec<f64>,
}

impl<'a> Model<'a> {
    /// The model of B's cells at `coords` under `gp` (column `col[k]` of `v`, its
    /// posterior factor, is cell k's), with the noise (sn2 and any jitter) and P of both
    /// terms.
    fn new(
        gp: &Gp,
        coords: Vec<[f64; 2]>,
        (v, col): (&'a Mat<f64>, Vec<usize>),
        noise: f64,
        jitter: f64,
        prec: Prec,
    ) -> Model<'a> {
        let h = gp.hyper();
        let mut m = Model {
            v,
            col,
            coords,
            kernel: gp.kernel,
            ell: h.ell,
            sf2: h.sf2,
            jitter,
            prec,
            diag_a: Vec::new(),
            diag_p: Vec::new(),
        };
        m.diag_a = (0..m.coords.len()).map(|k| m.sigma(k, k) + noise).collect();
        m.diag_p = (0..m.coords.len()).map(|k| m.prec.get(k, k)).collect();
        m
    }

    /// Sigma between B's cells `k1` and `k2`.
    #[inline]
    fn sigma(&self, k1: usize, k2: usize) -> f64 {
        let r = self
            .kernel
            .corr(sq_dist(self.coords[k1], self.coords[k2]), self.ell);
        let (a, b) = (self.col[k1], self.col[k2]);
        self.sf2 * (r - dot(self.v.col_as_slice(a), self.v.col_as_slice(b)))
    }

    /// I(y_S; y_{B\S} | data) / |S| for B's cells `s` (distinct), exactly: the two
    /// |S| x |S| log-determinants by Cholesky factors grown a cell at a time; `None` for no
    /// cells or a failed factorisation.
    #[cfg(test)]
    fn score(&self, s: &[usize], buf: &mut Exact) -> Option<f64> {
        match self.exact(s, None, buf) {
            Outcome::Score(v) => Some(v),
            Outcome::Below | Outcome::Failed => None,
        }
    }

    /// [`Model::score`], given up as soon as it cannot reach `floor.1`: `floor.0` holds the
    /// terms of [`bounds`] for each cell of `s`, and after each cell the exact terms so far
    /// plus the bounds of the rest bound the score from above.
    fn exact(&self, s: &[usize], floor: Option<(&[f64], f64)>, buf: &mut Exact) -> Outcome {
        let k = s.len();
        if k == 0 {
            return Outcome::Failed;
        }
        buf.la.clear();
        buf.la.resize(k * k, 0.0);
        buf.lp.clear();
        buf.lp.resize(k * k, 0.0);
        let mut rest: f64 = floor.map_or(0.0, |(t, _)| t.iter().sum());
        let mut sum = 0.0;
        for j in 0..k {
            // Row j of both factors: L_j,<j = (L_<j^-1 m_<j)^T, pivot m_jj - |L_j,<j|^2.
            for i in 0..j {
                buf.la[j * k + i] = self.sigma(s[j], s[i]);
                buf.lp[j * k + i] = self.prec.get(s[j], s[i]);
            }
            let pa = forward_row(&mut buf.la, k, j, self.diag_a[s[j]]);
            let pp = forward_row(&mut buf.lp, k, j, self.diag_p[s[j]]);
            if !(pa > 0.0 && pp > 0.0) {
                return Outcome::Failed;
            }
            sum += pa.ln() + pp.ln();
            if let Some((terms, best)) = floor {
                rest -= terms[j];
                let bound = 0.5 * (sum + rest) / k as f64;
                if bound + BOUND_SLACK * (1.0 + bound.abs()) < best {
                    return Outcome::Below;
                }
            }
        }
        Outcome::Score(0.5 * sum / k as f64)
    }
}

/// Buffers of [`Model::exact`]: the two factors, row-major k x k.
#[derive(Debug, Default)]
struct Exact {
    la: Vec<f64>,
    lp: Vec<f64>,
}

/// What [`Model::exact`] found.
enum Outcome {
    Score(f64),
    /// Below the floor: it cannot win.
    Below,
    /// A factorisation failed.
    Failed,
}

/// Cells before it that each cell of a candidate is conditioned on in [`bounds`]: on the
/// paper's smooth fields four leave one to twenty candidates per waypoint to score exactly
/// out of five thousand on a 101 x 51 grid (two leave a thousand).
const WINDOW: usize = 4;

/// The window of the second, tighter bound of a candidate that the first leaves in
/// contention ([`contenders`]): long segments late in a mission on a 201 x 101 grid come
/// within 0.03 of the best score by the first bound and end 0.1 below it.
const FINE_WINDOW: usize = 12;

/// Entries (A, P) between pairs of B's cells, each computed once per waypoint (the
/// candidates' windows meet the same pairs again and again: the cells on a ray from the
/// vehicle). A pair lives in a block of [`MEMO_SLOTS`] slots of its first cell, so that a
/// cell's pairs share a few cache lines; a pair that finds its block full is computed
/// again each time it is asked for.
struct PairMemo {
    /// (other cell + 1, A, P); 0: empty.
    slots: Vec<(u32, f64, f64)>,
}

/// Slots per cell of [`PairMemo`]: the cells a few places before a cell on the paths
/// through it (from one vehicle position, all in about one direction).
const MEMO_SLOTS: usize = 16;

impl PairMemo {
    fn new(cells: usize) -> PairMemo {
        PairMemo {
            slots: vec![(0, 0.0, 0.0); cells * MEMO_SLOTS],
        }
    }

    /// (A, P) between B's cells `home` and `other`.
    #[inline]
    fn get(&mut self, model: &Model, home: usize, other: usize) -> (f64, f64) {
        let block = &mut self.slots[home * MEMO_SLOTS..][..MEMO_SLOTS];
        let tag = other as u32 + 1;
        let start = (other.wrapping_mul(0x9E37_79B9) >> 7) % MEMO_SLOTS;
        for t in 0..MEMO_SLOTS {
            let slot = &mut block[(start + t) % MEMO_SLOTS];
            if slot.0 == tag {
                return (slot.1, slot.2);
            }
            if slot.0 == 0 {
                let (a, p) = (model.sigma(home, other), model.prec.get(home, other));
                *slot = (tag, a, p);
                return (a, p);
            }
        }
        (model.sigma(home, other), model.prec.get(home, other))
    }
}

/// The last pivot of the Cholesky of the small k x k matrix `m` (row-major, lower
/// triangle read), overwritten: the conditional variance of the last variable given the
/// others, or NaN when a pivot is not positive. Plain loops: k is at most
/// [`FINE_WINDOW`] + 1.
fn last_pivot(m: &mut [f64], k: usize) -> f64 {
    let mut last = f64::NAN;
    for i in 0..k {
        for j in 0..=i {
            let mut v = m[i * k + j];
            for q in 0..j {
                v -= m[i * k + q] * m[j * k + q];
            }
            if i == j {
                if v.is_nan() || v <= 0.0 {
                    return f64::NAN;
                }
                last = v;
                m[i * k + i] = v.sqrt();
            } else {
                m[i * k + j] = v / m[j * k + j];
            }
        }
    }
    last
}

/// Each cell's term of the bounds: its log conditional variances (under A and under P)
/// given the few cells before it on its path, from entries computed once each. The cells
/// of the current path are pushed one at a time, each with its entries to the cells
/// before it ([`Windows::push`]), so that a window's matrix is read from its rows.
struct Windows {
    memo: PairMemo,
    /// Per cell of the current path, once asked for: (A, P) with the cell q + 1 places
    /// before it at q.
    rows: Vec<Option<[(f64, f64); FINE_WINDOW]>>,
    /// The terms of [`WINDOW`]-cell windows met before, [`TERM_SLOTS`] per cell: the cells
    /// before it (`u32::MAX` for none) and the term. The paths through a cell all come from
    /// the vehicle's position, so most meet it after the same few cells.
    terms: Vec<Option<([u32; WINDOW], f64)>>,
    ma: Vec<f64>,
    mp: Vec<f64>,
}

/// Slots per cell of [`Windows`]' terms.
const TERM_SLOTS: usize = 8;

impl Windows {
    fn new(cells: usize) -> Windows {
        let w = FINE_WINDOW + 1;
        Windows {
            memo: PairMemo::new(cells),
            rows: Vec::new(),
            terms: vec![None; cells * TERM_SLOTS],
            ma: vec![0.0; w * w],
            mp: vec![0.0; w * w],
        }
    }

    /// Keeps the first `k` cells of the current path.
    fn truncate(&mut self, k: usize) {
        self.rows.truncate(k);
    }

    /// Appends the last cell of `path` (whose other cells are the current path) and
    /// returns its term given up to `window` (at most [`FINE_WINDOW`], the same for every
    /// cell of the path) cells before it: +inf when a conditional variance is not a
    /// positive number (a candidate through it is then scored exactly).
    fn push(&mut self, model: &Model, path: &[usize], window: usize) -> f64 {
        let j = path.len() - 1;
        debug_assert_eq!(self.rows.len(), j);
        self.rows.push(None);
        let w = window.min(j);
        let c = path[j];
        if window != WINDOW {
            return self.term(model, path, w);
        }
        let mut before = [u32::MAX; WINDOW];
        for (q, b) in before.iter_mut().enumerate().take(w) {
            *b = path[j - 1 - q] as u32;
        }
        let block = c * TERM_SLOTS;
        let start = (before[0] as usize).wrapping_mul(0x9E37_79B9) >> 7;
        let mut free = None;
        for t in 0..TERM_SLOTS {
            let at = block + (start + t) % TERM_SLOTS;
            match self.terms[at] {
                Some((b, term)) if b == before => return term,
                Some(_) => {}
                None => {
                    free = Some(at);
                    break;
                }
            }
        }
        let term = self.term(model, path, w);
        if let Some(at) = free {
            self.terms[at] = Some((before, term));
        }
        term
    }

    /// The term of the last cell of the current path given the `w` cells before it.
    fn term(&mut self, model: &Model, path: &[usize], w: usize) -> f64 {
        let j = path.len() - 1;
        // The window's cells are path[j - w..=j]; entry (r, q), r > q, is row r's at r - q
        // (a row holds its cell's entries with up to w cells before it).
        for at in j - w..=j {
            if self.rows[at].is_none() {
                let mut row = [(0.0, 0.0); FINE_WINDOW];
                for (q, r) in row.iter_mut().enumerate().take(w.min(at)) {
                    *r = self.memo.get(model, path[at], path[at - 1 - q]);
                }
                self.rows[at] = Some(row);
            }
        }
        let k = w + 1;
        for r in 0..k {
            let at = j - w + r;
            let row = self.rows[at].as_ref().expect("formed above");
            for q in 0..r {
                let (a, p) = row[r - q - 1];
                self.ma[r * k + q] = a;
                self.mp[r * k + q] = p;
            }
            self.ma[r * k + r] = model.diag_a[path[at]];
            self.mp[r * k + r] = model.diag_p[path[at]];
        }
        let (a, p) = (last_pivot(&mut self.ma, k), last_pivot(&mut self.mp, k));
        if a.is_finite() && p.is_finite() {
            a.ln() + p.ln()
        } else {
            f64::INFINITY
        }
    }
}

/// An upper bound on every candidate's score (B's cells `seqs`, each in path order; -inf
/// for a sequence with a cell outside B, which is never scored). A log-determinant is the
/// sum of each cell's log conditional variance given the cells before it
/// (log det M_SS = sum_j log(M_jj - M_j,<j M_<j,<j^-1 M_<j,j)), and conditioning on fewer
/// cells never lowers a variance: given only the [`WINDOW`] cells before it, each term is
/// at least the exact one, for A = Sigma + noise I and P alike, so score(S) <= bound(S).
/// The candidates are walked in lexicographic order so that those sharing a prefix share
/// its terms.
fn bounds(model: &Model, seqs: &[&[usize]], windows: &mut Windows) -> Vec<f64> {
    let mut order: Vec<usize> = (0..seqs.len()).collect();
    order.sort_by(|&a, &b| seqs[a].cmp(seqs[b]));
    // Along the current path: its cells and the running sum of terms (index j: the first j).
    let mut path: Vec<usize> = Vec::new();
    let mut sums: Vec<f64> = vec![0.0];
    let mut out = vec![f64::NEG_INFINITY; seqs.len()];
    for i in order {
        let seq = seqs[i];
        if seq.is_empty() || seq.contains(&usize::MAX) {
            continue;
        }
        let common = path.iter().zip(seq).take_while(|(a, b)| a == b).count();
        path.truncate(common);
        sums.truncate(common + 1);
        windows.truncate(common);
        for &c in &seq[common..] {
            path.push(c);
            let term = windows.push(model, &path, WINDOW);
            sums.push(sums[path.len() - 1] + term);
        }
        out[i] = 0.5 * sums[seq.len()] / seq.len() as f64;
    }
    out
}

/// The candidates' exact scores that can be the best (the rest are left out): in the
/// order of their bounds `ub`, until no bound is left within reach of the best score so
/// far; each is bounded again with [`FINE_WINDOW`] cells and, if still in reach, scored
/// exactly, given up as soon as it cannot reach the best ([`Model::exact`]).
fn contenders(
    model: &Model,
    seqs: &[&[usize]],
    ub: &[f64],
    windows: &mut Windows,
) -> Vec<(usize, f64)> {
    let mut order: Vec<usize> = (0..seqs.len()).collect();
    order.sort_by(|&a, &b| ub[b].total_cmp(&ub[a]));
    let mut out: Vec<(usize, f64)> = Vec::new();
    let mut best = f64::NEG_INFINITY;
    let (mut buf, mut terms) = (Exact::default(), Vec::new());
    for i in order {
        if ub[i] == f64::NEG_INFINITY || ub[i] + BOUND_SLACK * (1.0 + ub[i].abs()) < best {
            break;
        }
        let s = seqs[i];
        terms.clear();
        windows.truncate(0);
        terms.extend((1..=s.len()).map(|j| windows.push(model, &s[..j], FINE_WINDOW)));
        let fine = 0.5 * terms.iter().sum::<f64>() / s.len() as f64;
        if fine + BOUND_SLACK * (1.0 + fine.abs()) < best {
            continue;
        }
        // Without a finite best nothing is given up (a term of +inf gives no floor).
        let floor = (best.is_finite() && terms.iter().all(|t| t.is_finite()))
            .then_some((terms.as_slice(), best));
        match model.exact(s, floor, &mut buf) {
            Outcome::Score(v) => {
                best = best.max(v);
                out.push((i, v));
            }
            Outcome::Below => {}
            Outcome::Failed => out.push((i, f64::NAN)),
        }
    }
    out
}

/// How far above a candidate's bound its exact score may come by rounding (the bound and
/// the Cholesky round differently), relative to the bound's size.
const BOUND_SLACK: f64 = 1e-9;

/// B, the cells both S and B lie in: the unrevealed water (land is never revealed and
/// never scored), as flat indices; each grid cell's place in B (`usize::MAX` outside it);
/// B's grid coordinates.
fn unrevealed_water(view: &MissionView<'_>) -> (Vec<usize>, Vec<usize>, Vec<[f64; 2]>) {
    let grid = view.grid;
    let land = view.chart.land();
    let cells: Vec<usize> = (0..grid.len())
        .filter(|&i| !view.revealed[i] && !land.is_some_and(|l| l[i]))
        .collect();
    let mut place = vec![usize::MAX; grid.len()];
    for (k, &i) in cells.iter().enumerate() {
        place[i] = k;
    }
    let all = grid.all_coords(CoordFrame::Grid);
    let coords = cells.iter().map(|&i| all[i]).collect();
    (cells, place, coords)
}

impl Planner for Mi {
    fn name(&self) -> &str {
        "mi"
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        let gp = match self.refit.fit(view, &self.gp, rng) {
            Ok(gp) => gp,
            Err(d) => return Ok(*d),
        };
        let grid = view.grid;
        let (unrevealed, place, coords) = unrevealed_water(view);
        let sn2 = gp.hyper().sn2;
        let land = view.chart.land();
        // V over B; or, while the hyperparameters are held between refits, over all the
        // water, kept and extended by the new samples' rows.
        let (v, col) = if self.refit.interval() > 1 {
            let water: Vec<usize> = (0..grid.len())
                .filter(|&i| !land.is_some_and(|l| l[i]))
                .collect();
            let all = grid.all_coords(CoordFrame::Grid);
            let xq: Vec<[f64; 2]> = water.iter().map(|&i| all[i]).collect();
            let mut at = vec![usize::MAX; grid.len()];
            for (k, &i) in water.iter().enumerate() {
                at[i] = k;
            }
            let col: Vec<usize> = unrevealed.iter().map(|&i| at[i]).collect();
            (self.refit.kept_factor(&gp, &xq), col)
        } else {
            gp.posterior_factor_into(&coords, &mut self.factor);
            (&self.factor, (0..unrevealed.len()).collect())
        };
        let (prec, noise, jitter) =
            match grid_precision(grid, &gp, &unrevealed, view.revealed, land) {
                Some(p) => (p, sn2, 0.0),
                None => {
                    if unrevealed.len() > DENSE_MAX_CELLS {
                        return Err(crate::Error::invalid(
                            "mi",
                            format!(
                                "{} unrevealed cells need P by a Cholesky of that order \
                                 (more land than water left or than {LAND_MAX_CELLS} cells, \
                                 a Matern kernel, jitter in the fit or samples off the \
                                 revealed cells), refused above {DENSE_MAX_CELLS}",
                                unrevealed.len()
                            ),
                        ));
                    }
                    let vb = Mat::from_fn(v.nrows(), col.len(), |i, k| v[(i, col[k])]);
                    gp.posterior_covariance_from_factor(&coords, &vb, &mut self.sigma);
                    let b: Vec<usize> = (0..unrevealed.len()).collect();
                    let Some(p) = Precision::new(self.sigma.as_ref(), &b, sn2) else {
                        return Ok(Decision {
                            waypoint: random_cell(view, rng),
                            fit: Some(gp.report().clone()),
                            suggestion: None,
                            note: Some(StepNote::PrecisionFailed {
                                cells: unrevealed.len(),
                                jitter: JITTERS[JITTERS.len() - 1],
                            }),
                        });
                    };
                    let (noise, jitter) = (p.noise, p.jitter);
                    (Prec::Dense(p), noise, jitter)
                }
            };
        let model = Model::new(&gp, coords, (v, col), noise, jitter, prec);
        let cands: Vec<(Cell, Vec<usize>)> = paced_candidates(view)
            .into_iter()
            .map(|(cell, s)| (cell, s.iter().map(|&i| place[i]).collect()))
            .collect();
        let seqs: Vec<&[usize]> = cands.iter().map(|(_, s)| s.as_slice()).collect();
        let mut windows = Windows::new(model.coords.len());
        let ub = bounds(&model, &seqs, &mut windows);

        let mut exact = contenders(&model, &seqs, &ub, &mut windows);
        // The first in cell order of the best, as over every candidate: none left out can
        // reach it.
        exact.sort_by_key(|&(i, _)| i);
        let scored = exact.into_iter().map(|(i, score)| (cands[i].0, score));
        let mut d = best_scored(scored, &gp, view, rng);
        if model.jitter > 0.0 {
            d.note = Some(StepNote::PrecisionJitter {
                jitter: model.jitter,
                sn2,
                then: d.note.take().map(Box::new),
            });
        }
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::fit_or_fallback;

    /// A covariance matrix from its lower triangle, by rows.
    fn sym(n: usize, lower: &[f64]) -> Mat<f64> {
        let mut m = Mat::<f64>::zeros(n, n);
        let mut k = 0;
        for i in 0..n {
            for j in 0..=i {
                m[(i, j)] = lower[k];
                m[(j, i)] = lower[k];
                k += 1;
            }
        }
        m
    }

    /// log det of a small matrix given in full, by Cholesky.
    fn logdet(a: &Mat<f64>, idx: &[usize]) -> f64 {
        logdet_spd(idx.len(), |i, j| a[(idx[i], idx[j])], &mut Vec::new()).unwrap()
    }

    #[test]
    fn mi_on_a_3_point_case_equals_its_closed_form() {
        let sigma = sym(3, &[2.0, 0.9, 1.5, -0.4, 0.6, 1.2]);
        let sn2 = 0.3;
        let all = [0, 1, 2];
        let prec = Precision::new(sigma.as_ref(), &all, sn2).unwrap();
        assert_eq!(prec.jitter, 0.0);

        // S = {0}: 1/2 ln((s00 + sn2) / (s00 + sn2 - c^T M^-1 c)), M = Sigma_RR + sn2 I.
        let (m11, m12, m22) = (sigma[(1, 1)] + sn2, sigma[(1, 2)], sigma[(2, 2)] + sn2);
        let (c1, c2) = (sigma[(0, 1)], sigma[(0, 2)]);
        let det = m11 * m22 - m12 * m12;
        let quad = (m22 * c1 * c1 - 2.0 * m12 * c1 * c2 + m11 * c2 * c2) / det;
        let a00 = sigma[(0, 0)] + sn2;
        let closed = 0.5 * (a00 / (a00 - quad)).ln();
        let mi = prec.mutual_information(sigma.as_ref(), &[0]).unwrap();
        assert!((mi - closed).abs() <= 1e-12, "{mi} vs {closed}");
        assert!(closed > 0.0);
        // The score is per new cell: one cell here.
        assert_eq!(prec.score(sigma.as_ref(), &[0]), Some(mi));

        // S = {0, 2}, R = {1}: 1/2 ln(det A_S det A_R / det A) with A = Sigma + sn2 I.
        let mut a = sigma.clone();
        for i in 0..3 {
            a[(i, i)] += sn2;
        }
        let closed2 = 0.5 * (logdet(&a, &[0, 2]) + logdet(&a, &[1]) - logdet(&a, &all));
        let mi2 = prec.mutual_information(sigma.as_ref(), &[0, 2]).unwrap();
        assert!((mi2 - closed2).abs() <= 1e-12, "{mi2} vs {closed2}");
        // Order of the cells does not matter; the score divides by |S| = 2.
        let mi2r = prec.mutual_information(sigma.as_ref(), &[2, 0]).unwrap();
        assert!((mi2r - mi2).abs() <= 1e-12);
        assert!((prec.score(sigma.as_ref(), &[0, 2]).unwrap() - mi2 / 2.0).abs() <= 1e-15);
        // Revealing all of B leaves nothing to inform: MI 0.
        let mi3 = prec.mutual_information(sigma.as_ref(), &all).unwrap();
        assert!(mi3.abs() <= 1e-12, "{mi3}");
    }

    #[test]
    fn mi_restricted_to_the_unrevealed_cells_ignores_the_revealed_ones() {
        // B = {0, 1, 3} of 4 cells: the same as the 3-cell problem on B alone.
        let sigma = sym(4, &[2.0, 0.9, 1.5, 0.7, 0.2, 1.1, -0.4, 0.6, 0.3, 1.2]);
        let sn2 = 0.25;
        let b = [0, 1, 3];
        let sub = Mat::from_fn(3, 3, |i, j| sigma[(b[i], b[j])]);
        let full = Precision::new(sigma.as_ref(), &b, sn2).unwrap();
        let alone = Precision::new(sub.as_ref(), &[0, 1, 2], sn2).unwrap();
        let x = full.mutual_information(sigma.as_ref(), &[3, 0]).unwrap();
        let y = alone.mutual_information(sub.as_ref(), &[2, 0]).unwrap();
        assert!((x - y).abs() <= 1e-12, "{x} vs {y}");
        // A revealed cell is not a candidate cell.
        assert_eq!(full.mutual_information(sigma.as_ref(), &[2]), None);
    }

    /// I(y_S; y_{B\S} | data) = H(y_S | data) - H(y_S | data, y_{B\S}): checked against a
    /// fresh GP (new Cholesky) on the samples plus every other unrevealed cell, at the same
    /// hyperparameters.
    #[test]
    fn mi_equals_the_entropy_drop_of_a_fresh_posterior_on_the_rest() {
        use crate::gp::{Gp, Hyper, Tuning};
        let g = crate::Grid::new(9, 6, 10.0, -118.5, 34.086).unwrap();
        let xy: Vec<[f64; 2]> = g.cells().map(|c| g.xy_grid(c)).collect();
        let seen: Vec<usize> = [(0, 5), (1, 4), (2, 3), (6, 1), (8, 0)]
            .iter()
            .map(|&(c, r)| g.index(crate::Cell::new(c, r)))
            .collect();
        let h = Hyper {
            ell: 25.0,
            sf2: 4.0,
            sn2: 0.05,
        };
        let fixed = GpConfig {
            tuning: Tuning::Fixed,
            init: h,
            ..GpConfig::planner()
        };
        let x: Vec<[f64; 2]> = seen.iter().map(|&i| xy[i]).collect();
        let y: Vec<f64> = (0..x.len()).map(|i| (i as f64 * 0.7).sin() * 3.0).collect();
        let sigma = Gp::fit(&x, &y, &fixed).unwrap().posterior_covariance(&xy);
        let b: Vec<usize> = (0..g.len()).filter(|i| !seen.contains(i)).collect();
        let prec = Precision::new(sigma.as_ref(), &b, h.sn2).unwrap();
        assert_eq!(prec.jitter, 0.0);
        let noisy = |m: &Mat<f64>, idx: &[usize]| {
            logdet_spd(
                idx.len(),
                |i, j| m[(idx[i], idx[j])] + if i == j { h.sn2 } else { 0.0 },
                &mut Vec::new(),
            )
            .unwrap()
        };
        for s in [
            vec![g.index(crate::Cell::new(4, 4))],
            vec![20, 21, 22, 30],
            vec![9, 53, 40],
        ] {
            let mi = prec.mutual_information(sigma.as_ref(), &s).unwrap();
            let mut x2 = x.clone();
            let mut y2 = y.clone();
            for &i in b.iter().filter(|i| !s.contains(i)) {
                x2.push(xy[i]);
                y2.push(0.0);
            }
            let xs: Vec<[f64; 2]> = s.iter().map(|&i| xy[i]).collect();
            let after = Gp::fit(&x2, &y2, &fixed).unwrap().posterior_covariance(&xs);
            let all: Vec<usize> = (0..s.len()).collect();
            let brute = 0.5 * (noisy(&sigma, &s) - noisy(&after, &all));
            assert!(
                (mi - brute).abs() <= 1e-9 * brute.abs().max(1.0),
                "{s:?}: {mi} vs {brute}"
            );
            assert!(mi > 0.0);
        }
    }

    /// The samples of the test grid's missions: these cells, with values.
    fn grid_case(
        seen: &[(usize, usize)],
        h: crate::gp::Hyper,
    ) -> (crate::Grid, Vec<bool>, Vec<[f64; 2]>, Vec<f64>, GpConfig) {
        let g = crate::Grid::new(9, 6, 10.0, -118.5, 34.086).unwrap();
        let mut revealed = vec![false; g.len()];
        let x: Vec<[f64; 2]> = seen
            .iter()
            .map(|&(c, r)| {
                revealed[g.index(crate::Cell::new(c, r))] = true;
                g.xy_grid(crate::Cell::new(c, r))
            })
            .collect();
        let y: Vec<f64> = (0..x.len()).map(|i| (i as f64 * 0.9).cos() * 2.0).collect();
        let fixed = GpConfig {
            tuning: crate::gp::Tuning::Fixed,
            init: h,
            ..GpConfig::planner()
        };
        (g, revealed, x, y, fixed)
    }

    /// Every entry of P by the grid's structure equals the direct form's, to 1e-8 of its
    /// largest diagonal entry.
    fn assert_same_precision(grid: &Prec, direct: &Precision, case: &str) {
        let n = direct.p.nrows();
        let scale = (0..n).map(|k| direct.p[(k, k)]).fold(0.0, f64::max);
        for k2 in 0..n {
            for k1 in k2..n {
                let (a, d) = (grid.get(k1, k2), direct.p[(k1, k2)]);
                assert!(
                    (a - d).abs() <= 1e-8 * scale,
                    "{case} ({k1}, {k2}): grid {a} vs direct {d}"
                );
            }
        }
    }

    /// The grid form's P (the B block of J^-1 over the whole grid, by Kronecker eigenvectors)
    /// equals the inverse of Sigma_BB + sn2 I formed from the posterior by a Cholesky.
    #[test]
    fn the_grid_form_of_p_equals_the_inverse_of_the_noisy_posterior_covariance() {
        let seen = [(0, 5), (1, 4), (2, 3), (6, 1), (8, 0), (4, 4), (5, 2)];
        for h in [
            crate::gp::Hyper {
                ell: 25.0,
                sf2: 4.0,
                sn2: 0.05,
            },
            crate::gp::Hyper {
                ell: 55.0,
                sf2: 2.7,
                sn2: 2.7e-5,
            },
            crate::gp::Hyper {
                ell: 8.0,
                sf2: 1.0,
                sn2: 0.3,
            },
        ] {
            let (g, revealed, x, y, cfg) = grid_case(&seen, h);
            let gp = Gp::fit(&x, &y, &cfg).unwrap();
            let b: Vec<usize> = (0..g.len()).filter(|&i| !revealed[i]).collect();
            let coords: Vec<[f64; 2]> = b.iter().map(|&i| g.xy_grid(g.cell(i))).collect();
            let sigma = gp.posterior_covariance(&coords);
            let local: Vec<usize> = (0..b.len()).collect();
            let direct = Precision::new(sigma.as_ref(), &local, h.sn2).unwrap();
            let grid = grid_precision(&g, &gp, &b, &revealed, None).expect("grid form applies");
            assert_same_precision(&grid, &direct, &format!("{h:?}"));
            let v = gp.posterior_factor(&coords);
            let all: Vec<usize> = (0..coords.len()).collect();
            let model = Model::new(&gp, coords.clone(), (&v, all), h.sn2, 0.0, grid);
            for s in [vec![0], vec![3, 4, 5], vec![10, 20, 30, 40]] {
                let (a, d) = (
                    model.score(&s, &mut Exact::default()).unwrap(),
                    direct.score(sigma.as_ref(), &s).unwrap(),
                );
                assert!(
                    (a - d).abs() <= 1e-8 * d.abs().max(1.0),
                    "{h:?} {s:?}: {a} vs {d}"
                );
            }
        }
    }

    /// With land, P from Q less the land's Schur correction equals the inverse of the
    /// noisy posterior covariance over the unrevealed water formed by a Cholesky; with more
    /// land than unrevealed water the grid form stands aside.
    #[test]
    fn the_grid_form_with_land_equals_the_inverse_over_the_water() {
        let seen = [(0, 5), (1, 4), (2, 3), (6, 1), (8, 0), (4, 4), (5, 2)];
        let h = crate::gp::Hyper {
            ell: 25.0,
            sf2: 4.0,
            sn2: 0.05,
        };
        let (g, revealed, x, y, cfg) = grid_case(&seen, h);
        let land: Vec<bool> = (0..g.len())
            .map(|i| !revealed[i] && (i % g.cols() == 3 && i / g.cols() < 4 || i == 50))
            .collect();
        let gp = Gp::fit(&x, &y, &cfg).unwrap();
        let b: Vec<usize> = (0..g.len()).filter(|&i| !revealed[i] && !land[i]).collect();
        let coords: Vec<[f64; 2]> = b.iter().map(|&i| g.xy_grid(g.cell(i))).collect();
        let sigma = gp.posterior_covariance(&coords);
        let local: Vec<usize> = (0..b.len()).collect();
        let direct = Precision::new(sigma.as_ref(), &local, h.sn2).unwrap();
        let grid = grid_precision(&g, &gp, &b, &revealed, Some(&land)).expect("grid form applies");
        assert!(matches!(grid, Prec::GridLand(..)));
        assert_same_precision(&grid, &direct, "land");
        let mostly_land: Vec<bool> = (0..g.len()).map(|i| !revealed[i] && i % 5 != 0).collect();
        let b2: Vec<usize> = (0..g.len())
            .filter(|&i| !revealed[i] && !mostly_land[i])
            .collect();
        assert!(grid_precision(&g, &gp, &b2, &revealed, Some(&mostly_land)).is_none());
    }

    /// The identity needs the samples to be the revealed cells, once each, under SE and
    /// without jitter: otherwise the planner takes the Cholesky.
    #[test]
    fn the_grid_form_is_refused_where_its_identity_does_not_hold() {
        let h = crate::gp::Hyper {
            ell: 25.0,
            sf2: 4.0,
            sn2: 0.05,
        };
        let seen = [(0, 5), (1, 4), (2, 3), (6, 1)];
        let (g, revealed, x, y, cfg) = grid_case(&seen, h);
        let b: Vec<usize> = (0..g.len()).filter(|&i| !revealed[i]).collect();
        let gp = Gp::fit(&x, &y, &cfg).unwrap();
        assert!(grid_precision(&g, &gp, &b, &revealed, None).is_some());
        // A cell sampled twice.
        let (mut x2, mut y2) = (x.clone(), y.clone());
        x2.push(x[1]);
        y2.push(0.5);
        let gp = Gp::fit(&x2, &y2, &cfg).unwrap();
        assert!(grid_precision(&g, &gp, &b, &revealed, None).is_none());
        // A revealed cell without its sample.
        let gp = Gp::fit(&x[..3], &y[..3], &cfg).unwrap();
        assert!(grid_precision(&g, &gp, &b, &revealed, None).is_none());
        // A sample off the cell centres.
        let mut x3 = x.clone();
        x3[2][0] += 0.5;
        let gp = Gp::fit(&x3, &y, &cfg).unwrap();
        assert!(grid_precision(&g, &gp, &b, &revealed, None).is_none());
        // A Matern kernel does not factorise over the axes.
        let matern = GpConfig {
            kernel: Kernel::Matern52,
            ..cfg
        };
        let gp = Gp::fit(&x, &y, &matern).unwrap();
        assert!(grid_precision(&g, &gp, &b, &revealed, None).is_none());
        // Noise too small beside the signal for the eigenvalues' rounding.
        let tiny = GpConfig {
            init: crate::gp::Hyper { sn2: 1e-7, ..h },
            ..cfg
        };
        let gp = Gp::fit(&x, &y, &tiny).unwrap();
        assert!(grid_precision(&g, &gp, &b, &revealed, None).is_none());
    }

    #[test]
    fn mi_is_nonnegative_and_zero_when_the_segment_is_independent_of_the_rest() {
        // A random covariance G G^T / n of 12 cells, several segments.
        let n = 12;
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let g = Mat::from_fn(n, n, |_, _| next());
        let sigma = Mat::from_fn(n, n, |i, j| {
            (0..n).map(|k| g[(i, k)] * g[(j, k)]).sum::<f64>() / n as f64
        });
        let b: Vec<usize> = (0..n).collect();
        let prec = Precision::new(sigma.as_ref(), &b, 0.01).unwrap();
        for s in [vec![0], vec![3, 4], vec![1, 5, 9], vec![2, 6, 7, 8, 10, 11]] {
            let mi = prec.mutual_information(sigma.as_ref(), &s).unwrap();
            assert!(mi > 0.0, "{s:?}: {mi}");
        }

        // Block diagonal: cells {0, 1, 2} independent of {3, 4, 5}.
        let mut block = Mat::<f64>::zeros(6, 6);
        let a = sym(3, &[2.0, 0.9, 1.5, -0.4, 0.6, 1.2]);
        let c = sym(3, &[1.0, 0.5, 0.8, 0.2, 0.1, 0.6]);
        for i in 0..3 {
            for j in 0..3 {
                block[(i, j)] = a[(i, j)];
                block[(i + 3, j + 3)] = c[(i, j)];
            }
        }
        let prec = Precision::new(block.as_ref(), &[0, 1, 2, 3, 4, 5], 0.1).unwrap();
        let zero = prec.mutual_information(block.as_ref(), &[0, 1, 2]).unwrap();
        assert!(zero.abs() <= 1e-12, "{zero}");
        let zero = prec.mutual_information(block.as_ref(), &[5, 4, 3]).unwrap();
        assert!(zero.abs() <= 1e-12, "{zero}");
        // Within a block it is positive.
        assert!(prec.mutual_information(block.as_ref(), &[0]).unwrap() > 0.0);
    }

    #[test]
    fn a_numerically_singular_covariance_is_regularised_by_the_noise_or_jitter() {
        // Rank one: the latent MI is undefined, the noisy one finite.
        let v = [1.0, 0.999, 0.998, 0.997];
        let sigma = Mat::from_fn(4, 4, |i, j| v[i] * v[j]);
        let prec = Precision::new(sigma.as_ref(), &[0, 1, 2, 3], 1e-3).unwrap();
        assert_eq!(prec.jitter, 0.0);
        let mi = prec.mutual_information(sigma.as_ref(), &[1]).unwrap();
        assert!(mi.is_finite() && mi > 0.0);
        // With no noise at all the Cholesky fails and the jitter takes over, no panic.
        let prec = Precision::new(sigma.as_ref(), &[0, 1, 2, 3], 0.0).unwrap();
        assert!(prec.jitter > 0.0);
        assert!(
            prec.mutual_information(sigma.as_ref(), &[1])
                .unwrap()
                .is_finite()
        );
        // NaN in Sigma: no jitter helps, None.
        let mut bad = sigma.clone();
        bad[(2, 1)] = f64::NAN;
        assert!(Precision::new(bad.as_ref(), &[0, 1, 2, 3], 1e-3).is_none());
    }

    #[test]
    fn an_mi_mission_stays_within_its_budget_and_waypoints() {
        let run = crate::planner::small_mission_keeps_the_rules(&mut Mi::default());
        assert_eq!(run.who, "mi");
    }

    /// Missions on three fields: the small smooth one, a wavier one on a 17 x 9 grid, and
    /// that grid with a wall of land (P then by a Cholesky: no grid form).
    fn brute_force_cases() -> Vec<(crate::Field, crate::path::MissionConfig)> {
        let (smooth, cfg) = crate::planner::small_mission();
        let g = crate::Grid::new(17, 9, 10.0, -118.5, 34.086).unwrap();
        let wavy: Vec<f64> = g
            .cells()
            .map(|c| (c.col as f64 * 0.9).sin() * (c.row as f64 * 0.7).cos() + 0.1 * c.col as f64)
            .collect();
        let land: Vec<bool> = g.cells().map(|c| c.col == 8 && c.row < 6).collect();
        let cfg2 = crate::path::MissionConfig {
            budget: 45,
            max_waypoints: 9,
            ..cfg
        };
        vec![
            (smooth, cfg),
            (crate::Field::new(g, wavy.clone()).unwrap(), cfg2),
            (crate::Field::with_land(g, wavy, land).unwrap(), cfg2),
        ]
    }

    /// Every waypoint of a mission is the argmax over every candidate of the direct form's
    /// score (Sigma over the whole grid, P by a Cholesky over the unrevealed water): the
    /// bounds leave out only candidates that cannot win, and Sigma and P entry by entry
    /// are the direct form's.
    #[test]
    fn each_waypoint_is_the_argmax_of_the_direct_scores_of_every_candidate() {
        for (case, (field, cfg)) in brute_force_cases().into_iter().enumerate() {
            let g = *field.grid();
            let run = crate::simulate::run_planner(&field, 1, &mut Mi::default(), cfg, 3).unwrap();
            let mut m = crate::path::Mission::new(field, cfg).unwrap();
            let mut rng = crate::rng::stream(0, "unused", 0);
            m.tell(run.waypoints[0]).unwrap();
            for &next in &run.waypoints[1..] {
                let view = m.view();
                let gp = fit_or_fallback(&view, &GpConfig::planner(), &mut rng).unwrap();
                let full = gp.posterior_covariance(&g.all_coords(CoordFrame::Grid));
                let land = view.chart.land();
                let b: Vec<usize> = (0..g.len())
                    .filter(|&i| !view.revealed[i] && !land.is_some_and(|l| l[i]))
                    .collect();
                let prec = Precision::new(full.as_ref(), &b, gp.hyper().sn2).unwrap();
                let scored = paced_candidates(&view)
                    .into_iter()
                    .map(|(cell, s)| (cell, prec.score(full.as_ref(), &s).unwrap_or(f64::NAN)));
                let want = best_scored(scored, &gp, &view, &mut rng).waypoint;
                assert_eq!(
                    next,
                    want,
                    "case {case}, after {} waypoints",
                    view.waypoints.len()
                );
                m.tell(next).unwrap();
            }
            assert!(run.waypoints.len() >= 3, "{:?}", run.waypoints);
        }
    }

    /// Both bounds are at least every candidate's exact score, and the fine one is no
    /// looser than the coarse one, at every state of the missions above.
    #[test]
    fn the_bounds_are_never_below_the_exact_score() {
        let mut checked = 0;
        for (field, cfg) in brute_force_cases() {
            let run = crate::simulate::run_planner(&field, 1, &mut Mi::default(), cfg, 3).unwrap();
            let mut m = crate::path::Mission::new(field, cfg).unwrap();
            let mut rng = crate::rng::stream(0, "unused", 0);
            for &next in &run.waypoints {
                let view = m.view();
                if let Ok(gp) = fit_or_fallback(&view, &GpConfig::planner(), &mut rng) {
                    let (cells, place, coords) = unrevealed_water(&view);
                    let sigma = gp.posterior_covariance(&coords);
                    let b: Vec<usize> = (0..cells.len()).collect();
                    let p = Precision::new(sigma.as_ref(), &b, gp.hyper().sn2).unwrap();
                    let noise = p.noise;
                    let v = gp.posterior_factor(&coords);
                    let model = Model::new(&gp, coords, (&v, b), noise, 0.0, Prec::Dense(p));
                    let seqs: Vec<Vec<usize>> = paced_candidates(&view)
                        .into_iter()
                        .map(|(_, s)| s.iter().map(|&i| place[i]).collect())
                        .collect();
                    let refs: Vec<&[usize]> = seqs.iter().map(Vec::as_slice).collect();
                    let mut windows = Windows::new(cells.len());
                    let coarse = bounds(&model, &refs, &mut windows);
                    for (s, &ub) in refs.iter().zip(&coarse) {
                        let exact = model.score(s, &mut Exact::default()).unwrap();
                        windows.truncate(0);
                        let fine = 0.5
                            * (1..=s.len())
                                .map(|j| windows.push(&model, &s[..j], FINE_WINDOW))
                                .sum::<f64>()
                            / s.len() as f64;
                        let slack = 1e-9 * (1.0 + exact.abs());
                        assert!(ub + slack >= fine, "coarse {ub} < fine {fine}");
                        assert!(fine + slack >= exact, "fine {fine} < exact {exact}");
                        checked += 1;
                    }
                }
                m.tell(next).unwrap();
            }
        }
        assert!(checked > 500, "{checked} candidates");
    }
}
