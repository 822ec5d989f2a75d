//! Lattice fast path for V4: when every point sits on a common rectangular lattice
//! (x = x0 + i hx, y = y0 + j hy), g(r) depends only on the integer offsets (di, dj), so one
//! table of (abs) offsets replaces almost all logarithms.
//!
//! Coordinates such as lon0 + k * 1.08e-4 degrees are not exact multiples: the direct formula
//! sees d2 = dx^2 + dy^2 from the stored doubles, which differs from the table's
//! D = (di hx)^2 + (dj hy)^2 by ~1e-10 relative. Each table entry therefore carries the slope
//! dg/dd2 = ln(D) / 2 - 1/2 as well, and a pair's value is g(D) + g'(D) (d2 - D), with d2 - D
//! from the actual coordinates. The neglected term is (d2 - D)^2 / (4 D), ~1e-20 relative,
//! so the fast path reproduces the direct formula to rounding. Where d2 == D bit for bit
//! (metres on a 10 m grid) the correction is exactly zero and the values are identical.
//!
//! The lattice itself comes from the detector the GP shares ([`crate::grid::lattice`]).

use faer::Mat;

use crate::grid::lattice::detect_axis;

/// g(D) and dg/dD for the absolute offsets 0..=kx by 0..=ky, row-major by dj.
struct Table {
    width: usize,
    g: Vec<f64>,
    slope: Vec<f64>,
    d2: Vec<f64>,
}

impl Table {
    fn new(hx: f64, hy: f64, kx: usize, ky: usize) -> Table {
        let len = (kx + 1) * (ky + 1);
        let (mut g, mut slope, mut d2) = (
            Vec::with_capacity(len),
            Vec::with_capacity(len),
            Vec::with_capacity(len),
        );
        for dj in 0..=ky {
            let dy = dj as f64 * hy;
            for di in 0..=kx {
                let dx = di as f64 * hx;
                let d = dx * dx + dy * dy;
                // Same expression as green_sq, so exact-lattice values are bit-identical.
                let (gv, sv) = if d > 0.0 {
                    let l = d.ln();
                    (d * (0.5 * l - 1.0), 0.5 * l - 0.5)
                } else {
                    (0.0, 0.0)
                };
                g.push(gv);
                slope.push(sv);
                d2.push(d);
            }
        }
        Table {
            width: kx + 1,
            g,
            slope,
            d2,
        }
    }
}

/// Fills the strict lower triangle of G from the lattice table; false, leaving G untouched,
/// if the points are not on a lattice or the table would cost more logarithms than it saves.
pub(crate) fn fill_lower(xs: &[f64], ys: &[f64], g: &mut Mat<f64>) -> bool {
    let n = xs.len();
    let (mut ix, mut iy) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (Some(ax), Some(ay)) = (
        detect_axis(xs.iter().copied(), &mut ix),
        detect_axis(ys.iter().copied(), &mut iy),
    ) else {
        return false;
    };
    if (ax.steps + 1) * (ay.steps + 1) > n * n.saturating_sub(1) / 2 {
        return false;
    }
    let t = Table::new(ax.step, ay.step, ax.steps, ay.steps);
    // Row offsets pre-scaled by the table width: |ri - rj| w = |ri w - rj w|. No overflow:
    // ri w < table size <= n^2 / 4, far below 2^32 for any G that fits in memory.
    for r in iy.iter_mut() {
        *r *= t.width as u32;
    }
    if ax.integral && ay.integral {
        for j in 0..n {
            let (cj, rj) = (ix[j], iy[j]);
            let col = &mut g.col_as_slice_mut(j)[j + 1..];
            for (c, (&ci, &ri)) in col.iter_mut().zip(ix[j + 1..].iter().zip(&iy[j + 1..])) {
                *c = t.g[(ci.abs_diff(cj) + ri.abs_diff(rj)) as usize];
            }
        }
        return true;
    }
    for j in 0..n {
        let (xj, yj, cj, rj) = (xs[j], ys[j], ix[j], iy[j]);
        let col = &mut g.col_as_slice_mut(j)[j + 1..];
        let rest = xs[j + 1..].iter().zip(&ys[j + 1..]);
        for ((c, (&xi, &yi)), (&ci, &ri)) in col
            .iter_mut()
            .zip(rest)
            .zip(ix[j + 1..].iter().zip(&iy[j + 1..]))
        {
            let k = (ci.abs_diff(cj) + ri.abs_diff(rj)) as usize;
            let (dx, dy) = (xi - xj, yi - yj);
            let d2 = dx * dx + dy * dy;
            *c = t.g[k] + t.slope[k] * (d2 - t.d2[k]);
        }
    }
    true
}

/// Everything the lattice evaluation needs that depends on the points but not the weights:
/// the query bounding box on the lattice, the signed-offset table and the corrections.
pub(crate) struct Plan {
    /// Query box: first column and row, width and height (in lattice steps).
    c_lo: usize,
    r_lo: usize,
    rw: usize,
    rh: usize,
    /// Lattice indices of the samples.
    sx: Vec<u32>,
    sy: Vec<u32>,
    /// Flat box position of every query.
    pos: Vec<usize>,
    /// g and slope by (|dj|, di) with di in -kx..=kx, rows of `tw`.
    kx: usize,
    tw: usize,
    g: Vec<f64>,
    slope: Vec<f64>,
    /// Per sample, dx^2 - (di hx)^2 over the box columns and dy^2 - (dj hy)^2 over its rows;
    /// empty when all are zero (exact lattice: no correction needed).
    cx: Vec<f64>,
    cy: Vec<f64>,
}

impl Plan {
    /// The plan for samples (`xs`, `ys`) and `queries`, or None if they do not share a
    /// lattice, the queries fill too little of their box, or some query column (row) holds
    /// different x (y) values, which the box evaluation could not tell apart.
    pub(crate) fn new(xs: &[f64], ys: &[f64], queries: &[[f64; 2]]) -> Option<Plan> {
        let (n, m) = (xs.len(), queries.len());
        if n == 0 || m == 0 {
            return None;
        }
        let (mut ix, mut iy) = (Vec::with_capacity(n + m), Vec::with_capacity(n + m));
        let ax = detect_axis(
            xs.iter().copied().chain(queries.iter().map(|q| q[0])),
            &mut ix,
        )?;
        let ay = detect_axis(
            ys.iter().copied().chain(queries.iter().map(|q| q[1])),
            &mut iy,
        )?;
        let (qx, qy) = (&ix[n..], &iy[n..]);
        let span = |v: &[u32]| {
            v.iter()
                .fold((u32::MAX, 0), |(l, h), &k| (l.min(k), h.max(k)))
        };
        let ((c_lo, c_hi), (r_lo, r_hi)) = (span(qx), span(qy));
        let ((s_clo, s_chi), (s_rlo, s_rhi)) = (span(&ix[..n]), span(&iy[..n]));
        let (rw, rh) = ((c_hi - c_lo + 1) as usize, (r_hi - r_lo + 1) as usize);
        // A sparse box wastes work; the table must cost fewer logarithms than direct.
        let kx = c_hi.max(s_chi).abs_diff(c_lo.min(s_clo)) as usize;
        let ky = r_hi.max(s_rhi).abs_diff(r_lo.min(s_rlo)) as usize;
        if rw * rh > 4 * m + 16 || (kx + 1) * (ky + 1) > n * m / 2 {
            return None;
        }
        let mut xrep = vec![f64::NAN; rw];
        let mut yrep = vec![f64::NAN; rh];
        let mut pos = Vec::with_capacity(m);
        for ((q, &c), &r) in queries.iter().zip(qx).zip(qy) {
            let (c, r) = ((c - c_lo) as usize, (r - r_lo) as usize);
            for (rep, v) in [(&mut xrep[c], q[0]), (&mut yrep[r], q[1])] {
                if rep.is_nan() {
                    *rep = v;
                } else if *rep != v {
                    return None;
                }
            }
            pos.push(r * rw + c);
        }
        for (c, x) in xrep.iter_mut().enumerate() {
            if x.is_nan() {
                *x = ax.origin + (c_lo as usize + c) as f64 * ax.step;
            }
        }
        for (r, y) in yrep.iter_mut().enumerate() {
            if y.is_nan() {
                *y = ay.origin + (r_lo as usize + r) as f64 * ay.step;
            }
        }
        let t = Table::new(ax.step, ay.step, kx, ky);
        let tw = 2 * kx + 1;
        let (mut g, mut slope) = (
            Vec::with_capacity(tw * (ky + 1)),
            Vec::with_capacity(tw * (ky + 1)),
        );
        for dj in 0..=ky {
            let row = dj * t.width;
            for di in (1..=kx).rev().chain(0..=kx) {
                g.push(t.g[row + di]);
                slope.push(t.slope[row + di]);
            }
        }
        let (sx, sy) = (ix[..n].to_vec(), iy[..n].to_vec());
        let axis_corr = |coords: &[f64], reps: &[f64], idx: &[u32], lo: u32, h: f64| {
            let mut out = Vec::with_capacity(coords.len() * reps.len());
            for (&s, &k) in coords.iter().zip(idx) {
                let first = lo as i64 - k as i64;
                for (i, &q) in reps.iter().enumerate() {
                    let d = q - s;
                    let dl = (first + i as i64) as f64 * h;
                    out.push(d * d - dl * dl);
                }
            }
            out
        };
        // Integral axes have no correction (d2 == D); otherwise drop it only if all zero.
        let (mut cx, mut cy) = (Vec::new(), Vec::new());
        if !(ax.integral && ay.integral) {
            cx = axis_corr(xs, &xrep, &sx, c_lo, ax.step);
            cy = axis_corr(ys, &yrep, &sy, r_lo, ay.step);
            if cx.iter().chain(&cy).all(|&c| c == 0.0) {
                cx.clear();
                cy.clear();
            }
        }
        Some(Plan {
            c_lo: c_lo as usize,
            r_lo: r_lo as usize,
            rw,
            rh,
            sx,
            sy,
            pos,
            kx,
            tw,
            g,
            slope,
            cx,
            cy,
        })
    }

    /// sum_j w_j g(|q - x_j|) for every query, into `out` (same length as the queries).
    /// The partial sums follow the direct evaluation (four lanes by j mod 4, tail in lane 0)
    /// so that exact-lattice results are bit-identical to it.
    pub(crate) fn evaluate(&self, ws: &[f64], out: &mut [f64]) {
        let n = ws.len();
        let n4 = n / 4 * 4;
        let rw = self.rw;
        let mut lanes = vec![0.0; 4 * rw];
        let mut grid = vec![0.0; rw * self.rh];
        for r in 0..self.rh {
            lanes.fill(0.0);
            let ry = (self.r_lo + r) as u32;
            for (j, &w) in ws.iter().enumerate() {
                let lane = if j < n4 { j % 4 } else { 0 };
                let acc = &mut lanes[lane * rw..(lane + 1) * rw];
                let dj = ry.abs_diff(self.sy[j]) as usize;
                // Column c_lo + c has signed offset c_lo + c - sx[j], stored at kx + offset.
                let start = dj * self.tw + self.kx + self.c_lo - self.sx[j] as usize;
                let g = &self.g[start..start + rw];
                if self.cx.is_empty() {
                    for (a, &gv) in acc.iter_mut().zip(g) {
                        *a += w * gv;
                    }
                } else {
                    let s = &self.slope[start..start + rw];
                    let cx = &self.cx[j * rw..(j + 1) * rw];
                    let cy = self.cy[j * self.rh + r];
                    for (((a, &gv), &sv), &c) in acc.iter_mut().zip(g).zip(s).zip(cx) {
                        *a += w * (gv + sv * (c + cy));
                    }
                }
            }
            let (l01, l23) = lanes.split_at(2 * rw);
            let (l0, l1) = l01.split_at(rw);
            let (l2, l3) = l23.split_at(rw);
            for (c, v) in grid[r * rw..(r + 1) * rw].iter_mut().enumerate() {
                *v = (l0[c] + l1[c]) + (l2[c] + l3[c]);
            }
        }
        for (o, &p) in out.iter_mut().zip(&self.pos) {
            *o = grid[p];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interp::V4;
    use crate::rng::stream;
    use crate::{CoordFrame, Grid};
    use rand::Rng as _;
    use rand::seq::index::sample;

    /// Agreement of the fast path with the direct formula, relative to the output range.
    const AGREE: f64 = 1e-11;

    fn range(v: &[f64]) -> f64 {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        hi - lo
    }

    fn rel_gap(a: &[f64], b: &[f64]) -> f64 {
        let d = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        d / range(b)
    }

    /// Lattice fit + evaluation against the direct formula; returns the relative gap.
    /// `lattice_g`: whether G must come from the table (it does when the table is smaller
    /// than the n (n - 1) / 2 logarithms it replaces).
    fn compare(pts: &[[f64; 2]], vals: &[f64], queries: &[[f64; 2]], lattice_g: bool) -> f64 {
        let fast = V4::fit_with(pts, vals, true).unwrap();
        let slow = V4::fit_with(pts, vals, false).unwrap();
        assert_eq!(fast.fitted_on_lattice(), lattice_g);
        assert!(!slow.fitted_on_lattice());
        assert!(fast.evaluates_on_lattice(queries));
        let mut a = vec![0.0; queries.len()];
        let mut b = vec![0.0; queries.len()];
        fast.fill(queries, &mut a, true);
        slow.fill(queries, &mut b, false);
        rel_gap(&a, &b)
    }

    fn golden_cases() -> Vec<(String, Vec<[f64; 2]>, Vec<f64>)> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/v4_golden.json");
        let text = std::fs::read_to_string(path).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        let real = |v: &serde_json::Value| v.as_str().unwrap().parse::<f64>().unwrap();
        json["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                let pts = c["points"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| [real(&p[0]), real(&p[1])])
                    .collect();
                let vals = c["values"].as_array().unwrap().iter().map(real).collect();
                (c["name"].as_str().unwrap().to_string(), pts, vals)
            })
            .collect()
    }

    /// V4 with Octave's form of g (via sqrt and ln r) and faer's dense LU: an independent,
    /// equally valid rounding of the same interpolant.
    fn sqrt_form(pts: &[[f64; 2]], vals: &[f64], q: &[[f64; 2]]) -> Vec<f64> {
        use faer::linalg::solvers::Solve;
        let g = |a: [f64; 2], b: [f64; 2]| {
            let r = (a[0] - b[0]).hypot(a[1] - b[1]);
            if r > 0.0 { r * r * (r.ln() - 1.0) } else { 0.0 }
        };
        let n = pts.len();
        let gm = Mat::<f64>::from_fn(n, n, |i, j| g(pts[i], pts[j]));
        let w = gm
            .partial_piv_lu()
            .solve(Mat::<f64>::from_fn(n, 1, |i, _| vals[i]));
        q.iter()
            .map(|&p| (0..n).map(|j| w[(j, 0)] * g(p, pts[j])).sum())
            .collect()
    }

    #[test]
    fn golden_cases_agree_with_the_direct_formula() {
        let grid = Grid::paper();
        for (name, pts, vals) in golden_cases() {
            let frame = if name.starts_with("deg") {
                CoordFrame::Deg
            } else {
                CoordFrame::M
            };
            let q = grid.all_coords(frame);
            let gap = compare(&pts, &vals, &q, name.contains("n190"));
            println!("{name}: max |lattice - direct| / range = {gap:.2e}");
            if frame == CoordFrame::M {
                // Exact lattice: the same G, weights and sums, bit for bit.
                assert_eq!(gap, 0.0, "{name}");
            }
            assert!(gap <= AGREE, "{name}: {gap:e}");
        }
    }

    #[test]
    fn random_lattices_agree_with_the_direct_formula() {
        let mut rng = stream(41, "v4-lattice-test", 0);
        let mut worst: f64 = 0.0;
        for case in 0..40 {
            let cols = rng.random_range(4..45usize);
            let rows = rng.random_range(3..25usize);
            let (x0, y0) = match case % 3 {
                0 => (-118.5, 34.086),
                1 => (rng.random_range(-1e3..1e3), rng.random_range(-1e3..1e3)),
                _ => (0.0, 0.0),
            };
            let hx = 10f64.powf(rng.random_range(-4.5..1.5));
            let hy = hx * rng.random_range(0.3..3.0);
            let at = |k: usize| {
                let (c, r) = (k % cols, k / cols);
                [x0 + c as f64 * hx, y0 + r as f64 * hy]
            };
            let cells = cols * rows;
            let n = rng.random_range((cells / 4).clamp(8, 150)..=cells.min(200));
            let pts: Vec<_> = sample(&mut rng, cells, n).iter().map(at).collect();
            let vals: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
            let m = rng.random_range(cells / 2..=cells);
            let mut q: Vec<_> = sample(&mut rng, cells, m).iter().map(at).collect();
            q.sort_by(|a, b| a[1].total_cmp(&b[1]).then(a[0].total_cmp(&b[0])));
            let Ok(direct) = V4::fit_with(&pts, &vals, false) else {
                continue; // ill-conditioned draws are refused on both paths
            };
            let span = |f: fn(&[f64; 2]) -> f64, h: f64| {
                let v: Vec<f64> = pts.iter().map(f).collect();
                (range(&v) / h).round() as usize + 1
            };
            let table = span(|p| p[0], hx) * span(|p| p[1], hy);
            let gap = compare(&pts, &vals, &q, table <= n * (n - 1) / 2);
            // Rounding noise of the problem itself: Octave's r^2 (ln r - 1), r = sqrt(d2),
            // against 0.5 d2 ln d2, both by dense LU. Badly conditioned draws (denser and
            // coarser than the study grid) exceed 1e-11 for any two implementations.
            let floor = rel_gap(&sqrt_form(&pts, &vals, &q), &direct.evaluate(&q));
            let rcond = direct.rcond();
            println!("case {case}: rcond {rcond:.1e}, gap {gap:.1e}, floor {floor:.1e}");
            worst = worst.max(gap / floor.max(AGREE));
            assert!(
                gap <= (2.0 * floor).max(AGREE),
                "case {case}: {gap:e} vs {floor:e}"
            );
        }
        println!("random lattices: worst gap / max(floor, 1e-11) = {worst:.2}");
    }

    #[test]
    fn study_like_lattices_agree_to_1e_11() {
        // The paper grid's shape and spacing near its origin, random samples, smooth values.
        let mut rng = stream(43, "v4-lattice-test", 1);
        let mut worst: f64 = 0.0;
        for case in 0..24 {
            let grid = Grid::paper()
                .with_origin(
                    -118.5 + rng.random_range(-1.0..1.0),
                    34.086 + rng.random_range(-1.0..1.0),
                )
                .unwrap();
            let frame = if case % 2 == 0 {
                CoordFrame::Deg
            } else {
                CoordFrame::M
            };
            let n = rng.random_range(20..=190usize);
            let idx = sample(&mut rng, grid.len(), n);
            let pts: Vec<_> = idx
                .iter()
                .map(|i| grid.coords(grid.cell(i), frame))
                .collect();
            // Smooth fields, as the study samples (white noise is the ill-conditioned extreme
            // that the random-lattice test covers against the noise floor).
            let p: [f64; 5] = std::array::from_fn(|_| rng.random_range(0.0..1.0));
            let vals: Vec<f64> = idx
                .iter()
                .map(|i| {
                    let (c, r) = (grid.cell(i).col as f64, grid.cell(i).row as f64);
                    (0.3 * p[0] * c + 6.0 * p[1]).sin() * (0.3 * p[2] * r + 6.0 * p[3]).cos()
                        + p[4] * (-((c - 20.0).powi(2) + (r - 8.0).powi(2)) / 60.0).exp()
                })
                .collect();
            let q = grid.all_coords(frame);
            let gap = compare(&pts, &vals, &q, grid.len() <= n * (n - 1) / 2);
            worst = worst.max(gap);
            assert!(gap <= AGREE, "case {case} ({frame:?}, n {n}): {gap:e}");
        }
        println!("study-like lattices: worst |lattice - direct| / range = {worst:.2e}");
    }

    #[test]
    fn queries_on_a_finer_lattice_than_the_samples_refine_it() {
        // Samples on even columns only (step 20 m); queries on every column (10 m).
        let pts: Vec<[f64; 2]> = (0..60)
            .map(|k| [20.0 * (k % 12) as f64, 10.0 * (k / 12) as f64])
            .collect();
        let vals: Vec<f64> = pts
            .iter()
            .map(|p| (0.03 * p[0]).sin() + 0.01 * p[1])
            .collect();
        let q = Grid::paper().all_coords(CoordFrame::M);
        assert_eq!(compare(&pts, &vals, &q, true), 0.0);
    }

    #[test]
    fn off_lattice_points_take_the_direct_path() {
        let grid = Grid::paper();
        let (name, pts, vals) = golden_cases().swap_remove(5);
        assert_eq!(name, "deg_n190");
        let mut q = grid.all_coords(CoordFrame::Deg);
        let fit = V4::fit(&pts, &vals).unwrap();
        assert!(fit.fitted_on_lattice() && fit.evaluates_on_lattice(&q));
        // A query half a cell off: the whole batch goes point by point.
        q.push([q[0][0] + 0.5e-4, q[0][1]]);
        assert!(!fit.evaluates_on_lattice(&q));
        let mut direct = vec![0.0; q.len()];
        fit.fill(&q, &mut direct, false);
        assert_eq!(fit.evaluate(&q), direct);
        // A sample off the lattice: G is built directly.
        let mut off = pts.clone();
        off[0][0] += 3e-6;
        let f = V4::fit(&off, &vals).unwrap();
        assert!(!f.fitted_on_lattice() && !f.evaluates_on_lattice(&q[..861]));
        let direct = V4::fit_with(&off, &vals, false).unwrap();
        assert_eq!(f.weights(), direct.weights());
    }
}
