//! Percentile bootstrap confidence interval of the mean, on the project's seeded RNG.

use rand::{Rng as _, SeedableRng};
use serde::Serialize;
use tidepool_core::rng::Rng;

use super::summary::{mean, quantile};

/// A confidence interval `[lo, hi]` at confidence `level` (e.g. 0.95).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Confidence level in (0, 1).
    pub level: f64,
}

/// Percentile bootstrap CI of the mean, `resamples` resamples with replacement, seeded
/// (repeatable): the ends are [`quantile`]s (numpy "linear") of the resampled means at
/// (1 - level)/2 and (1 + level)/2. The generator is `tidepool_core::rng::Rng` seeded with
/// `seed` (pass `rng::derive_seed(master, label, i)` for a stream of the study's seed).
/// For n == 1 the interval is [x, x]. `None` if `values` is empty or holds a NaN or an
/// infinity, `resamples` is 0, or `level` is not strictly between 0 and 1.
pub fn bootstrap_mean_ci(
    values: &[f64],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Option<Interval> {
    if resamples == 0 || !(level > 0.0 && level < 1.0) {
        return None;
    }
    let m = mean(values)?;
    let n = values.len();
    if n == 1 {
        return Some(Interval {
            lo: m,
            hi: m,
            level,
        });
    }
    // Resample the deviations from the mean: each resample's mean is m + (their mean),
    // which is more accurate and exactly m for a constant list.
    let dev: Vec<f64> = values.iter().map(|v| v - m).collect();
    let mut rng = Rng::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| {
            let s: f64 = (0..n).map(|_| dev[rng.random_range(0..n)]).sum();
            m + s / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let tail = (1.0 - level) / 2.0;
    Some(Interval {
        lo: quantile(&means, tail)?,
        hi: quantile(&means, 1.0 - tail)?,
        level,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = Rng::seed_from_u64(seed);
        (0..n).map(|_| rng.random::<f64>()).collect()
    }

    #[test]
    fn same_seed_same_interval_and_contains_the_mean() {
        let v = [3.1, -0.4, 2.2, 5.9, 1.0, 0.7, 4.4, 2.8, -1.3, 3.3];
        let a = bootstrap_mean_ci(&v, 2000, 0.95, 42).unwrap();
        let b = bootstrap_mean_ci(&v, 2000, 0.95, 42).unwrap();
        assert_eq!(a, b);
        let c = bootstrap_mean_ci(&v, 2000, 0.95, 43).unwrap();
        assert_ne!(a, c, "another seed gives another interval");
        let m = mean(&v).unwrap();
        assert!(a.lo < m && m < a.hi, "{a:?} should contain {m}");
        assert_eq!(a.level, 0.95);
        let narrow = bootstrap_mean_ci(&v, 2000, 0.5, 42).unwrap();
        assert!(
            a.lo < narrow.lo && narrow.hi < a.hi,
            "{narrow:?} inside {a:?}"
        );
    }

    #[test]
    fn constant_list_and_single_value() {
        let i = bootstrap_mean_ci(&[0.1; 9], 500, 0.95, 1).unwrap();
        assert_eq!((i.lo, i.hi), (0.1, 0.1));
        let i = bootstrap_mean_ci(&[-2.5], 500, 0.9, 1).unwrap();
        assert_eq!((i.lo, i.hi, i.level), (-2.5, -2.5, 0.9));
    }

    #[test]
    fn close_to_the_normal_theory_interval() {
        // Uniform(0, 1), n = 400: mean +- 1.96 sd / sqrt(n) is accurate here; the bootstrap
        // half-width should agree to within a few percent.
        let v = uniform(400, 7);
        let i = bootstrap_mean_ci(&v, 4000, 0.95, 3).unwrap();
        let (m, s) = (mean(&v).unwrap(), super::super::sd(&v).unwrap());
        let half = 1.96 * s / 20.0;
        assert!(
            ((i.hi - i.lo) / 2.0 / half - 1.0).abs() < 0.06,
            "{i:?} vs {m} +- {half}"
        );
        assert!(
            ((i.lo + i.hi) / 2.0 - m).abs() < 0.1 * half,
            "{i:?} centred on {m}"
        );
    }

    #[test]
    fn coverage_of_the_true_mean() {
        // 300 samples of 30 uniforms (true mean 0.5), 90% intervals: coverage should be
        // near 0.9 (the percentile bootstrap runs slightly low at this n); 0.8..0.97 is a
        // loose band that a broken interval (e.g. one tail only) would miss.
        let covered = (0..300u64)
            .filter(|&k| {
                let i = bootstrap_mean_ci(&uniform(30, 1000 + k), 300, 0.9, k).unwrap();
                i.lo <= 0.5 && 0.5 <= i.hi
            })
            .count();
        let rate = covered as f64 / 300.0;
        assert!((0.8..=0.97).contains(&rate), "coverage {rate}");
    }

    #[test]
    fn bad_input_gives_none() {
        assert_eq!(bootstrap_mean_ci(&[], 100, 0.95, 1), None);
        assert_eq!(bootstrap_mean_ci(&[1.0, f64::NAN], 100, 0.95, 1), None);
        assert_eq!(bootstrap_mean_ci(&[1.0, f64::INFINITY], 100, 0.95, 1), None);
        assert_eq!(bootstrap_mean_ci(&[1.0, 2.0], 0, 0.95, 1), None);
        assert_eq!(bootstrap_mean_ci(&[1.0, 2.0], 100, 0.0, 1), None);
        assert_eq!(bootstrap_mean_ci(&[1.0, 2.0], 100, 1.0, 1), None);
        assert_eq!(bootstrap_mean_ci(&[1.0, 2.0], 100, f64::NAN, 1), None);
    }
}
