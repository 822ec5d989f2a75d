//! MATLAB's `griddata(x, y, v, xq, yq, 'v4')`: the biharmonic spline of Sandwell (1987).
//!
//! Green's function g(r) = r^2 (ln r - 1) with g(0) = 0; the weights solve G w = v exactly
//! (G_ij = g(|x_i - x_j|)) and the estimate at q is sum_j w_j g(|q - x_j|). As in MATLAB
//! there is no polynomial term, so the interpolant depends on the coordinate units
//! (g(s r) = s^2 g(r) + s^2 ln(s) r^2): callers pass raw metres or lon/lat degrees
//! ([`crate::CoordFrame`], [`crate::Grid::coords`]) and get MATLAB's answer for that frame.
//!
//! Duplicates follow MATLAB (`mergepoints2D`): points whose x differ by at most
//! `tol_x = ulp(0.5 (max x - min x))^(1/3)` and whose y differ by at most the same expression
//! in y are one point, carrying the mean of their values. On the study grid that tolerance is
//! about 3e-5 m in metres and 8e-7 degrees (0.07 m) in lon/lat, far below the 10 m cell
//! spacing, so in practice only identical cells merge.
//!
//! Points on a common rectangular lattice (grid cells, in either frame) take a fast path
//! ([`super::lattice`]): G and the estimates come from a table over integer offsets, with a
//! first-order correction that keeps them equal to the direct formula to rounding.
//!
//! One distinct point is an error: G = [0] is singular, and MATLAB and Octave 7.3 both return
//! NaN at the sample and +-Inf elsewhere (0 \ v = Inf) rather than a constant.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{Mat, MatMut, Par};

use super::lattice::{self, Plan};
use crate::{Error, Result};

/// Smallest accepted reciprocal condition number (1-norm estimate) of G. MATLAB warns
/// "singular to working precision" below the same level; here the fit refuses instead of
/// returning weights dominated by rounding.
pub const MIN_RCOND: f64 = f64::EPSILON;

/// How errors name the system V4 solves.
const V4_SYSTEM: &str = "V4 system G w = v";

/// A fitted biharmonic (V4) spline: merged sample points and their weights.
#[derive(Debug, Clone)]
pub struct V4 {
    xs: Vec<f64>,
    ys: Vec<f64>,
    weights: Vec<f64>,
    rcond: f64,
    lattice: bool,
}

/// Green's function of the biharmonic operator from the squared distance `d2`:
/// r^2 (ln r - 1) = d2 (ln(d2) / 2 - 1), which spares a square root; g(0) = 0.
#[inline(always)]
fn green_sq(d2: f64) -> f64 {
    if d2 > 0.0 {
        d2 * (0.5 * d2.ln() - 1.0)
    } else {
        0.0
    }
}

/// MATLAB's merge tolerance for one axis: ulp(0.5 * range)^(1/3).
fn merge_tol(coord: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = coord.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
        (lo.min(c), hi.max(c))
    });
    let half = 0.5 * (hi - lo);
    // ulp(a) for a >= 0: the gap to the next double (subnormal minimum at 0).
    let ulp = f64::from_bits(half.to_bits() + 1) - half;
    ulp.cbrt()
}

/// Merged points (first member's coordinates, order of first occurrence) and mean values.
fn merge_duplicates(points: &[[f64; 2]], values: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = points.len();
    let tol_x = merge_tol(points.iter().map(|p| p[0]));
    let tol_y = merge_tol(points.iter().map(|p| p[1]));
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by(|&a, &b| {
        points[a][0]
            .total_cmp(&points[b][0])
            .then(points[a][1].total_cmp(&points[b][1]))
            .then(a.cmp(&b))
    });
    // leader[i]: smallest original index of i's cluster; clusters grow from their
    // x-sorted first member so the sweep only looks ahead within tol_x.
    let mut leader = vec![usize::MAX; n];
    let mut members = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        if leader[i] != usize::MAX {
            continue;
        }
        members.clear();
        members.push(i);
        for &j in &order[k + 1..] {
            if points[j][0] - points[i][0] > tol_x {
                break;
            }
            if leader[j] == usize::MAX && (points[j][1] - points[i][1]).abs() <= tol_y {
                members.push(j);
            }
        }
        let first = *members.iter().min().unwrap_or(&i);
        for &m in &members {
            leader[m] = first;
        }
    }
    let mut slot = vec![usize::MAX; n];
    let (mut xs, mut ys, mut sums, mut counts) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let l = leader[i];
        if slot[l] == usize::MAX {
            slot[l] = xs.len();
            xs.push(points[l][0]);
            ys.push(points[l][1]);
            sums.push(0.0);
            counts.push(0usize);
        }
        sums[slot[l]] += values[i];
        counts[slot[l]] += 1;
    }
    let means = sums
        .iter()
        .zip(&counts)
        .map(|(s, &c)| s / c as f64)
        .collect();
    (xs, ys, means)
}

fn check_inputs(points: &[[f64; 2]], values: &[f64]) -> Result<()> {
    if points.is_empty() {
        return Err(Error::invalid("points", "no sample points"));
    }
    if points.len() != values.len() {
        return Err(Error::invalid(
            "values",
            format!("{} values for {} points", values.len(), points.len()),
        ));
    }
    if let Some(i) = points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(Error::invalid(
            "points",
            format!("point {i} is not finite: {:?}", points[i]),
        ));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(
            "values",
            format!("value {i} is not finite: {}", values[i]),
        ));
    }
    Ok(())
}

/// Copies the strict lower triangle of square `g` onto its upper triangle, in tiles so that
/// both the reads and the writes stay in cache (a plain strided mirror costs as much as
/// building the lower triangle).
fn mirror_lower(g: &mut Mat<f64>) {
    const T: usize = 16;
    let n = g.nrows();
    let mut tile = [0.0; T * T];
    for jb in (0..n).step_by(T) {
        let je = (jb + T).min(n);
        for ib in (jb..n).step_by(T) {
            let ie = (ib + T).min(n);
            // tile[(i - ib) * T + (j - jb)] = g[(i, j)], read column by column.
            for j in jb..je {
                let col = &g.col_as_slice(j)[ib..ie];
                for (i, &v) in col.iter().enumerate() {
                    tile[i * T + (j - jb)] = v;
                }
            }
            for i in ib..ie {
                let (lo, hi) = if ib == jb { (jb, i) } else { (jb, je) };
                let dst = &mut g.col_as_slice_mut(i)[lo..hi];
                dst.copy_from_slice(&tile[(i - ib) * T + (lo - jb)..(i - ib) * T + (hi - jb)]);
            }
        }
    }
}

/// Solves `lu x = b` in place (packed LU from `factor::lu_in_place`, row permutation `perm`).
fn lu_solve(
    lu: &Mat<f64>,
    perm: faer::perm::PermRef<'_, usize>,
    b: MatMut<'_, f64>,
    stack: &mut MemStack,
) {
    solve::solve_in_place(lu.as_ref(), lu.as_ref(), perm, b, Par::Seq, stack);
}

/// Hager-Higham estimate of ||G^-1||_1 from the LU factors, given the first two solves
/// already done (batched with the weights): `x0` = G^-1 (1/n, ..., 1/n) and `alt` = G^-1 b
/// for Higham's alternating test vector b ([`higham_alt`]). G is symmetric, so the
/// transposed solve the method needs is the plain solve.
fn inv_norm1_estimate(
    lu: &Mat<f64>,
    perm: faer::perm::PermRef<'_, usize>,
    stack: &mut MemStack,
    x0: &[f64],
    alt: &[f64],
) -> f64 {
    let n = lu.nrows();
    let mut x = Mat::<f64>::from_fn(n, 1, |i, _| x0[i]);
    let mut est = 0.0;
    for iter in 0..5 {
        if iter > 0 {
            lu_solve(lu, perm, x.as_mut(), stack);
        }
        let norm: f64 = x.col_as_slice(0).iter().map(|v| v.abs()).sum();
        if !norm.is_finite() {
            return f64::INFINITY;
        }
        if iter > 0 && norm <= est {
            break;
        }
        est = norm;
        for v in x.col_as_slice_mut(0) {
            *v = if *v >= 0.0 { 1.0 } else { -1.0 };
        }
        let xi = x.clone();
        lu_solve(lu, perm, x.as_mut(), stack);
        let (j, zj) = x
            .col_as_slice(0)
            .iter()
            .enumerate()
            .map(|(i, v)| (i, v.abs()))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        let ztx: f64 = (0..n).map(|i| x[(i, 0)] * xi[(i, 0)]).sum();
        if iter > 0 && zj <= ztx {
            break;
        }
        x = Mat::<f64>::zeros(n, 1);
        x[(j, 0)] = 1.0;
    }
    // Higham's extra test vector guards against the estimate missing alternating growth.
    let alt_est = 2.0 * alt.iter().map(|v| v.abs()).sum::<f64>() / (3.0 * n as f64);
    est.max(alt_est)
}

/// Higham's alternating test vector: (-1)^i (1 + i / (n - 1)).
fn higham_alt(i: usize, n: usize) -> f64 {
    let s = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
    s * (1.0 + i as f64 / (n.max(2) - 1) as f64)
}

impl V4 {
    /// Fits the spline: merges duplicate points (mean value), then solves G w = v by dense
    /// LU with partial pivoting (the LAPACK route Octave's `\` takes for this matrix).
    pub fn fit(points: &[[f64; 2]], values: &[f64]) -> Result<V4> {
        V4::fit_with(points, values, true)
    }

    /// [`V4::fit`], with the lattice table for G allowed or not (tests compare both).
    pub(crate) fn fit_with(points: &[[f64; 2]], values: &[f64], allow_lattice: bool) -> Result<V4> {
        check_inputs(points, values)?;
        let (xs, ys, v) = merge_duplicates(points, values);
        let n = xs.len();
        if n < 2 {
            // G = [0] is singular; MATLAB returns NaN/Inf here.
            return Err(Error::TooFewPoints {
                method: "V4",
                distinct: n,
                needed: 2,
            });
        }
        // ln dominates: compute the strict lower triangle once, column by column (contiguous
        // in faer's column-major storage), then mirror it.
        let mut g = Mat::<f64>::zeros(n, n);
        let on_lattice = allow_lattice && lattice::fill_lower(&xs, &ys, &mut g);
        for j in (0..n).filter(|_| !on_lattice) {
            let (xj, yj) = (xs[j], ys[j]);
            let col = &mut g.col_as_slice_mut(j)[j + 1..];
            for ((c, &xi), &yi) in col.iter_mut().zip(&xs[j + 1..]).zip(&ys[j + 1..]) {
                let (dx, dy) = (xi - xj, yi - yj);
                *c = green_sq(dx * dx + dy * dy);
            }
        }
        mirror_lower(&mut g);
        let norm1 = (0..n)
            .map(|j| g.col_as_slice(j).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);

        let mut perm_fwd = vec![0usize; n];
        let mut perm_inv = vec![0usize; n];
        let scratch = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 3, Par::Seq));
        let mut buf = MemBuffer::new(scratch);
        let stack = MemStack::new(&mut buf);
        let (_, perm) = factor::lu_in_place(
            g.as_mut(),
            &mut perm_fwd,
            &mut perm_inv,
            Par::Seq,
            stack,
            Default::default(),
        );
        if let Some(pivot) = (0..n).find(|&i| g[(i, i)] == 0.0 || !g[(i, i)].is_finite()) {
            return Err(Error::SingularSystem {
                system: V4_SYSTEM,
                size: n,
                pivot,
                value: g[(pivot, pivot)],
            });
        }
        // One three-column solve: the weights and the estimator's first two vectors.
        let mut b = Mat::<f64>::from_fn(n, 3, |i, k| match k {
            0 => v[i],
            1 => 1.0 / n as f64,
            _ => higham_alt(i, n),
        });
        lu_solve(&g, perm, b.as_mut(), stack);
        let inv_norm = inv_norm1_estimate(&g, perm, stack, b.col_as_slice(1), b.col_as_slice(2));
        let rcond = 1.0 / (norm1 * inv_norm);
        if rcond.is_nan() || rcond < MIN_RCOND {
            return Err(Error::IllConditioned {
                system: V4_SYSTEM,
                size: n,
                rcond,
                min_rcond: MIN_RCOND,
            });
        }
        let weights = b.col_as_slice(0).to_vec();
        if let Some(index) = weights.iter().position(|w| !w.is_finite()) {
            return Err(Error::NonFinite {
                what: "V4 weight",
                index,
                value: weights[index],
            });
        }
        Ok(V4 {
            xs,
            ys,
            weights,
            rcond,
            lattice: on_lattice,
        })
    }

    /// The spline at one point (exact at the merged samples; NaN if `q` is not finite).
    #[inline]
    pub fn evaluate_one(&self, q: [f64; 2]) -> f64 {
        // green_sq(NaN) is 0, so a non-finite query must be caught here, not by propagation.
        if !(q[0].is_finite() && q[1].is_finite()) {
            return f64::NAN;
        }
        // Four independent partial sums break the floating-point add dependency chain.
        let mut acc = [0.0; 4];
        let (xs, ys, ws) = (&self.xs, &self.ys, &self.weights);
        let n4 = xs.len() / 4 * 4;
        for j in (0..n4).step_by(4) {
            for l in 0..4 {
                let (dx, dy) = (q[0] - xs[j + l], q[1] - ys[j + l]);
                acc[l] += ws[j + l] * green_sq(dx * dx + dy * dy);
            }
        }
        for j in n4..xs.len() {
            let (dx, dy) = (q[0] - xs[j], q[1] - ys[j]);
            acc[0] += ws[j] * green_sq(dx * dx + dy * dy);
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// The spline at every query point, in order.
    pub fn evaluate(&self, queries: &[[f64; 2]]) -> Vec<f64> {
        let mut out = vec![0.0; queries.len()];
        self.fill(queries, &mut out, true);
        out
    }

    /// Evaluates into `out` (same length as `queries`) by the lattice plan when allowed and
    /// possible, else point by point.
    pub(crate) fn fill(&self, queries: &[[f64; 2]], out: &mut [f64], allow_lattice: bool) {
        let plan = allow_lattice
            .then(|| Plan::new(&self.xs, &self.ys, queries))
            .flatten();
        match plan {
            Some(p) => p.evaluate(&self.weights, out),
            None => {
                for (o, &q) in out.iter_mut().zip(queries) {
                    *o = self.evaluate_one(q);
                }
            }
        }
    }

    /// Whether [`V4::evaluate`] takes the lattice fast path for `queries` (diagnostics).
    pub fn evaluates_on_lattice(&self, queries: &[[f64; 2]]) -> bool {
        Plan::new(&self.xs, &self.ys, queries).is_some()
    }

    /// Whether G was built from the lattice table (diagnostics).
    pub fn fitted_on_lattice(&self) -> bool {
        self.lattice
    }

    /// The spline at every query point, written into `out` (no allocation); errors when the
    /// lengths differ.
    pub fn evaluate_into(&self, queries: &[[f64; 2]], out: &mut [f64]) -> Result<()> {
        if queries.len() != out.len() {
            return Err(Error::invalid(
                "out",
                format!("{} slots for {} queries", out.len(), queries.len()),
            ));
        }
        self.fill(queries, out, true);
        Ok(())
    }

    /// How many distinct points remain after merging duplicates.
    pub fn merged_points(&self) -> usize {
        self.xs.len()
    }

    /// The merged sample points, in order of first occurrence.
    pub fn points(&self) -> Vec<[f64; 2]> {
        self.xs
            .iter()
            .zip(&self.ys)
            .map(|(&x, &y)| [x, y])
            .collect()
    }

    /// The spline weights w (one per merged point), for inspection and diagnostics.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Estimated reciprocal 1-norm condition number of G (how close the fit was to singular).
    pub fn rcond(&self) -> f64 {
        self.rcond
    }
}

/// Fits the V4 spline to `points`/`values` and evaluates it at `queries` (MATLAB's
/// `griddata(x, y, v, xq, yq, 'v4')`).
pub fn v4(points: &[[f64; 2]], values: &[f64], queries: &[[f64; 2]]) -> Result<Vec<f64>> {
    Ok(V4::fit(points, values)?.evaluate(queries))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;
    use crate::{CoordFrame, Grid};
    use rand::Rng as _;
    use rand::seq::index::sample;

    fn grid_samples(n: usize, seed: u64, frame: CoordFrame) -> (Vec<[f64; 2]>, Vec<f64>) {
        let grid = Grid::paper();
        let mut rng = stream(seed, "v4-test", 0);
        let idx = sample(&mut rng, grid.len(), n);
        let pts = idx
            .iter()
            .map(|i| grid.coords(grid.cell(i), frame))
            .collect();
        let vals = idx.iter().map(|_| rng.random_range(-2.0..3.0)).collect();
        (pts, vals)
    }

    fn range(v: &[f64]) -> f64 {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                (l.min(x), h.max(x))
            });
        hi - lo
    }

    #[test]
    fn exact_at_samples_in_both_frames() {
        for frame in [CoordFrame::M, CoordFrame::Deg] {
            for (n, seed) in [(2, 1), (10, 2), (30, 3), (190, 4)] {
                let (pts, vals) = grid_samples(n, seed, frame);
                let fit = V4::fit(&pts, &vals).unwrap();
                assert_eq!(fit.merged_points(), n);
                let est = fit.evaluate(&pts);
                let tol = 1e-9 * range(&vals);
                for (e, v) in est.iter().zip(&vals) {
                    assert!((e - v).abs() <= tol, "{frame:?} n={n}: {e} vs {v}");
                }
            }
        }
    }

    #[test]
    fn duplicates_are_merged_to_their_mean() {
        let pts = [
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 0.0],
            [20.0, 5.0],
            [0.0, 30.0],
            [10.0, 0.0],
        ];
        let vals = [1.0, 2.0, 4.0, 3.0, -1.0, 6.0];
        let fit = V4::fit(&pts, &vals).unwrap();
        assert_eq!(fit.merged_points(), 4);
        assert_eq!(
            fit.points(),
            vec![[0.0, 0.0], [10.0, 0.0], [20.0, 5.0], [0.0, 30.0]]
        );
        let merged = V4::fit(&fit.points(), &[1.0, 4.0, 3.0, -1.0]).unwrap();
        let q = [[5.0, 5.0], [10.0, 0.0], [-7.0, 12.0]];
        assert_eq!(fit.evaluate(&q), merged.evaluate(&q));
        assert!((fit.evaluate_one([10.0, 0.0]) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn merge_tolerance_is_matlabs() {
        // Range 400 m: ulp(200)^(1/3) = (2^-45)^(1/3) ~ 3.05e-5 m.
        let t = merge_tol([0.0, 400.0].into_iter());
        assert!((t - 2f64.powf(-15.0)).abs() < 1e-18, "{t}");
        let pts = [
            [0.0, 0.0],
            [400.0, 200.0],
            [100.0, 50.0],
            [100.0 + 2e-5, 50.0 - 2e-5],
        ];
        assert_eq!(
            V4::fit(&pts, &[1.0, 2.0, 3.0, 5.0])
                .unwrap()
                .merged_points(),
            3
        );
        let apart = [
            [0.0, 0.0],
            [400.0, 200.0],
            [100.0, 50.0],
            [100.0 + 1e-4, 50.0],
        ];
        assert_eq!(
            V4::fit(&apart, &[1.0, 2.0, 3.0, 5.0])
                .unwrap()
                .merged_points(),
            4
        );
        // Neighbouring cells in degrees (1.1e-4 deg apart) stay distinct.
        let g = Grid::paper();
        let deg: Vec<_> = g.cells().map(|c| g.coords(c, CoordFrame::Deg)).collect();
        let tx = merge_tol(deg.iter().map(|p| p[0]));
        let ty = merge_tol(deg.iter().map(|p| p[1]));
        assert!(tx < 1e-6 && ty < 1e-6, "{tx} {ty}");
    }

    #[test]
    fn one_distinct_point_is_too_few_points_with_the_count() {
        let r = V4::fit(&[[1.0, 2.0]], &[3.0]);
        assert!(
            matches!(
                r,
                Err(Error::TooFewPoints {
                    method: "V4",
                    distinct: 1,
                    needed: 2
                })
            ),
            "{r:?}"
        );
        // Two copies of one point merge into one.
        let same = [[1.0, 2.0], [1.0, 2.0]];
        let err = V4::fit(&same, &[3.0, 5.0]).unwrap_err();
        assert!(
            matches!(err, Error::TooFewPoints { distinct: 1, .. }),
            "{err:?}"
        );
        assert_eq!(
            err.to_string(),
            "V4 needs at least 2 distinct points, got 1"
        );
    }

    #[test]
    fn zero_pivot_is_a_singular_system_with_size_and_pivot() {
        // g(e) = e^2 (1 - 1) = 0: two points e apart give G = 0, singular at the first pivot.
        let e = std::f64::consts::E;
        let err = V4::fit(&[[0.0, 0.0], [e, 0.0]], &[1.0, 2.0]).unwrap_err();
        assert!(
            matches!(
                err,
                Error::SingularSystem {
                    system: V4_SYSTEM,
                    size: 2,
                    pivot: 0,
                    value: 0.0
                }
            ),
            "{err:?}"
        );
        assert_eq!(
            err.to_string(),
            "V4 system G w = v (2x2) is singular: pivot 0 is 0"
        );
    }

    #[test]
    fn nearly_dependent_rows_are_ill_conditioned_with_the_rcond() {
        // Two points e (1 + 4 eps) apart have g ~ 1e-15 between them, and with one far
        // point their rows are nearly proportional.
        let e = std::f64::consts::E * (1.0 + 4.0 * f64::EPSILON);
        let err = V4::fit(&[[0.0, 0.0], [100.0, 0.0], [100.0, e]], &[1.0, 2.0, 3.0]).unwrap_err();
        match err {
            Error::IllConditioned {
                system,
                size,
                rcond,
                min_rcond,
            } => {
                assert_eq!((system, size, min_rcond), (V4_SYSTEM, 3, MIN_RCOND));
                assert!(rcond > 0.0 && rcond < MIN_RCOND, "{rcond:e}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn overflowing_weights_are_non_finite_with_the_index() {
        // G = [[0, g], [g, 0]] with g(0.5) = -0.42 is well conditioned, but w = v / g
        // overflows for values near f64::MAX (and the substitution's 0 * inf makes it NaN).
        let err = V4::fit(&[[0.0, 0.0], [0.5, 0.0]], &[1e308, 1e308]).unwrap_err();
        match err {
            Error::NonFinite { what, index, value } => {
                assert_eq!((what, index), ("V4 weight", 0));
                assert!(!value.is_finite(), "{value}");
            }
            ref other => panic!("{other:?}"),
        }
        assert!(
            err.to_string().starts_with("V4 weight 0 is not finite: "),
            "{err}"
        );
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        assert!(matches!(V4::fit(&[], &[]), Err(Error::Invalid { .. })));
        let pts = [[0.0, 0.0], [1.0, 0.0]];
        assert!(matches!(V4::fit(&pts, &[1.0]), Err(Error::Invalid { .. })));
        assert!(matches!(
            V4::fit(&pts, &[1.0, f64::NAN]),
            Err(Error::Invalid { .. })
        ));
        let nan_pt = [[0.0, 0.0], [f64::NAN, 0.0]];
        assert!(matches!(
            V4::fit(&nan_pt, &[1.0, 2.0]),
            Err(Error::Invalid { .. })
        ));
        let inf_pt = [[0.0, f64::INFINITY], [1.0, 0.0]];
        assert!(matches!(
            V4::fit(&inf_pt, &[1.0, 2.0]),
            Err(Error::Invalid { .. })
        ));
        assert!(v4(&pts, &[1.0], &[[0.5, 0.5]]).is_err());
    }

    #[test]
    fn non_finite_query_beside_collinear_samples_is_nan() {
        // Regression: all samples and the other query at x = 50 made the x axis a lattice of
        // one value, which min/max found despite the NaN, so the NaN query was evaluated as
        // if at x = 50.
        let pts: Vec<[f64; 2]> = (0..10).map(|k| [50.0, 10.0 * k as f64]).collect();
        let vals: Vec<f64> = (0..10).map(|k| (k as f64 * 0.7).sin()).collect();
        let fit = V4::fit(&pts, &vals).unwrap();
        let q = [[f64::NAN, 30.0], [50.0, 50.0]];
        let est = fit.evaluate(&q);
        assert!(est[0].is_nan(), "{est:?}");
        assert_eq!(est[1], fit.evaluate_one(q[1]));
    }

    #[test]
    fn evaluation_forms_agree() {
        let (pts, vals) = grid_samples(30, 9, CoordFrame::M);
        let fit = V4::fit(&pts, &vals).unwrap();
        let q = Grid::paper().all_coords(CoordFrame::M);
        let a = fit.evaluate(&q);
        let mut b = vec![0.0; q.len()];
        fit.evaluate_into(&q, &mut b).unwrap();
        assert_eq!(a, b);
        assert_eq!(a, v4(&pts, &vals, &q).unwrap());
        assert!(fit.evaluate_into(&q, &mut b[1..]).is_err());
        assert!(fit.evaluate_one([f64::NAN, 0.0]).is_nan());
        assert!(fit.rcond() > MIN_RCOND && fit.rcond() <= 1.0);
    }

    #[test]
    fn rcond_estimate_is_close_to_the_true_one() {
        use faer::linalg::solvers::DenseSolveCore;
        for (n, seed, frame) in [(10, 11, CoordFrame::M), (60, 12, CoordFrame::Deg)] {
            let (pts, vals) = grid_samples(n, seed, frame);
            let fit = V4::fit(&pts, &vals).unwrap();
            let g = Mat::<f64>::from_fn(n, n, |i, j| {
                let (dx, dy) = (pts[i][0] - pts[j][0], pts[i][1] - pts[j][1]);
                green_sq(dx * dx + dy * dy)
            });
            let norm1 = |m: &Mat<f64>| {
                (0..n)
                    .map(|j| (0..n).map(|i| m[(i, j)].abs()).sum::<f64>())
                    .fold(0.0, f64::max)
            };
            let exact = 1.0 / (norm1(&g) * norm1(&g.partial_piv_lu().inverse()));
            // The estimate bounds ||G^-1|| from below, so rcond from above, within a factor 3.
            let ratio = fit.rcond() / exact;
            assert!((1.0 - 1e-9..=3.0).contains(&ratio), "n={n}: ratio {ratio}");
        }
    }

    #[test]
    fn two_points_have_the_closed_form() {
        // G = [[0, g], [g, 0]] gives w = (v2 / g, v1 / g).
        let (a, b) = ([0.0, 0.0], [3.0, 4.0]);
        let g = 25.0 * (5f64.ln() - 1.0);
        let fit = V4::fit(&[a, b], &[2.0, -1.0]).unwrap();
        let w = fit.weights();
        assert!((w[0] - (-1.0 / g)).abs() < 1e-15 && (w[1] - 2.0 / g).abs() < 1e-15);
        let q = [6.0, 8.0];
        let gq = |d2: f64| d2 * (0.5 * d2.ln() - 1.0);
        let want = w[0] * gq(100.0) + w[1] * gq(25.0);
        assert!((fit.evaluate_one(q) - want).abs() < 1e-12);
    }
}
