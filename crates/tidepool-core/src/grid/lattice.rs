//! The one lattice detector: do coordinates sit on x = origin + k step, k = 0..=steps?
//!
//! Both fast paths that exploit a lattice go through [`detect_axis`]: the GP's separable
//! kernel tables (`gp::kernel`) and V4's offset tables (`interp::lattice`). Neither path
//! assumes the coordinates are exact multiples: each looks a pair's value up at the
//! lattice's squared distance D and corrects it to first order with the actual squared
//! distance d2 (the correction is exactly zero where d2 == D, see [`Axis::integral`]).
//!
//! **Tolerance, [`TOL`] = 1e-9 of the step** (plus [`rounding_slack`], the rounding of the
//! coordinates themselves). It must admit rounding: the study grid in degrees is
//! lon0 + k * 1.08e-4 with |lon0| ~ 118, rounded to ~1e-14 absolute, ~1e-10 of the step. It
//! must refuse anything physical: 1e-9 of a 10 m cell is 10 nm. And what it admits must not
//! show in the results: a coordinate off by delta <= TOL h changes d2 - D by ~2 d delta, and
//! the first-order correction leaves a remainder quadratic in delta / h: below 1e-17 of sf2
//! for the GP's exp and ~(d2 - D)^2 / (4 D) relative for V4's g, i.e. below rounding. (The
//! slack part is the coordinates' own rounding, which the direct formula carries to first
//! order.) The GP's own limit used to be 1e-13 of the step with no slack, so it never found
//! the grid in degrees; V4's was this one.
//!
//! **Step limit, [`MAX_STEPS`] = 8192 per axis**: finer apparent lattices are treated as none.
//! The GP's per-point tables hold n x (steps + 1) values per axis, so this bounds their size
//! (8192 was the GP's limit; V4 had 65536 but its tables are bounded by its own cost test).
//! The study grid has 40 and 20 steps; coordinates with thousands of steps per axis are not a
//! grid, and the step search (Euclid's algorithm on reals) needs a floor to stop at anyway.

/// A coordinate is on the lattice if within this fraction of the step (plus
/// [`rounding_slack`]) of origin + k step. See the module doc for why 1e-9.
pub(crate) const TOL: f64 = 1e-9;

/// At most this many steps along one axis; finer apparent lattices are treated as none.
pub(crate) const MAX_STEPS: usize = 8192;

/// Internal to the step search only (acceptance is decided by [`TOL`] alone): Euclid's
/// algorithm on reals accumulates the rounding of each remainder, so a candidate step is
/// accepted as a divisor more loosely, and every value is then re-checked at [`TOL`].
const SEARCH_TOL: f64 = 1e-6;

/// An axis whose coordinate rounding ([`rounding_slack`]) exceeds this fraction of the step
/// is refused: the coordinates are too coarse to resolve so fine a lattice.
const MAX_SLACK: f64 = 1e-7;

/// One axis of a lattice: coordinate = origin + index * step, indices 0..=steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Axis {
    /// The smallest coordinate (index 0).
    pub origin: f64,
    /// The spacing; 1.0 when all coordinates are equal (`steps == 0`).
    pub step: f64,
    /// The largest index.
    pub steps: usize,
    /// Every coordinate, the origin and the step are integers below 2^26, so differences
    /// and their squares are exact and d2 == D bit for bit.
    pub integral: bool,
}

/// round(t) for 0 <= t < 2^62 (NaN gives 0): a truncating cast, because f64::round is a
/// libm call on baseline x86-64 and the detection rounds every coordinate.
#[inline(always)]
fn round_nonneg(t: f64) -> f64 {
    (t + 0.5) as i64 as f64
}

/// The absolute rounding that coordinates of magnitude up to `max_abs` may carry
/// (origin + k step is itself rounded): 4 ulp-sized units.
pub(crate) fn rounding_slack(max_abs: f64) -> f64 {
    4.0 * f64::EPSILON * max_abs
}

/// Euclid's algorithm on reals: the largest b' dividing a and b to within `SEARCH_TOL`
/// (plus `slack`), or None once the candidate falls below `h_min`.
fn approx_gcd(mut a: f64, mut b: f64, h_min: f64, slack: f64) -> Option<f64> {
    loop {
        if b < h_min {
            return None;
        }
        let r = (a - round_nonneg(a / b) * b).abs();
        if r <= SEARCH_TOL * b + slack {
            return Some(b);
        }
        (a, b) = (b, r);
    }
}

/// Finds the coarsest lattice holding every value and writes each value's index to `idx`
/// (in the order given); None if there are no values, some value is not finite, the
/// values are not on one lattice within [`TOL`], or it would need more than [`MAX_STEPS`].
pub(crate) fn detect_axis<I>(vals: I, idx: &mut Vec<u32>) -> Option<Axis>
where
    I: Iterator<Item = f64> + Clone,
{
    idx.clear();
    let (lo, hi) = vals
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    let ext = hi - lo;
    if !ext.is_finite() {
        return None;
    }
    if ext == 0.0 {
        // min/max skip NaN, so a NaN among equal values must be caught here.
        if vals.clone().any(f64::is_nan) {
            return None;
        }
        idx.extend(vals.map(|_| 0));
        return Some(Axis {
            origin: lo,
            step: 1.0,
            steps: 0,
            integral: false,
        });
    }
    let slack = rounding_slack(lo.abs().max(hi.abs()));
    let h_min = ext / MAX_STEPS as f64;
    let mut h = ext;
    for v in vals.clone() {
        let d = v - lo;
        let r = (d - round_nonneg(d / h) * h).abs();
        if r > SEARCH_TOL * h + slack {
            // gcd(h, d) = gcd(h, d mod h).
            h = approx_gcd(h, r, h_min, slack)?;
        }
    }
    // The extremes give the step to ~ulp(x) / ext relative, far better than Euclid's.
    let steps = round_nonneg(ext / h);
    let h = ext / steps;
    if slack > MAX_SLACK * h {
        return None;
    }
    let tol = TOL * h + slack;
    let inv = 1.0 / h;
    const EXACT: f64 = (1u64 << 26) as f64;
    let mut integral = lo.fract() == 0.0 && h.fract() == 0.0;
    for v in vals {
        integral &= v.fract() == 0.0 && v.abs() < EXACT;
        let k = round_nonneg((v - lo) * inv);
        let dev = (v - (lo + k * h)).abs();
        if dev.is_nan() || dev > tol {
            return None;
        }
        idx.push(k as u32);
    }
    Some(Axis {
        origin: lo,
        step: h,
        steps: steps as usize,
        integral,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Cell, CoordFrame, Grid};

    fn detect(vals: &[f64]) -> Option<(Axis, Vec<u32>)> {
        let mut idx = vec![99]; // stale content must be cleared
        detect_axis(vals.iter().copied(), &mut idx).map(|a| (a, idx))
    }

    #[test]
    fn regular_lattice_is_found_with_origin_step_and_count() {
        // Shuffled, with gaps, the smallest gap (3 steps) larger than the step.
        let h = 1.0835e-4;
        let ks = [7u32, 0, 12, 3, 7, 10];
        let vals: Vec<f64> = ks.iter().map(|&k| -118.5 + k as f64 * h).collect();
        let (a, idx) = detect(&vals).unwrap();
        assert_eq!(a.origin, -118.5);
        assert_eq!(a.steps, 12);
        assert!(((a.step - h) / h).abs() < 1e-11, "{}", a.step);
        assert!(!a.integral);
        assert_eq!(idx, ks);
        // Metres on the study grid: exact, integral.
        let m: Vec<f64> = (0..41).map(|c| 5.0 + 10.0 * c as f64).collect();
        let (am, idx) = detect(&m).unwrap();
        assert_eq!((am.origin, am.step, am.steps), (5.0, 10.0, 40));
        assert!(am.integral);
        assert_eq!(idx, (0..41).collect::<Vec<u32>>());
        // A non-integral origin: same lattice, not integral.
        let (ah, _) = detect(&[2.5, 12.5, 32.5]).unwrap();
        assert_eq!(
            (ah.origin, ah.step, ah.steps, ah.integral),
            (2.5, 10.0, 3, false)
        );
    }

    #[test]
    fn study_grid_in_degrees_is_found_despite_rounding() {
        let g = Grid::paper();
        let lon: Vec<f64> = (0..g.cols())
            .map(|c| g.coords(Cell::new(c, 0), CoordFrame::Deg)[0])
            .collect();
        // Not exact multiples: the rounding of lon0 + x / LON_DEG_M shows.
        let h = 10.0 / crate::grid::LON_DEG_M;
        assert!(
            lon.iter()
                .enumerate()
                .any(|(k, &x)| x - lon[0] != k as f64 * h)
        );
        let mut idx = Vec::new();
        let ax = detect_axis(lon.iter().rev().copied(), &mut idx).unwrap();
        assert_eq!(ax.steps, g.cols() - 1);
        assert!(!ax.integral);
        assert!(((ax.step - h) / h).abs() < 1e-11, "{}", ax.step);
        assert_eq!(idx, (0..g.cols() as u32).rev().collect::<Vec<_>>());
    }

    #[test]
    fn point_off_the_lattice_by_more_than_the_tolerance_is_refused() {
        // Near 0 the rounding slack (~1e-14) is far below TOL * h (1e-9), so TOL decides.
        let on = [0.0, 3.0, 7.0, 12.0];
        for (shift, accepted) in [(0.5 * TOL, true), (2.0 * TOL, false), (1e-3, false)] {
            let mut v = on;
            v[2] += shift;
            let got = detect(&v);
            assert_eq!(got.is_some(), accepted, "shift {shift:e}");
            if let Some((a, idx)) = got {
                assert_eq!((a.steps, idx), (12, vec![0, 3, 7, 12]));
            }
        }
        // Far from 0 (degrees), 1e-7 of a step is still refused.
        let h = 1.0835e-4;
        let mut deg: Vec<f64> = [0, 3, 7, 12]
            .iter()
            .map(|&k| -118.5 + k as f64 * h)
            .collect();
        assert!(detect(&deg).is_some());
        deg[2] += 1e-7 * h;
        assert!(detect(&deg).is_none());
    }

    #[test]
    fn irregular_points_are_refused() {
        assert!(detect(&[0.0, 1.0, std::f64::consts::SQRT_2, 3.7]).is_none());
        let mut rng = crate::rng::stream(7, "lattice-detector-test", 0);
        let vals: Vec<f64> = (0..50)
            .map(|_| rand::Rng::random_range(&mut rng, 0.0..400.0))
            .collect();
        assert!(detect(&vals).is_none());
    }

    #[test]
    fn one_value_and_equal_values_are_a_lattice_of_zero_steps() {
        let (a, idx) = detect(&[2.5]).unwrap();
        assert_eq!((a.origin, a.steps, idx), (2.5, 0, vec![0]));
        let (a, idx) = detect(&[-3.0, -3.0, -3.0]).unwrap();
        assert_eq!(
            (a.origin, a.step, a.steps, idx),
            (-3.0, 1.0, 0, vec![0, 0, 0])
        );
    }

    #[test]
    fn step_counts_beyond_the_limit_are_refused() {
        let limit = MAX_STEPS as f64;
        let (a, idx) = detect(&[0.0, 1.0, limit]).unwrap();
        assert_eq!(
            (a.step, a.steps, idx),
            (1.0, MAX_STEPS, vec![0, 1, MAX_STEPS as u32])
        );
        assert!(detect(&[0.0, 1.0, limit + 1.0]).is_none());
        // An apparent lattice finer than the limit: 1e-4 steps over a range of 1.
        assert!(detect(&[0.0, 1.0, 1.0 - 1e-4]).is_none());
    }

    #[test]
    fn lattice_finer_than_the_coordinates_rounding_is_refused() {
        // At 1e10 a double resolves ~2e-6: a 1e-5 step is within rounding of itself.
        let vals: Vec<f64> = (0..5).map(|k| 1e10 + k as f64 * 1e-5).collect();
        assert!(detect(&vals).is_none());
        // The same lattice near the origin is found.
        let near: Vec<f64> = (0..5).map(|k| 1.0 + k as f64 * 1e-5).collect();
        assert_eq!(detect(&near).unwrap().0.steps, 4);
    }

    #[test]
    fn empty_or_non_finite_values_are_refused() {
        assert!(detect(&[]).is_none());
        assert!(detect(&[0.0, f64::NAN, 2.0]).is_none());
        assert!(detect(&[f64::NAN, 1.0, 1.0]).is_none());
        assert!(detect(&[f64::NAN]).is_none());
        assert!(detect(&[0.0, f64::INFINITY]).is_none());
    }
}
