//! Descriptive statistics: quantiles, the boxplot numbers, mean, standard deviation, ranks
//! and a value's standing in a population.

use serde::Serialize;

/// Five-number summary plus Tukey whiskers, as drawn in a boxplot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoxStats {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// First quartile ([`quantile`] at 0.25).
    pub q1: f64,
    /// Median ([`quantile`] at 0.5).
    pub median: f64,
    /// Third quartile ([`quantile`] at 0.75).
    pub q3: f64,
    /// Largest value.
    pub max: f64,
    /// Most extreme values within 1.5 IQR of the box (Tukey); never inside the box: with
    /// no value between the fence and the quartile the whisker is the quartile (as matplotlib).
    pub whisker_lo: f64,
    /// Upper whisker, as `whisker_lo`.
    pub whisker_hi: f64,
    /// Values outside the whiskers, ascending.
    pub outliers: Vec<f64>,
}

/// Whether every value is finite (no NaN, no infinity).
fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// Quantile `p` (0..=1) of ascending `sorted` by linear interpolation between order
/// statistics: numpy's default `method="linear"` (= R type 7), computed as numpy does.
/// `None` if `sorted` is empty, not ascending or holds a non-finite value, or if `p` is
/// NaN or outside 0..=1.
pub fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&p) || !all_finite(sorted) {
        return None;
    }
    if !sorted.is_sorted() {
        return None;
    }
    let n = sorted.len();
    let h = (n - 1) as f64 * p;
    let lo = h.floor();
    let i = lo as usize;
    let (a, b) = (sorted[i], sorted[(i + 1).min(n - 1)]);
    let g = h - lo;
    // numpy's `_lerp`: interpolate from the nearer end, so g = 1 - tiny gives b exactly.
    let diff = b - a;
    Some(if g >= 0.5 {
        b - diff * (1.0 - g)
    } else {
        a + diff * g
    })
}

/// Mean of finite values, refined by a second pass (exact for a constant list).
pub(crate) fn mean_of_finite(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let m0 = values.iter().sum::<f64>() / n;
    if !m0.is_finite() {
        // The sum overflowed: divide first.
        return values.iter().map(|v| v / n).sum();
    }
    m0 + values.iter().map(|v| v - m0).sum::<f64>() / n
}

/// Arithmetic mean. `None` if `values` is empty or holds a NaN or an infinity.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() || !all_finite(values) {
        return None;
    }
    Some(mean_of_finite(values))
}

/// Sample standard deviation (divisor n - 1, numpy's `ddof=1`), two-pass for accuracy.
/// `None` for fewer than 2 values or a NaN or infinity among them.
pub fn sd(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let m = mean(values)?;
    let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / (values.len() - 1) as f64).sqrt())
}

/// Boxplot numbers of `values` (any order), quartiles by [`quantile`], whiskers and outliers
/// by Tukey's 1.5 IQR rule. `None` if `values` is empty or holds a NaN or an infinity.
pub fn box_stats(values: &[f64]) -> Option<BoxStats> {
    if values.is_empty() || !all_finite(values) {
        return None;
    }
    let mut s = values.to_vec();
    s.sort_by(f64::total_cmp);
    let (q1, median, q3) = (quantile(&s, 0.25)?, quantile(&s, 0.5)?, quantile(&s, 0.75)?);
    let iqr = q3 - q1;
    let (fence_lo, fence_hi) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    // Ascending, so the first value inside the low fence is the lowest one.
    let whisker_lo = s
        .iter()
        .copied()
        .find(|&v| v >= fence_lo)
        .filter(|&v| v <= q1)
        .unwrap_or(q1);
    let whisker_hi = s
        .iter()
        .rev()
        .copied()
        .find(|&v| v <= fence_hi)
        .filter(|&v| v >= q3)
        .unwrap_or(q3);
    let outliers = s
        .iter()
        .copied()
        .filter(|&v| v < whisker_lo || v > whisker_hi)
        .collect();
    Some(BoxStats {
        n: s.len(),
        mean: mean_of_finite(&s),
        min: s[0],
        q1,
        median,
        q3,
        max: s[s.len() - 1],
        whisker_lo,
        whisker_hi,
        outliers,
    })
}

/// Share (percent, 0..100) of `population` that `value` beats when lower is better: strictly
/// greater values count 1, ties 1/2 (= 100 - scipy's `percentileofscore(kind="mean")`).
/// `None` if `population` is empty or `value` or a member is NaN.
pub fn percentile_among(value: f64, population: &[f64]) -> Option<f64> {
    if population.is_empty() || value.is_nan() || population.iter().any(|v| v.is_nan()) {
        return None;
    }
    let beaten: f64 = population
        .iter()
        .map(|&v| {
            if v > value {
                1.0
            } else if v == value {
                0.5
            } else {
                0.0
            }
        })
        .sum();
    Some(100.0 * beaten / population.len() as f64)
}

/// Average ranks (1-based), ties get the mean of their positions (scipy's
/// `rankdata(method="average")`; -0.0 ties with 0.0). If any value is NaN every rank is NaN,
/// as scipy's default `nan_policy="propagate"` gives.
pub fn ranks(values: &[f64]) -> Vec<f64> {
    if values.iter().any(|v| v.is_nan()) {
        return vec![f64::NAN; values.len()];
    }
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut out = vec![0.0; values.len()];
    let mut start = 0;
    while start < order.len() {
        let v = values[order[start]];
        let end = start
            + order[start..]
                .iter()
                .take_while(|&&i| values[i] == v)
                .count();
        // Positions start+1 ..= end (1-based) share their mean.
        let r = (start + 1 + end) as f64 / 2.0;
        for &i in &order[start..end] {
            out[i] = r;
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::{assert_close, golden};
    use super::*;

    #[test]
    fn quantiles_match_numpy_linear() {
        for case in golden::QUANTILE {
            for (&p, &want) in case.ps.iter().zip(case.expected) {
                let got = quantile(case.sorted, p).unwrap();
                assert_close(&format!("{} p={p}", case.name), got, want, 1e-14);
            }
        }
    }

    #[test]
    fn quartiles_of_one_to_eight() {
        let v: Vec<f64> = (1..=8).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.25), Some(2.75));
        assert_eq!(quantile(&v, 0.5), Some(4.5));
        assert_eq!(quantile(&v, 0.75), Some(6.25));
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(8.0));
    }

    #[test]
    fn quantile_rejects_bad_input() {
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile(&[1.0, 2.0], f64::NAN), None);
        assert_eq!(quantile(&[1.0, 2.0], -0.1), None);
        assert_eq!(quantile(&[1.0, 2.0], 1.1), None);
        assert_eq!(quantile(&[1.0, f64::NAN], 0.5), None);
        assert_eq!(quantile(&[1.0, f64::INFINITY], 0.5), None);
        assert_eq!(quantile(&[2.0, 1.0], 0.5), None, "not ascending");
    }

    #[test]
    fn box_with_an_obvious_outlier() {
        // Sorted: 1..=9 and 40. q1 = 3.25, median = 5.5, q3 = 7.75, IQR = 4.5,
        // fences -3.5 and 14.5: whiskers 1 and 9, outlier 40.
        let v = [5.0, 3.0, 40.0, 1.0, 2.0, 4.0, 6.0, 7.0, 8.0, 9.0];
        let b = box_stats(&v).unwrap();
        assert_eq!(b.n, 10);
        assert_eq!((b.min, b.max), (1.0, 40.0));
        assert_eq!((b.q1, b.median, b.q3), (3.25, 5.5, 7.75));
        assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 9.0));
        assert_eq!(b.outliers, vec![40.0]);
        assert_close("mean", b.mean, 8.5, 1e-15);
    }

    #[test]
    fn box_outliers_on_both_sides_ascending() {
        // 1..=8 plus -30 and 50 and 60: q1 = 2.5, q3 = 7.5 (n = 11), IQR 5, fences -5 and 15.
        let v = [60.0, 1.0, 2.0, 3.0, -30.0, 4.0, 5.0, 6.0, 7.0, 8.0, 50.0];
        let b = box_stats(&v).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (2.5, 5.0, 7.5));
        assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 8.0));
        assert_eq!(b.outliers, vec![-30.0, 50.0, 60.0]);
    }

    #[test]
    fn box_whisker_never_inside_the_box() {
        // q1 = 7.5, q3 = 11.25, fence_lo = 1.875: 0 is out, and the next value (10) is above
        // q1, so the low whisker is q1 itself (matplotlib's rule).
        let b = box_stats(&[0.0, 10.0, 11.0, 12.0]).unwrap();
        assert_eq!((b.q1, b.q3), (7.5, 11.25));
        assert_eq!((b.whisker_lo, b.whisker_hi), (7.5, 12.0));
        assert_eq!(b.outliers, vec![0.0]);
    }

    #[test]
    fn box_of_one_value_and_bad_input() {
        let b = box_stats(&[3.5]).unwrap();
        assert_eq!(
            (
                b.min,
                b.q1,
                b.median,
                b.q3,
                b.max,
                b.whisker_lo,
                b.whisker_hi
            ),
            (3.5, 3.5, 3.5, 3.5, 3.5, 3.5, 3.5)
        );
        assert!(b.outliers.is_empty());
        assert_eq!(box_stats(&[]), None);
        assert_eq!(box_stats(&[1.0, f64::NAN]), None);
    }

    #[test]
    fn mean_and_sd() {
        let v = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&v), Some(5.0));
        // Sum of squares 32, n - 1 = 7.
        assert_close("sd", sd(&v).unwrap(), (32.0f64 / 7.0).sqrt(), 1e-15);
        assert_eq!(
            mean(&[0.1; 3]),
            Some(0.1),
            "a constant list's mean is the constant"
        );
        assert_eq!(sd(&[0.1; 7]), Some(0.0));
        assert_eq!(mean(&[1e308, 1e308]), Some(1e308), "no overflow");
        assert_eq!(mean(&[]), None);
        assert_eq!(mean(&[1.0, f64::NAN]), None);
        assert_eq!(sd(&[1.0]), None);
        assert_eq!(sd(&[]), None);
        assert_eq!(sd(&[1.0, f64::NAN, 2.0]), None);
    }

    #[test]
    fn ranks_match_scipy() {
        for case in golden::RANKS {
            assert_eq!(ranks(case.values), case.ranks, "{}", case.name);
        }
        assert!(ranks(&[]).is_empty());
        assert!(ranks(&[1.0, f64::NAN]).iter().all(|r| r.is_nan()));
    }

    #[test]
    fn percentile_among_matches_scipy() {
        for case in golden::PERCENTILE {
            let got = percentile_among(case.value, case.population).unwrap();
            assert_close(case.name, got, case.percent, 1e-14);
        }
        // 2 among 1, 2, 2, 3, 4: beats 3 and 4 (2), ties two 2s (2 x 1/2): 3 of 5.
        assert_eq!(
            percentile_among(2.0, &[1.0, 2.0, 2.0, 3.0, 4.0]),
            Some(60.0)
        );
        assert_eq!(percentile_among(1.0, &[]), None);
        assert_eq!(percentile_among(f64::NAN, &[1.0]), None);
        assert_eq!(percentile_among(1.0, &[f64::NAN]), None);
    }
}
