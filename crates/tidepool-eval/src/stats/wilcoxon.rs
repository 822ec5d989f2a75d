//! Wilcoxon signed-rank test of paired samples, as scipy.stats.wilcoxon computes it.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

use super::{StatsError, check_nan, check_pairs};

/// How the p-value of a [`Wilcoxon`] test was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum WilcoxonMethod {
    /// Exact null distribution of W+ over all 2^n sign assignments of the ranks actually
    /// observed (with tied, averaged ranks this is scipy's exact permutation test).
    Exact,
    /// Normal approximation with tie-corrected variance, no continuity correction.
    Normal,
}

/// Result of [`wilcoxon_signed_rank`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Wilcoxon {
    /// Pairs with a non-zero difference (zeros dropped, scipy's zero_method="wilcox").
    pub n: usize,
    /// Pairs with a zero difference (dropped before ranking).
    pub zeros: usize,
    /// Sums of the ranks of positive and of negative differences (average ranks for ties of |d|).
    pub w_plus: f64,
    /// Sum of the ranks of the negative differences.
    pub w_minus: f64,
    /// The statistic scipy reports for a two-sided test: min(w_plus, w_minus).
    pub statistic: f64,
    /// Two-sided p-value.
    pub p_value: f64,
    /// Which null distribution gave `p_value`.
    pub method: WilcoxonMethod,
}

/// Wilcoxon signed-rank test of paired samples x, y (differences d = x - y), two-sided.
///
/// Matches scipy 1.17 `wilcoxon(x, y, zero_method="wilcox", correction=False,
/// alternative="two-sided", method="auto")`: zero differences are dropped and |d| ranked
/// with average ranks. With more than 50 pairs (zeros included) the normal approximation is
/// used; otherwise, with no ties and no zeros, the exact distribution; with ties or zeros,
/// the exact distribution of the observed ranks under random signs if there are at most 13
/// pairs (scipy's exhaustive permutation test) and the normal approximation beyond.
/// Exact p = min(1, 2 min(P(W+ <= w), P(W+ >= w))); normal p = 2 (1 - Phi(|z|)), with
/// Phi from statrs (about 10 significant digits in statrs 0.19.1).
pub fn wilcoxon_signed_rank(x: &[f64], y: &[f64]) -> Result<Wilcoxon, StatsError> {
    check_pairs(x, y)?;
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    check_nan("x - y", &d)?;
    let pairs = d.len();
    let nonzero: Vec<f64> = d.iter().copied().filter(|&v| v != 0.0).collect();
    let (n, zeros) = (nonzero.len(), pairs - nonzero.len());
    if n == 0 {
        return Err(StatsError::NoNonZeroDifference { pairs });
    }

    // Doubled average ranks of |d| are integers (ties share (first + last) / 2).
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| nonzero[a].abs().total_cmp(&nonzero[b].abs()));
    let mut doubled = vec![0usize; n];
    let mut tie_term = 0.0; // sum over tie groups of t^3 - t
    let mut start = 0;
    while start < n {
        let v = nonzero[order[start]].abs();
        let t = order[start..]
            .iter()
            .take_while(|&&i| nonzero[i].abs() == v)
            .count();
        let end = start + t;
        for &i in &order[start..end] {
            doubled[i] = start + 1 + end;
        }
        let tf = t as f64;
        tie_term += tf * tf * tf - tf;
        start = end;
    }
    let has_ties = tie_term > 0.0;
    let w2_plus: usize = (0..n)
        .filter(|&i| nonzero[i] > 0.0)
        .map(|i| doubled[i])
        .sum();
    let w2_total = n * (n + 1);
    let w_plus = w2_plus as f64 / 2.0;
    let w_minus = (w2_total - w2_plus) as f64 / 2.0;

    let exact = pairs <= 50 && (!(has_ties || zeros > 0) || pairs <= 13);
    let (p_value, method) = if exact {
        let pmf = signed_rank_pmf(&doubled);
        let lower: f64 = pmf[..=w2_plus].iter().sum();
        let upper: f64 = pmf[w2_plus..].iter().sum();
        ((2.0 * lower.min(upper)).min(1.0), WilcoxonMethod::Exact)
    } else {
        let nf = n as f64;
        let mean = nf * (nf + 1.0) * 0.25;
        let var = (nf * (nf + 1.0) * (2.0 * nf + 1.0) - tie_term / 2.0) / 24.0;
        let z = (w_plus - mean) / var.sqrt();
        (2.0 * Normal::standard().sf(z.abs()), WilcoxonMethod::Normal)
    };
    Ok(Wilcoxon {
        n,
        zeros,
        w_plus,
        w_minus,
        statistic: w_plus.min(w_minus),
        p_value,
        method,
    })
}

/// Null distribution of the doubled W+ when each rank's sign is a fair coin: entry s is
/// P(sum of the doubled ranks that are positive = s), by dynamic programming over the ranks
/// (halving as scipy does, so the probabilities k / 2^n are exact for n <= 53).
fn signed_rank_pmf(doubled: &[usize]) -> Vec<f64> {
    let total: usize = doubled.iter().sum();
    let mut pmf = vec![0.0; total + 1];
    pmf[0] = 1.0;
    let mut reach = 0;
    for &r in doubled {
        reach += r;
        // Descending, so pmf[s - r] still holds the previous step's value.
        for s in (0..=reach).rev() {
            let with = if s >= r { pmf[s - r] } else { 0.0 };
            pmf[s] = 0.5 * pmf[s] + 0.5 * with;
        }
    }
    pmf
}

#[cfg(test)]
mod tests {
    use super::super::{assert_close, golden};
    use super::*;

    #[test]
    fn matches_scipy_golden() {
        for case in golden::WILCOXON {
            let w = wilcoxon_signed_rank(case.x, case.y).unwrap();
            let (method, tol) = match case.branch {
                "Exact" | "Permutation" => (WilcoxonMethod::Exact, 1e-12),
                // statrs 0.19.1's erfc (behind Normal::sf) is good to ~1e-10 relative, not
                // to the last bit (fixed upstream after that release): here <= 1e-10.
                "Normal" => (WilcoxonMethod::Normal, 1e-9),
                other => panic!("unknown branch {other}"),
            };
            assert_eq!(w.method, method, "{}", case.name);
            assert_eq!(w.statistic, case.statistic, "{}", case.name);
            assert_close(case.name, w.p_value, case.p_value, tol);
            assert_eq!(w.n + w.zeros, case.x.len(), "{}", case.name);
            let nf = w.n as f64;
            assert_eq!(w.w_plus + w.w_minus, nf * (nf + 1.0) / 2.0, "{}", case.name);
        }
    }

    #[test]
    fn golden_covers_every_branch() {
        for branch in ["Exact", "Permutation", "Normal"] {
            assert!(
                golden::WILCOXON.iter().any(|c| c.branch == branch),
                "{branch}"
            );
        }
    }

    #[test]
    fn five_positive_differences() {
        // W+ = 15 is the largest of 2^5 equally likely sums: p = 2 / 32.
        let w =
            wilcoxon_signed_rank(&[3.0, 5.0, 7.0, 9.0, 11.0], &[2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        assert_eq!((w.n, w.zeros, w.w_plus, w.w_minus), (5, 0, 15.0, 0.0));
        assert_eq!(
            (w.statistic, w.p_value, w.method),
            (0.0, 0.0625, WilcoxonMethod::Exact)
        );
        // A tie and a zero do not change that: ranks 1.5, 1.5, 3, 4, 5 all positive.
        let w = wilcoxon_signed_rank(
            &[1.0, 1.0, 2.0, 3.0, 4.0, 7.0],
            &[0.0, 0.0, 0.0, 0.0, 0.0, 7.0],
        )
        .unwrap();
        assert_eq!((w.n, w.zeros, w.w_plus), (5, 1, 15.0));
        assert_eq!((w.p_value, w.method), (0.0625, WilcoxonMethod::Exact));
    }

    #[test]
    fn mixed_signs_by_hand() {
        // d = 1, -2, 3, -4, 5: W+ = 9, W- = 6. Counts of W+ = 0..=15 over 32 sign patterns:
        // 1 1 1 2 2 3 3 3 3 3 3 2 2 1 1 1, so P(W+ >= 9) = 13/32 and p = 26/32.
        let w = wilcoxon_signed_rank(&[1.0, -2.0, 3.0, -4.0, 5.0], &[0.0; 5]).unwrap();
        assert_eq!((w.w_plus, w.w_minus, w.statistic), (9.0, 6.0, 6.0));
        assert_eq!(w.p_value, 26.0 / 32.0);
        // Swapping x and y swaps W+ and W- and keeps p.
        let s = wilcoxon_signed_rank(&[0.0; 5], &[1.0, -2.0, 3.0, -4.0, 5.0]).unwrap();
        assert_eq!((s.w_plus, s.w_minus, s.p_value), (6.0, 9.0, w.p_value));
    }

    #[test]
    fn exact_distribution_at_fifty() {
        let doubled: Vec<usize> = (1..=50).map(|r| 2 * r).collect();
        let pmf = signed_rank_pmf(&doubled);
        assert_eq!(pmf.iter().sum::<f64>(), 1.0);
        assert_eq!(pmf[0], 0.5f64.powi(50));
        let x: Vec<f64> = (1..=50).map(f64::from).collect();
        let w = wilcoxon_signed_rank(&x, &[0.0; 50]).unwrap();
        assert_eq!(
            (w.method, w.p_value),
            (WilcoxonMethod::Exact, 0.5f64.powi(49))
        );
        // One more pair switches to the normal approximation.
        let x: Vec<f64> = (1..=51).map(f64::from).collect();
        let w = wilcoxon_signed_rank(&x, &[0.0; 51]).unwrap();
        assert_eq!(w.method, WilcoxonMethod::Normal);
        assert!(w.p_value > 0.0 && w.p_value < 1e-9);
    }

    #[test]
    fn errors_name_the_problem() {
        let e = wilcoxon_signed_rank(&[1.0, 2.0], &[1.0]).unwrap_err();
        assert_eq!(e, StatsError::LengthMismatch { x: 2, y: 1 });
        assert!(e.to_string().contains("x has 2 values, y has 1"), "{e}");
        let e = wilcoxon_signed_rank(&[1.0, f64::NAN], &[0.0, 0.0]).unwrap_err();
        assert_eq!(
            e,
            StatsError::NaN {
                input: "x",
                index: 1
            }
        );
        assert_eq!(e.to_string(), "x[1] is NaN");
        let e = wilcoxon_signed_rank(&[1.0, 2.0], &[f64::NAN, 0.0]).unwrap_err();
        assert_eq!(
            e,
            StatsError::NaN {
                input: "y",
                index: 0
            }
        );
        let e = wilcoxon_signed_rank(&[1.0, f64::INFINITY], &[0.0, f64::INFINITY]).unwrap_err();
        assert_eq!(
            e,
            StatsError::NaN {
                input: "x - y",
                index: 1
            }
        );
        let e = wilcoxon_signed_rank(&[1.0, 2.0], &[1.0, 2.0]).unwrap_err();
        assert_eq!(e, StatsError::NoNonZeroDifference { pairs: 2 });
        assert!(e.to_string().contains("no non-zero difference"), "{e}");
        let e = wilcoxon_signed_rank(&[], &[]).unwrap_err();
        assert_eq!(e, StatsError::NoNonZeroDifference { pairs: 0 });
    }
}
