//! `variance_rate`: the waypoint whose segment removes the most posterior variance from the
//! whole field per cell of budget it spends.
//!
//! Before each waypoint the planner GP is refitted from the paper's start (as `entropy`
//! does); with those hyperparameters fixed, observing the new cells S of a candidate
//! segment (noise variance sn2 each) lowers the summed latent variance over the grid by
//! exactly Delta(S) = tr(Sigma_{:,S} (Sigma_SS + sn2 I)^-1 Sigma_{S,:})
//!               = tr((Sigma_SS + sn2 I)^-1 (Sigma^2)_SS),
//! with Sigma the posterior covariance over the grid's cells. The score is Delta(S) / |S|.
//!
//! Per cell, short hops score best, and 40 one-cell hops would leave most of the budget of
//! 190 unspent; so a candidate must reveal at least ceil(budget left / waypoints left)
//! cells (5 at the start of the paper's mission), the pace at which the budget is spent by
//! the last waypoint. When no candidate reveals that many, those revealing the most compete.
//!
//! On a grid of up to [`DENSE_MAX_CELLS`] Sigma is formed once per waypoint. Early in a
//! mission all of Sigma^2 is formed too, from the grid's Kronecker structure
//! ([`square_on_grid`]); later, the entries of Sigma^2 a candidate needs are dot products of
//! Sigma's columns, each computed once per waypoint. On a larger grid both are read entry by
//! entry for the cells the candidates touch ([`Local`]). Candidates are scored
//! incrementally, cell by cell, sharing the work of common prefixes ([`Growing`]).
//!
//! A `segment_cap` of k scores only the candidates that reveal at most k times the pace: an
//! approximation for large areas, where the longest of up to 20,000 candidates cost most
//! (their Sigma^2 blocks grow with the square of their cells) and the score has no bound to
//! prune them with; it is recorded in the run's planner options.
//!
//! `lookahead` is the same planner scoring plans of several waypoints: a plan's score is
//! the reduction of all the cells it reveals over their number, the planner follows the
//! `beam` best steps at each level beyond the first, and it executes the first waypoint of
//! the best plan, then replans. A plan's later steps are scored given its earlier cells
//! observed ([`Conditioned`]), at the order of their own cells.

use faer::Mat;

use super::algebra::cholesky::{Entries, Growing, forward, reductions};
use super::algebra::factored::Local;
use super::algebra::kronecker::square_on_grid;
use super::algebra::{pair_count, pair_index};
use super::{Decision, Planner, Refit, best_scored};
use crate::gp::{GpConfig, Kernel};
use crate::linalg::dot;
use crate::path::{Chart, MissionView, newly_revealed, out_of_metres, reach, within};
use crate::rng::Rng;
use crate::{Cell, CoordFrame, Result};

/// Plans by variance reduction per newly revealed cell (see the module documentation).
#[derive(Debug, Clone)]
pub struct VarianceRate {
    /// The planner's GP (the paper's planner GP), refitted as `refit` says.
    pub gp: GpConfig,
    /// Waypoints per plan scored (1: `variance_rate`; more: `lookahead`).
    pub depth: usize,
    /// First steps (and, deeper, steps) looked into beyond the first level.
    pub beam: usize,
    /// When its GP's hyperparameters are optimised (every waypoint unless set).
    pub refit: Refit,
    /// Score only the candidates that reveal at most this many times the pace (see the
    /// module documentation); `None` scores every candidate, exactly.
    pub segment_cap: Option<usize>,
    /// Grid cells above which Sigma is read entry by entry instead of formed
    /// ([`DENSE_MAX_CELLS`]; lower in tests, to compare the two).
    dense_max_cells: usize,
    sigma: Mat<f64>,
    square: SquareCache,
    grow: Growing,
}

impl VarianceRate {
    /// A one-step planner (`variance_rate`) with GP configuration `gp`.
    pub fn new(gp: GpConfig) -> Self {
        Self::lookahead(gp, 1, 1)
    }

    /// A planner that scores plans of `depth` waypoints, following the `beam` best steps
    /// (`lookahead`; depth 1 is `variance_rate`).
    pub fn lookahead(gp: GpConfig, depth: usize, beam: usize) -> Self {
        VarianceRate {
            gp,
            depth: depth.max(1),
            beam: beam.max(1),
            refit: Refit::default(),
            segment_cap: None,
            dense_max_cells: DENSE_MAX_CELLS,
            sigma: Mat::zeros(0, 0),
            square: SquareCache::default(),
            grow: Growing::default(),
        }
    }
}

impl Default for VarianceRate {
    fn default() -> Self {
        VarianceRate::new(GpConfig::planner())
    }
}

/// Entries of Sigma^2: all of them from [`square_on_grid`] early in a mission, else computed
/// on demand, once each per Sigma (symmetric: each unordered pair kept once); an entry is
/// current when its stamp equals the generation, so nothing is cleared between waypoints.
#[derive(Debug, Clone, Default)]
struct SquareCache {
    /// All of Sigma^2, column-major.
    full: Option<Vec<f64>>,
    order: usize,
    values: Vec<f64>,
    stamp: Vec<u32>,
    generation: u32,
}

impl SquareCache {
    /// Forgets every entry: a new Sigma of order `m`, whose square is `full` if known.
    fn reset(&mut self, m: usize, full: Option<Vec<f64>>) {
        self.full = full;
        self.order = m;
        if self.full.is_some() {
            return;
        }
        let pairs = pair_count(m);
        if self.values.len() != pairs || self.generation == u32::MAX {
            self.values = vec![0.0; pairs];
            self.stamp = vec![0; pairs];
            self.generation = 0;
        }
        self.generation += 1;
    }

    /// (Sigma^2)_ij = sum_k Sigma_ik Sigma_kj = column i . column j.
    #[inline(always)]
    fn get(&mut self, sigma: &Mat<f64>, i: usize, j: usize) -> f64 {
        if let Some(full) = &self.full {
            return full[i + self.order * j];
        }
        // Each unordered pair once: (a, b), a <= b.
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        let at = pair_index(b, a);
        if self.stamp[at] != self.generation {
            let (ca, cb) = (sigma.col_as_slice(a), sigma.col_as_slice(b));
            self.values[at] = dot(ca, cb);
            self.stamp[at] = self.generation;
        }
        self.values[at]
    }
}

/// Grid cells up to which `variance_rate` and `lookahead` form Sigma over every cell (and,
/// early in a mission, Sigma^2 beside it); above it they read both entry by entry from the
/// samples' vectors of the cells their candidates touch ([`Local`]), which at 101 x 51
/// cells is 2.3 times faster and a quarter of the memory (docs/results/issue28). The
/// paper's grid stays below it, so its runs are unchanged.
pub const DENSE_MAX_CELLS: usize = 2_000;

/// Grid cells up to which Sigma may still be formed whole when it cannot be read from the
/// grid's axes (a Matern kernel, GPML's coincident noise): 0.8 GB at this size.
pub const DENSE_LIMIT: usize = 10_000;

/// Samples up to which [`square_on_grid`] forms all of Sigma^2: its cost grows with n, the
/// on-demand dot products' with the budget left (longer plans need more entries), so the
/// full square pays early in a mission and not late. The crossover was measured
/// (docs/results/issue12/README.md); remeasure before moving it.
const FULL_SQUARE_MAX_SAMPLES: usize = 60;

/// The posterior at the mission's present state.
struct Posterior<'a> {
    sigma: &'a Mat<f64>,
    square: &'a mut SquareCache,
}

impl Entries for Posterior<'_> {
    #[inline(always)]
    fn prepare(&mut self, _c: usize) {}

    #[inline(always)]
    fn cov(&mut self, p: usize, c: usize) -> f64 {
        self.sigma[(p, c)]
    }

    #[inline(always)]
    fn square(&mut self, p: usize, c: usize) -> f64 {
        self.square.get(self.sigma, p, c)
    }

    #[inline(always)]
    fn column(&mut self, path: &[usize], c: usize, cov: &mut Vec<f64>, sq: &mut Vec<f64>) {
        cov.clear();
        sq.clear();
        for &p in path {
            cov.push(self.sigma[(p, c)]);
            sq.push(self.square.get(self.sigma, p, c));
        }
    }
}

impl Entries for &Local<'_> {
    #[inline(always)]
    fn prepare(&mut self, _c: usize) {}

    #[inline(always)]
    fn cov(&mut self, p: usize, c: usize) -> f64 {
        Local::cov(self, p, c)
    }

    #[inline(always)]
    fn square(&mut self, p: usize, c: usize) -> f64 {
        Local::square(self, p, c)
    }

    #[inline(always)]
    fn column(&mut self, path: &[usize], c: usize, cov: &mut Vec<f64>, sq: &mut Vec<f64>) {
        cov.clear();
        sq.clear();
        for &p in path {
            cov.push(Local::cov(self, p, c));
            sq.push(Local::square(self, p, c));
        }
    }
}

/// The present posterior: formed (small grids) or entry by entry from the samples'
/// vectors of the cells touched (large ones, [`Local`]).
enum Base<'a> {
    Dense(Posterior<'a>),
    Factored(&'a Local<'a>),
}

impl Entries for Base<'_> {
    #[inline(always)]
    fn prepare(&mut self, c: usize) {
        match self {
            Base::Dense(e) => e.prepare(c),
            Base::Factored(e) => Entries::prepare(e, c),
        }
    }

    #[inline(always)]
    fn cov(&mut self, p: usize, c: usize) -> f64 {
        match self {
            Base::Dense(e) => e.cov(p, c),
            Base::Factored(e) => Entries::cov(e, p, c),
        }
    }

    #[inline(always)]
    fn square(&mut self, p: usize, c: usize) -> f64 {
        match self {
            Base::Dense(e) => e.square(p, c),
            Base::Factored(e) => Entries::square(e, p, c),
        }
    }

    #[inline(always)]
    fn column(&mut self, path: &[usize], c: usize, cov: &mut Vec<f64>, sq: &mut Vec<f64>) {
        match self {
            Base::Dense(e) => e.column(path, c, cov, sq),
            Base::Factored(e) => Entries::column(e, path, c, cov, sq),
        }
    }
}

/// The posterior once a plan's earlier cells S are observed too (noise sn2 each), so that
/// a plan's later steps are scored at the order of their own cells, not of all the plan's:
/// with A = Sigma_SS + sn2 I = L L^T, Z = L^-1 Sigma_{S,.}, R = Z Sigma = L^-1 (Sigma^2)_{S,.}
/// and M = Z Z^T = L^-1 (Sigma^2)_SS L^-T,
/// Sigma' = Sigma - Z^T Z and Sigma'^2 = Sigma^2 - R^T Z - Z^T R + Z^T M Z, so
/// Sigma'_pc = Sigma_pc - z_p . z_c and (Sigma'^2)_pc = (Sigma^2)_pc + [z_p; r_p] . [M z_c - r_c; -z_c];
/// and Delta(S + X) = Delta(S) + Delta'(X), Delta' the reduction under Sigma'.
/// A cell's columns are formed when it is first appended (O(k^2), k = |S|).
struct Conditioned<'a> {
    base: Base<'a>,
    /// S.
    cells: Vec<usize>,
    /// L, row-major k x k.
    l: Vec<f64>,
    /// M, row-major k x k.
    m: Vec<f64>,
    /// [z_c; r_c] as column c (length 2k).
    left: Vec<f64>,
    /// [M z_c - r_c; -z_c] as column c.
    right: Vec<f64>,
    ready: Vec<bool>,
    /// [z_p; r_p] for the cells p of the path last asked for, row by row (contiguous, so
    /// that a column's entries are dot products over one small block).
    block: Vec<f64>,
    block_cells: Vec<usize>,
}

impl<'a> Conditioned<'a> {
    /// `base` given the cells `cells` observed, or `None` if Sigma_SS + sn2 I is not
    /// positive definite.
    fn new(mut base: Base<'a>, order: usize, cells: &[usize], sn2: f64) -> Option<Conditioned<'a>> {
        let k = cells.len();
        let a = Mat::from_fn(k, k, |i, j| {
            base.cov(cells[i], cells[j]) + if i == j { sn2 } else { 0.0 }
        });
        let factor = a.llt(faer::Side::Lower).ok()?;
        let lower = factor.L();
        let l: Vec<f64> = (0..k * k).map(|at| lower[(at / k, at % k)]).collect();
        // M = L^-1 G L^-T, G = (Sigma^2)_SS: solve L Y = G, then M = (L^-1 Y^T)^T = L^-1 Y^T
        // (Y^T = G L^-T, and M is symmetric).
        let mut y = vec![0.0; k * k];
        for j in 0..k {
            let mut col: Vec<f64> = cells.iter().map(|&p| base.square(p, cells[j])).collect();
            forward(&l, k, &mut col);
            for i in 0..k {
                y[i * k + j] = col[i];
            }
        }
        // Row i of Y is column i of Y^T; L^-1 Y^T column by column.
        let mut m = vec![0.0; k * k];
        for i in 0..k {
            let mut col = y[i * k..(i + 1) * k].to_vec();
            forward(&l, k, &mut col);
            for (r, v) in col.iter().enumerate() {
                m[r * k + i] = *v;
            }
        }
        Some(Conditioned {
            base,
            cells: cells.to_vec(),
            l,
            m,
            left: vec![0.0; 2 * k * order],
            right: vec![0.0; 2 * k * order],
            ready: vec![false; order],
            block: Vec::new(),
            block_cells: Vec::new(),
        })
    }
}

impl Entries for Conditioned<'_> {
    #[inline(always)]
    fn prepare(&mut self, c: usize) {
        if self.ready[c] {
            return;
        }
        let k = self.cells.len();
        let (left, right) = (
            &mut self.left[2 * k * c..][..2 * k],
            &mut self.right[2 * k * c..][..2 * k],
        );
        for (i, &p) in self.cells.iter().enumerate() {
            left[i] = self.base.cov(p, c);
            left[k + i] = self.base.square(p, c);
        }
        forward(&self.l, k, &mut left[..k]);
        forward(&self.l, k, &mut left[k..]);
        for i in 0..k {
            right[i] = dot(&self.m[i * k..(i + 1) * k], &left[..k]) - left[k + i];
            right[k + i] = -left[i];
        }
        self.ready[c] = true;
    }

    #[inline(always)]
    fn cov(&mut self, p: usize, c: usize) -> f64 {
        let k = self.cells.len();
        self.base.cov(p, c) - dot(&self.left[2 * k * p..][..k], &self.left[2 * k * c..][..k])
    }

    #[inline(always)]
    fn square(&mut self, p: usize, c: usize) -> f64 {
        let k = self.cells.len();
        self.base.square(p, c)
            + dot(
                &self.left[2 * k * p..][..2 * k],
                &self.right[2 * k * c..][..2 * k],
            )
    }

    #[inline(always)]
    fn column(&mut self, path: &[usize], c: usize, cov: &mut Vec<f64>, sq: &mut Vec<f64>) {
        let w = 2 * self.cells.len();
        let k = w / 2;
        // The rows still valid are those of the path's unchanged prefix.
        let keep = self
            .block_cells
            .iter()
            .zip(path)
            .take_while(|(a, b)| a == b)
            .count();
        self.block_cells.truncate(keep);
        self.block.truncate(keep * w);
        for &p in &path[keep..] {
            self.block_cells.push(p);
            self.block.extend_from_slice(&self.left[w * p..][..w]);
        }
        self.base.column(path, c, cov, sq);
        let (zc, right) = (&self.left[w * c..][..k], &self.right[w * c..][..w]);
        for (i, row) in self.block.chunks_exact(w).enumerate() {
            cov[i] -= dot(&row[..k], zc);
            sq[i] += dot(row, right);
        }
    }
}

/// A plan's state after some waypoints: where it is, what is seen, what is left, and the
/// cells it has revealed since the mission's present position.
#[derive(Debug, Clone)]
struct Node {
    position: Cell,
    revealed: Vec<bool>,
    budget_left: usize,
    waypoints_left: usize,
    /// Track length left under a budget in metres.
    metres_left: Option<f64>,
    seq: Vec<usize>,
    /// Delta(seq).
    delta: f64,
}

impl Node {
    /// The mission's present state: nothing planned yet.
    fn root(view: &MissionView<'_>) -> Node {
        Node {
            position: view.position,
            revealed: view.revealed.to_vec(),
            budget_left: view.budget_left,
            waypoints_left: view.waypoints_left,
            metres_left: view.metres_left,
            seq: Vec::new(),
            delta: 0.0,
        }
    }

    /// The state after the next waypoint `cell`, which reveals `new`, the whole plan then
    /// removing `delta`.
    fn after(&self, chart: &Chart<'_>, cell: Cell, new: &[usize], delta: f64) -> Node {
        let mut child = self.clone();
        if let Some(left) = self.metres_left {
            // The leg as the Mission will drive it, cut where the metres run out.
            let path = chart
                .routes_from(self.position)
                .route(chart, cell)
                .unwrap_or_else(|| vec![cell]);
            let (reached, along) = within(chart.grid(), &path, Some(left));
            child.metres_left = Some(if reached < path.len() {
                0.0
            } else {
                left - along
            });
        }
        for &q in new {
            child.revealed[q] = true;
        }
        child.position = cell;
        child.budget_left -= new.len();
        child.waypoints_left -= 1;
        child.seq.extend_from_slice(new);
        child.delta = delta;
        child
    }
}

/// The next waypoints from the mission's present state with the cells (flat indices) each
/// would reveal, those that keep the pace (see the module documentation), in cell order.
/// Shared by the planners that score segments.
pub(super) fn paced_candidates(view: &MissionView<'_>) -> Vec<(Cell, Vec<usize>)> {
    expansions(&view.chart, &Node::root(view), None)
}

/// The next waypoints from `node` with the cells each would reveal, those that keep the
/// pace and, under a `cap`, reveal at most `cap` times it.
fn expansions(chart: &Chart<'_>, node: &Node, cap: Option<usize>) -> Vec<(Cell, Vec<usize>)> {
    if node.budget_left == 0
        || node.waypoints_left == 0
        || out_of_metres(chart.grid(), node.metres_left)
    {
        return Vec::new();
    }
    let grid = chart.grid();
    let routes = chart.routes_from(node.position);
    let all: Vec<(Cell, Vec<usize>)> = grid
        .cells()
        .filter(|&c| c != node.position)
        .filter_map(|c| {
            let path = routes.route(chart, c)?;
            let reached = reach(grid, &path, node.metres_left);
            let (cells, _) =
                newly_revealed(grid, &node.revealed, node.budget_left, &path[..reached]);
            Some((c, cells.iter().map(|q| grid.index(*q)).collect()))
        })
        .collect();
    let pace = node.budget_left.div_ceil(node.waypoints_left);
    let most = all.iter().map(|(_, s)| s.len()).max().unwrap_or(0);
    let least = pace.min(most).max(1);
    let longest = cap.map_or(usize::MAX, |k| k.saturating_mul(least));
    all.into_iter()
        .filter(|(_, s)| s.len() >= least && s.len() <= longest)
        .collect()
}

/// The scoring of plans at fixed hyperparameters: every sequence's reduction per cell.
struct Search<'a> {
    chart: Chart<'a>,
    posterior: Source<'a>,
    sn2: f64,
    grow: &'a mut Growing,
    beam: usize,
    cap: Option<usize>,
}

/// Where a search reads the present posterior from.
enum Source<'a> {
    Dense {
        sigma: &'a Mat<f64>,
        square: &'a mut SquareCache,
    },
    Factored(Box<Local<'a>>),
}

impl Source<'_> {
    fn base(&mut self) -> Base<'_> {
        match self {
            Source::Dense { sigma, square } => Base::Dense(Posterior { sigma, square }),
            Source::Factored(local) => Base::Factored(local),
        }
    }
}

impl Search<'_> {
    /// Each next waypoint from `node` with the best reduction per cell of any plan of up to
    /// `depth` waypoints that starts with it; beyond the first level only the `beam` best
    /// (by their own rate) are looked into, and only they are returned.
    fn scored(&mut self, node: &Node, depth: usize) -> Vec<(Cell, f64)> {
        let cands = expansions(&self.chart, node, self.cap);
        let seqs: Vec<Vec<usize>> = cands.iter().map(|(_, s)| s.clone()).collect();
        let order = self.chart.grid().len();
        if let Source::Factored(local) = &mut self.posterior {
            local.ensure(seqs.iter().flatten().chain(&node.seq).copied());
        }
        let base = self.posterior.base();
        // The new cells' reductions given the plan's earlier cells, Delta(seq + s) - Delta(seq).
        let deltas = if node.seq.is_empty() {
            reductions(&mut { base }, self.grow, &seqs, self.sn2)
        } else {
            match Conditioned::new(base, order, &node.seq, self.sn2) {
                Some(mut given) => reductions(&mut given, self.grow, &seqs, self.sn2),
                None => vec![None; seqs.len()],
            }
        };
        let rates: Vec<(usize, f64)> = deltas
            .iter()
            .enumerate()
            .filter_map(|(i, d)| {
                d.map(|d| {
                    (
                        i,
                        (node.delta + d) / (node.seq.len() + seqs[i].len()) as f64,
                    )
                })
            })
            .filter(|(_, r)| r.is_finite())
            .collect();
        if depth <= 1 {
            return rates.into_iter().map(|(i, r)| (cands[i].0, r)).collect();
        }
        let mut ranked = rates;
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        ranked.truncate(self.beam.max(1));
        ranked.sort_by_key(|x| x.0);
        ranked
            .into_iter()
            .map(|(i, own)| {
                let (cell, s) = &cands[i];
                let child = node.after(
                    &self.chart,
                    *cell,
                    s,
                    node.delta + deltas[i].unwrap_or(f64::NAN),
                );
                // The plan's score is that of its best continuation; a step after which
                // nothing is left to plan is scored alone.
                let deeper = self
                    .scored(&child, depth - 1)
                    .into_iter()
                    .map(|x| x.1)
                    .fold(f64::NEG_INFINITY, f64::max);
                (*cell, if deeper.is_finite() { deeper } else { own })
            })
            .collect()
    }
}

/// Relative difference below which two plans' scores count as equal.
const PLAN_TIE: f64 = 1e-10;

/// Gives every score within [`PLAN_TIE`] of the best the best's value, so that the first
/// such step in cell order wins. Two first steps that lead to the same cells (one's segment
/// passing through the other's waypoint) score the same plan, but each scores it given its
/// own first step ([`Conditioned`]), and rounding may split them.
fn tie_near_best(scored: &mut [(Cell, f64)]) {
    let best = scored
        .iter()
        .map(|x| x.1)
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if best.is_finite() {
        for (_, v) in scored.iter_mut() {
            if *v >= best - PLAN_TIE * best.abs() {
                *v = best;
            }
        }
    }
}

impl Planner for VarianceRate {
    fn name(&self) -> &str {
        if self.depth == 1 {
            "variance_rate"
        } else {
            "lookahead"
        }
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, rng: &mut Rng) -> Result<Decision> {
        let grid = view.grid;
        let separable = self.gp.kernel == Kernel::Se && !self.gp.coincident_noise;
        let large = grid.len() > self.dense_max_cells && separable;
        if !large && grid.len() > DENSE_LIMIT {
            return Err(crate::Error::invalid(
                self.name(),
                format!(
                    "reads Sigma from the grid's axes above {DENSE_LIMIT} cells, which needs \
                     the SE kernel and scikit-learn's latent posterior (not \
                     --coincident-noise); formed whole, {} cells would take {:.1} GB",
                    grid.len(),
                    (grid.len() * grid.len() * 8) as f64 / 1e9
                ),
            ));
        }
        let gp = match self.refit.fit(view, &self.gp, rng) {
            Ok(gp) => gp,
            Err(d) => return Ok(*d),
        };
        let h = gp.hyper();
        let posterior = if large {
            Source::Factored(Box::new(Local::new(grid, &gp)))
        } else {
            let coords = grid.all_coords(CoordFrame::Grid);
            let v = gp.posterior_factor(&coords);
            gp.posterior_covariance_from_factor(&coords, &v, &mut self.sigma);
            let full = (view.samples.len() <= FULL_SQUARE_MAX_SAMPLES)
                .then(|| square_on_grid(grid, &gp, &v, &self.sigma))
                .flatten();
            self.square.reset(self.sigma.nrows(), full);
            Source::Dense {
                sigma: &self.sigma,
                square: &mut self.square,
            }
        };
        let root = Node::root(view);
        let mut search = Search {
            chart: view.chart,
            posterior,
            sn2: h.sn2,
            grow: &mut self.grow,
            beam: self.beam,
            cap: self.segment_cap,
        };
        let mut scored = search.scored(&root, self.depth.max(1));
        if self.depth > 1 {
            tie_near_best(&mut scored);
        }
        Ok(best_scored(scored, &gp, view, rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Grid;
    use crate::gp::{Gp, Hyper, Tuning};

    /// Sigma read entry by entry (as above [`DENSE_MAX_CELLS`]) scores every plan as Sigma
    /// formed whole does, to rounding, at every state of a mission, one waypoint deep and
    /// two, with and without a cap; and `variance_rate` so chooses the same waypoints, at
    /// the paper's refits and with the hyperparameters held. (`lookahead`'s ties between
    /// two first steps leading to the same plan can fall either way at this rounding.)
    #[test]
    fn sigma_read_entry_by_entry_scores_as_sigma_formed_whole() {
        let (field, cfg) = crate::planner::small_mission();
        let run =
            crate::simulate::run_planner(&field, 1, &mut VarianceRate::default(), cfg, 3).unwrap();
        let mut m = crate::path::Mission::new(field.clone(), cfg).unwrap();
        let mut rng = crate::rng::stream(0, "unused", 0);
        let grid = *field.grid();
        let coords = grid.all_coords(CoordFrame::Grid);
        for &next in &run.waypoints {
            let view = m.view();
            if let Ok(gp) = crate::planner::fit_or_fallback(&view, &GpConfig::planner(), &mut rng) {
                let v = gp.posterior_factor(&coords);
                let sigma = gp.posterior_covariance(&coords);
                let sn2 = gp.hyper().sn2;
                // Both forms cancel terms as large as sf2^2 (R^2)_ii to reach Sigma^2, and the
                // score multiplies their rounding by (Sigma_SS + sn2 I)^-1, up to 1 / sn2.
                let axes =
                    crate::planner::algebra::kronecker::AxisCorrelations::se(&grid, gp.hyper().ell);
                let r2 = (&axes.rows * &axes.rows)[(0, 0)] * (&axes.cols * &axes.cols)[(0, 0)];
                let h = gp.hyper();
                let tol = 1e-12 * h.sf2.powi(2) * r2 * (1.0 + h.sf2 / h.sn2);
                for (depth, cap) in [(1, None), (2, None), (2, Some(2))] {
                    let (mut square, mut grow) = (SquareCache::default(), Growing::default());
                    let full = square_on_grid(&grid, &gp, &v, &sigma);
                    square.reset(sigma.nrows(), full);
                    let mut search = |posterior| {
                        let mut s = Search {
                            chart: view.chart,
                            posterior,
                            sn2,
                            grow: &mut grow,
                            beam: 3,
                            cap,
                        };
                        s.scored(&Node::root(&view), depth)
                    };
                    let dense = search(Source::Dense {
                        sigma: &sigma,
                        square: &mut square,
                    });
                    let local = search(Source::Factored(Box::new(Local::new(&grid, &gp))));
                    assert_eq!(dense.len(), local.len());
                    for ((c1, a), (c2, b)) in dense.iter().zip(&local) {
                        assert_eq!(c1, c2);
                        assert!(
                            (a - b).abs() <= tol,
                            "depth {depth} cap {cap:?} at {c1}: {a} {b} (tolerance {tol:e})"
                        );
                    }
                }
            }
            m.tell(next).unwrap();
        }
        for (every, cap) in [(1, None), (3, None), (3, Some(2))] {
            let mut dense = VarianceRate {
                refit: Refit::every(every),
                segment_cap: cap,
                ..VarianceRate::default()
            };
            let mut factored = VarianceRate {
                dense_max_cells: 0,
                ..dense.clone()
            };
            let a = crate::simulate::run_planner(&field, 1, &mut dense, cfg, 3).unwrap();
            let b = crate::simulate::run_planner(&field, 1, &mut factored, cfg, 3).unwrap();
            assert_eq!(a.waypoints, b.waypoints, "every {every} cap {cap:?}");
            assert_eq!(a.samples, b.samples, "every {every} cap {cap:?}");
        }
    }

    /// Under a cap of k, every segment the planner chooses reveals at most k times the pace
    /// (the budget left over the waypoints left) and at least the pace; a cap no candidate
    /// reaches changes nothing.
    #[test]
    fn a_segment_cap_of_k_keeps_every_chosen_segment_within_k_paces() {
        let (field, cfg) = crate::planner::small_mission();
        let exact =
            crate::simulate::run_planner(&field, 1, &mut VarianceRate::default(), cfg, 3).unwrap();
        let mut wide = VarianceRate {
            segment_cap: Some(1000),
            ..VarianceRate::default()
        };
        let same = crate::simulate::run_planner(&field, 1, &mut wide, cfg, 3).unwrap();
        assert_eq!(same.waypoints, exact.waypoints);
        for k in [1, 2] {
            let mut p = VarianceRate {
                segment_cap: Some(k),
                ..VarianceRate::default()
            };
            let run = crate::simulate::run_planner(&field, 1, &mut p, cfg, 3).unwrap();
            let mut seen = 0;
            for (i, st) in run.steps.iter().enumerate() {
                let pace = (cfg.budget - seen).div_ceil(cfg.max_waypoints - i);
                if st.fit.is_some() && !st.truncated && st.note.is_none() {
                    assert!(
                        st.revealed >= pace && st.revealed <= k * pace,
                        "cap {k}, step {i}: {} cells at pace {pace}",
                        st.revealed
                    );
                }
                seen = st.samples_after;
            }
        }
    }

    /// Above [`DENSE_LIMIT`] the planners run from Sigma's entries; a kernel the axes do not
    /// factor is refused by name at the first waypoint.
    #[test]
    fn a_large_grid_runs_from_the_factors_and_refuses_a_kernel_they_cannot_read() {
        let g = Grid::new(101, 100, 10.0, -118.5, 34.086).unwrap();
        let values = g
            .cells()
            .map(|c| (c.col as f64 / 9.0).sin() + (c.row as f64 / 13.0).cos())
            .collect();
        let field = crate::Field::new(g, values).unwrap();
        let cfg = crate::path::MissionConfig {
            budget: 20,
            max_waypoints: 4,
            start: None,
            budget_m: None,
        };
        let mut p = VarianceRate {
            segment_cap: Some(2),
            ..VarianceRate::default()
        };
        let run = crate::simulate::run_planner(&field, 1, &mut p, cfg, 1).unwrap();
        assert_eq!(run.samples.len(), 20);
        let matern = GpConfig {
            kernel: Kernel::Matern52,
            ..GpConfig::planner()
        };
        let err = crate::simulate::run_planner(&field, 1, &mut VarianceRate::new(matern), cfg, 1)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("above 10000 cells") && err.contains("SE kernel"),
            "{err}"
        );
    }

    /// The batch form of the reduction (the reference the incremental one is checked against):
    /// tr((Sigma_SS + sn2 I)^-1 (Sigma^2)_SS) from one k x k Cholesky.
    fn reduction(sigma: &Mat<f64>, sq: &mut SquareCache, s: &[usize], sn2: f64) -> Option<f64> {
        let k = s.len();
        // Cholesky of A = Sigma_SS + sn2 I, lower, row-major k x k.
        let mut l = vec![0.0; k * k];
        for i in 0..k {
            for j in 0..=i {
                let v = sigma[(s[i], s[j])] + if i == j { sn2 } else { 0.0 }
                    - dot(&l[i * k..i * k + j], &l[j * k..j * k + j]);
                if i == j {
                    if v.is_nan() || v <= 0.0 {
                        return None;
                    }
                    l[i * k + i] = v.sqrt();
                } else {
                    l[i * k + j] = v / l[j * k + j];
                }
            }
        }
        // tr(A^-1 G): solve A X = G column by column (rows of L are contiguous, so both
        // substitutions run along them) and sum the diagonal of X.
        let mut total = 0.0;
        let mut col = vec![0.0; k];
        for j in 0..k {
            for (i, c) in col.iter_mut().enumerate() {
                *c = sq.get(sigma, s[i], s[j]);
            }
            // Forward (L z = g) then back (L^T x = z) substitution: col <- A^-1 col.
            for i in 0..k {
                col[i] = (col[i] - dot(&l[i * k..i * k + i], &col[..i])) / l[i * k + i];
            }
            for i in (0..k).rev() {
                col[i] /= l[i * k + i];
                let xi = col[i];
                for (c, li) in col[..i].iter_mut().zip(&l[i * k..i * k + i]) {
                    *c -= li * xi;
                }
            }
            total += col[j];
        }
        Some(total)
    }

    /// Observing S lowers the summed posterior variance by exactly what `reduction` says:
    /// checked against a fresh GP (new Cholesky) on the samples plus S at the same
    /// hyperparameters.
    #[test]
    fn variance_reduction_equals_a_fresh_posterior() {
        let g = Grid::new(9, 6, 10.0, -118.5, 34.086).unwrap();
        let cells_xy: Vec<[f64; 2]> = g.cells().map(|c| g.xy_grid(c)).collect();
        let seen = [(0, 5), (1, 4), (2, 3), (6, 1), (8, 0)];
        let x: Vec<[f64; 2]> = seen
            .iter()
            .map(|&(c, r)| g.xy_grid(Cell::new(c, r)))
            .collect();
        let y: Vec<f64> = (0..x.len()).map(|i| (i as f64 * 0.7).sin() * 3.0).collect();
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
        let gp = Gp::fit(&x, &y, &fixed).unwrap();
        let sigma = gp.posterior_covariance(&cells_xy);
        let before: f64 = gp.predict(&cells_xy).var.iter().sum();
        for new in [
            vec![Cell::new(4, 4)],
            vec![
                Cell::new(3, 0),
                Cell::new(4, 1),
                Cell::new(5, 2),
                Cell::new(6, 3),
            ],
            vec![Cell::new(0, 0), Cell::new(8, 5), Cell::new(2, 3)],
        ] {
            let s: Vec<usize> = new.iter().map(|c| g.index(*c)).collect();
            let mut sq = SquareCache::default();
            sq.reset(sigma.nrows(), None);
            let delta = reduction(&sigma, &mut sq, &s, h.sn2).unwrap();
            // The incremental form, with its prefixes shared with other sequences, agrees.
            let mut prefix = s.clone();
            prefix.pop();
            let seqs = vec![s.clone(), prefix, vec![s[0], g.index(Cell::new(7, 2))]];
            let mut grow = Growing::default();
            let mut post = Posterior {
                sigma: &sigma,
                square: &mut sq,
            };
            let inc = reductions(&mut post, &mut grow, &seqs, h.sn2);
            assert!((inc[0].unwrap() - delta).abs() <= 1e-12 * before, "{new:?}");
            // Given its first half observed, the rest removes what the whole removes beyond it.
            let half = s.len().div_ceil(2);
            let first = reduction(&sigma, &mut sq, &s[..half], h.sn2).unwrap();
            let post = Posterior {
                sigma: &sigma,
                square: &mut sq,
            };
            let order = sigma.nrows();
            let mut given = Conditioned::new(Base::Dense(post), order, &s[..half], h.sn2).unwrap();
            let rest = reductions(&mut given, &mut grow, &[s[half..].to_vec()], h.sn2)[0];
            if s.len() > half {
                let rest = rest.unwrap();
                assert!(
                    (first + rest - delta).abs() <= 1e-12 * before,
                    "{new:?}: {first} + {rest} vs {delta}"
                );
            }
            let mut x2 = x.clone();
            let mut y2 = y.clone();
            for c in &new {
                x2.push(g.xy_grid(*c));
                y2.push(0.0);
            }
            let after: f64 = Gp::fit(&x2, &y2, &fixed)
                .unwrap()
                .predict(&cells_xy)
                .var
                .iter()
                .sum();
            assert!(
                ((before - after) - delta).abs() <= 1e-10 * before,
                "{new:?}: brute force {} vs {delta}",
                before - after
            );
        }
    }

    #[test]
    fn lookahead_with_depth_1_equals_variance_rate_and_depth_2_keeps_the_rules() {
        let g = Grid::new(12, 8, 10.0, -118.5, 34.086).unwrap();
        let values: Vec<f64> = g
            .cells()
            .map(|c| (c.col as f64 * 0.5).sin() * (c.row as f64 * 0.3).cos())
            .collect();
        let field = crate::Field::new(g, values).unwrap();
        let cfg = crate::path::MissionConfig {
            budget: 24,
            max_waypoints: 8,
            start: None,
            budget_m: None,
        };
        let run =
            |p: &mut VarianceRate| crate::simulate::run_planner(&field, 1, p, cfg, 5).unwrap();
        let one = run(&mut VarianceRate::default());
        let la1 = run(&mut VarianceRate::lookahead(GpConfig::planner(), 1, 4));
        assert_eq!(one.waypoints, la1.waypoints);
        let la2 = run(&mut VarianceRate::lookahead(GpConfig::planner(), 2, 3));
        assert_eq!(la2.samples.len(), 24);
        assert!(la2.waypoints.len() <= 8);
        assert_eq!(la2.who, "lookahead");
    }

    /// Depth 2 with a beam wider than the candidates scores every first step by its best
    /// two-step plan: checked against each plan's batch reduction over all its cells.
    #[test]
    fn two_step_plan_scores_equal_the_batch_reduction_of_each_plan() {
        let g = Grid::new(7, 5, 10.0, -118.5, 34.086).unwrap();
        let cells_xy: Vec<[f64; 2]> = g.cells().map(|c| g.xy_grid(c)).collect();
        let seen = [(0, 4), (1, 3), (2, 2), (5, 1)];
        let x: Vec<[f64; 2]> = seen
            .iter()
            .map(|&(c, r)| g.xy_grid(Cell::new(c, r)))
            .collect();
        let y: Vec<f64> = (0..x.len()).map(|i| (i as f64 * 0.9).cos() * 2.0).collect();
        let fixed = GpConfig {
            tuning: Tuning::Fixed,
            init: Hyper {
                ell: 22.0,
                sf2: 3.0,
                sn2: 0.02,
            },
            ..GpConfig::planner()
        };
        let gp = Gp::fit(&x, &y, &fixed).unwrap();
        let sigma = gp.posterior_covariance(&cells_xy);
        let sn2 = gp.hyper().sn2;
        let mut revealed = vec![false; g.len()];
        for &(c, r) in &seen {
            revealed[g.index(Cell::new(c, r))] = true;
        }
        let root = Node {
            position: Cell::new(5, 1),
            revealed,
            budget_left: 9,
            waypoints_left: 4,
            metres_left: None,
            seq: Vec::new(),
            delta: 0.0,
        };
        let (mut square, mut grow) = (SquareCache::default(), Growing::default());
        square.reset(sigma.nrows(), None);
        let mut search = Search {
            chart: Chart::open(&g),
            posterior: Source::Dense {
                sigma: &sigma,
                square: &mut square,
            },
            sn2,
            grow: &mut grow,
            beam: usize::MAX,
            cap: None,
        };
        let scored = search.scored(&root, 2);
        let firsts = expansions(&Chart::open(&g), &root, None);
        assert_eq!(scored.len(), firsts.len());
        let mut sq = SquareCache::default();
        sq.reset(sigma.nrows(), None);
        let mut seconds_seen = 0;
        for ((cell, score), (first, s1)) in scored.iter().zip(&firsts) {
            assert_eq!(cell, first);
            let child = root.after(&Chart::open(&g), *first, s1, f64::NAN);
            let seconds = expansions(&Chart::open(&g), &child, None);
            seconds_seen += seconds.len();
            let want = seconds
                .iter()
                .map(|(_, s2)| {
                    let plan: Vec<usize> = s1.iter().chain(s2).copied().collect();
                    reduction(&sigma, &mut sq, &plan, sn2).unwrap() / plan.len() as f64
                })
                .fold(f64::NEG_INFINITY, f64::max);
            let want = if want.is_finite() {
                want
            } else {
                reduction(&sigma, &mut sq, s1, sn2).unwrap() / s1.len() as f64
            };
            assert!(
                (score - want).abs() <= 1e-10 * want.abs(),
                "first step {first:?}: {score} vs {want}"
            );
        }
        assert!(seconds_seen > 100, "{seconds_seen} second steps");
    }

    #[test]
    fn plans_whose_scores_differ_by_rounding_tie_and_the_first_in_cell_order_wins() {
        let (a, b, c) = (Cell::new(1, 0), Cell::new(2, 0), Cell::new(3, 0));
        let mut scored = vec![(a, 2.7), (b, 2.7 * (1.0 + 4e-15)), (c, 2.7 * (1.0 + 1e-6))];
        tie_near_best(&mut scored);
        // c is ahead by far more than rounding: it stays the one best.
        assert_eq!(scored[2].1, 2.7 * (1.0 + 1e-6));
        assert!(scored[0].1 < scored[2].1 && scored[1].1 < scored[2].1);
        let mut scored = vec![(a, 2.7), (b, 2.7 * (1.0 + 4e-15)), (c, 1.0)];
        tie_near_best(&mut scored);
        assert_eq!(scored[0].1, scored[1].1);
        assert_eq!(scored[2].1, 1.0);
    }

    #[test]
    fn a_mission_stays_within_its_budget_and_waypoints() {
        crate::planner::small_mission_keeps_the_rules(&mut VarianceRate::default());
    }
}
