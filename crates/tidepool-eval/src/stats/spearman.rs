//! Spearman's rank correlation with scipy's p-value.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

use super::{StatsError, check_pairs, summary::ranks};

/// Result of [`spearman`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spearman {
    /// Number of pairs.
    pub n: usize,
    /// Rank correlation in [-1, 1].
    pub rho: f64,
    /// Two-sided p-value of rho = 0.
    pub p_value: f64,
}

/// Spearman rank correlation (average ranks for ties) with scipy's two-sided p-value (t distribution, n-2 df).
///
/// As scipy.stats.spearmanr: rho is Pearson's correlation of the average ranks, t =
/// rho sqrt((n - 2) / ((1 + rho)(1 - rho))), p = 2 P(T > |t|); rho = +-1 gives p = 0.
/// Errors on lengths that differ, a NaN, fewer than 3 pairs, or a constant input.
pub fn spearman(x: &[f64], y: &[f64]) -> Result<Spearman, StatsError> {
    check_pairs(x, y)?;
    let n = x.len();
    if n < 3 {
        return Err(StatsError::TooFew {
            what: "Spearman correlation",
            needed: 3,
            got: n,
        });
    }
    for (input, v) in [("x", x), ("y", y)] {
        if v.iter().all(|&a| a == v[0]) {
            return Err(StatsError::ConstantInput { input, value: v[0] });
        }
    }
    let (rx, ry) = (ranks(x), ranks(y));
    // Average ranks always sum to n(n + 1)/2, so their mean is exactly (n + 1)/2.
    let centre = (n + 1) as f64 / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        let (da, db) = (a - centre, b - centre);
        sxy += da * db;
        sxx += da * da;
        syy += db * db;
    }
    // One square root of the product: exactly +-1 for a monotone relation.
    let rho = (sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0);
    let dof = (n - 2) as f64;
    let p_value = if rho.abs() == 1.0 {
        0.0
    } else {
        let t = rho * (dof / ((1.0 + rho) * (1.0 - rho))).sqrt();
        let dist = StudentsT::new(0.0, 1.0, dof).expect("n - 2 >= 1 degrees of freedom");
        (2.0 * dist.sf(t.abs())).min(1.0)
    };
    Ok(Spearman { n, rho, p_value })
}

#[cfg(test)]
mod tests {
    use super::super::{assert_close, golden};
    use super::*;

    #[test]
    fn matches_scipy_golden() {
        for case in golden::SPEARMAN {
            let s = spearman(case.x, case.y).unwrap();
            assert_eq!(s.n, case.x.len());
            assert_close(case.name, s.rho, case.rho, 1e-12);
            assert_close(case.name, s.p_value, case.p_value, 1e-9);
        }
    }

    #[test]
    fn monotone_and_uncorrelated_by_hand() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let s = spearman(&x, &[2.0, 4.0, 8.0, 16.0, 32.0]).unwrap();
        assert_eq!((s.n, s.rho, s.p_value), (5, 1.0, 0.0));
        let s = spearman(&x, &[-1.0, -4.0, -9.0, -16.0, -25.0]).unwrap();
        assert_eq!((s.rho, s.p_value), (-1.0, 0.0));
        // Rank differences -1, -3, 0, 3, 1: sum of squares 20 = n(n^2 - 1)/6, so rho = 0.
        let s = spearman(&x, &[2.0, 5.0, 3.0, 1.0, 4.0]).unwrap();
        assert_eq!((s.rho, s.p_value), (0.0, 1.0));
    }

    #[test]
    fn errors_name_the_problem() {
        let e = spearman(&[1.0, 2.0, 3.0], &[1.0, 2.0]).unwrap_err();
        assert_eq!(e, StatsError::LengthMismatch { x: 3, y: 2 });
        let e = spearman(&[1.0, 2.0], &[2.0, 1.0]).unwrap_err();
        assert_eq!(
            e,
            StatsError::TooFew {
                what: "Spearman correlation",
                needed: 3,
                got: 2
            }
        );
        assert!(spearman(&[], &[]).is_err());
        let e = spearman(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]).unwrap_err();
        assert_eq!(
            e,
            StatsError::ConstantInput {
                input: "y",
                value: 4.0
            }
        );
        assert!(e.to_string().starts_with("y is constant"), "{e}");
        let e = spearman(&[0.5, 0.5, 0.5], &[1.0, 2.0, 3.0]).unwrap_err();
        assert_eq!(
            e,
            StatsError::ConstantInput {
                input: "x",
                value: 0.5
            }
        );
        let e = spearman(&[1.0, 2.0, f64::NAN], &[1.0, 2.0, 3.0]).unwrap_err();
        assert_eq!(
            e,
            StatsError::NaN {
                input: "x",
                index: 2
            }
        );
        let e = spearman(&[1.0, 2.0, 3.0], &[f64::NAN, 2.0, 3.0]).unwrap_err();
        assert_eq!(
            e,
            StatsError::NaN {
                input: "y",
                index: 0
            }
        );
    }
}
