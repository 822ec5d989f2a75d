//! Rank tests of independent groups, as scipy computes them: the Mann-Whitney U test of two
//! samples and the Kruskal-Wallis H test of two or more. Both rank the pooled values with
//! midranks for ties.
//!
//! Unlike scipy, bad input is an error and never a NaN or a panic: an empty sample, a NaN or
//! an infinity (scipy ranks infinities; this module rejects every non-finite value), fewer
//! than two Kruskal-Wallis groups, or values that are all identical (scipy then gives
//! Mann-Whitney p = 1 and Kruskal-Wallis H = p = NaN).

use std::fmt;
use std::ops::{AddAssign, SubAssign};

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Which input of a rank test a [`RankTestError`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Sample {
    /// The first sample of [`mann_whitney_u`].
    X,
    /// The second sample of [`mann_whitney_u`].
    Y,
    /// Group `i` (0-based) of [`kruskal_wallis`].
    Group(usize),
}

impl fmt::Display for Sample {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Sample::X => f.write_str("x"),
            Sample::Y => f.write_str("y"),
            Sample::Group(i) => write!(f, "groups[{i}]"),
        }
    }
}

/// Why a rank test could not be computed; the message names the input and the problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RankTestError {
    /// A sample with no values.
    #[error("{sample} is empty: the {test} needs at least one value in every sample")]
    EmptySample {
        /// The test ("Mann-Whitney U test" or "Kruskal-Wallis test").
        test: &'static str,
        /// The empty sample.
        sample: Sample,
    },
    /// Fewer than two groups given to [`kruskal_wallis`].
    #[error("the Kruskal-Wallis test needs at least 2 groups, got {got}")]
    TooFewGroups {
        /// Number of groups given.
        got: usize,
    },
    /// A NaN among the values.
    #[error("{sample}[{index}] is NaN")]
    NaN {
        /// The sample holding it.
        sample: Sample,
        /// Position of the first NaN in that sample.
        index: usize,
    },
    /// An infinity among the values.
    #[error("{sample}[{index}] is {value}: rank tests here take finite values only")]
    Infinite {
        /// The sample holding it.
        sample: Sample,
        /// Position of the first infinity in that sample.
        index: usize,
        /// The infinity (positive or negative).
        value: f64,
    },
    /// Every value of every sample is the same: all ranks tie and there is nothing to test.
    #[error("all {n} values are {value}: with every rank tied the {test} is undefined")]
    AllIdentical {
        /// The test ("Mann-Whitney U test" or "Kruskal-Wallis test").
        test: &'static str,
        /// Number of values pooled.
        n: usize,
        /// The value they all have.
        value: f64,
    },
}

const MANN_WHITNEY: &str = "Mann-Whitney U test";
const KRUSKAL_WALLIS: &str = "Kruskal-Wallis test";

/// How the p-value of a [`MannWhitney`] test was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MannWhitneyMethod {
    /// Exact null distribution of U over all C(n_x + n_y, n_x) equally likely arrangements
    /// (scipy's `method="exact"`).
    Exact,
    /// Normal approximation with tie-corrected variance and continuity correction (scipy's
    /// `method="asymptotic", use_continuity=True`).
    Normal,
}

/// Result of [`mann_whitney_u`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MannWhitney {
    /// Number of values in x.
    pub n_x: usize,
    /// Number of values in y.
    pub n_y: usize,
    /// U of x, the statistic scipy reports: R_x - n_x (n_x + 1) / 2 with R_x the sum of x's
    /// midranks in the pooled sample, i.e. the number of pairs (x_i, y_j) with x_i > y_j plus
    /// half the number of tied pairs. U of y is n_x n_y - u.
    pub u: f64,
    /// Rank-biserial correlation 2 u / (n_x n_y) - 1 = P(x > y) - P(x < y) over all pairs,
    /// in [-1, 1]: positive when x tends to be larger, 1 when every x exceeds every y.
    /// (This is minus the "1 - 2U/(n_x n_y)" form some texts use.)
    pub rank_biserial: f64,
    /// Two-sided p-value.
    pub p_value: f64,
    /// Which null distribution gave `p_value`.
    pub method: MannWhitneyMethod,
}

/// Result of [`kruskal_wallis`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KruskalWallis {
    /// Number of values over all groups.
    pub n: usize,
    /// The tie-corrected H statistic (scipy's `statistic`).
    pub h: f64,
    /// Degrees of freedom of the chi-square reference distribution: groups - 1.
    pub df: usize,
    /// P(chi-square with `df` degrees of freedom > h).
    pub p_value: f64,
    /// Mean pooled midrank of each group, in the order given ((n + 1) / 2 under the null).
    pub mean_ranks: Vec<f64>,
}

/// Two-sided Mann-Whitney U test (Wilcoxon rank-sum test) of independent samples x and y.
///
/// Matches scipy 1.17 `mannwhitneyu(x, y, alternative="two-sided", use_continuity=True,
/// method="auto")`. The statistic is U of x (see [`MannWhitney::u`]). The rule of scipy's
/// "auto" (`_mwu_choose_method` in scipy 1.17.1): the exact distribution when at least one
/// sample has at most 8 values and there are no ties in the pooled sample; otherwise (both
/// samples larger than 8, or any tie) the normal approximation.
///
/// Exact: p = min(1, 2 P(U <= min(U_x, U_y))), from the counts of each U over all
/// arrangements (Gaussian binomial coefficients, exact integers while C(n_x + n_y, n_x) fits
/// in an i128, which fails only when the larger sample is huge: from about 2.2e5 values
/// against 8, far more against fewer; then the same recurrence runs in f64). Time and
/// memory grow with min(U_x, U_y) <= n_x n_y / 2.
///
/// Normal: z = (max(U_x, U_y) - n_x n_y / 2 - 1/2) / s with
/// s^2 = n_x n_y / 12 ((N + 1) - sum(t^3 - t) / (N (N - 1))) over tie groups of size t,
/// N = n_x + n_y; p = min(1, 2 Phi(-z)). 2 Phi(-z) is evaluated as P(chi-square_1 > z^2)
/// with statrs's regularized incomplete gamma (about 1e-14 relative for moderate z, where
/// statrs 0.19.1's erfc behind `Normal::sf` is only good to about 1e-10).
///
/// Errors on an empty sample, a NaN or infinite value, or all values identical.
pub fn mann_whitney_u(x: &[f64], y: &[f64]) -> Result<MannWhitney, RankTestError> {
    for (sample, v) in [(Sample::X, x), (Sample::Y, y)] {
        if v.is_empty() {
            return Err(RankTestError::EmptySample {
                test: MANN_WHITNEY,
                sample,
            });
        }
    }
    check_finite(Sample::X, x)?;
    check_finite(Sample::Y, y)?;
    let pooled = pool(MANN_WHITNEY, &[x, y])?;
    let (n_x, n_y) = (x.len(), y.len());
    let nxy = n_x as u128 * n_y as u128;
    // Doubled statistics are exact integers: 2 U_x = 2 R_x - n_x (n_x + 1).
    let u2_x = pooled.doubled_rank_sums[0] - (n_x as u128) * (n_x as u128 + 1);
    let u2_y = 2 * nxy - u2_x;
    let u = u2_x as f64 / 2.0;
    let nxy_f = nxy as f64;
    let rank_biserial = (u2_x as f64 - nxy_f) / nxy_f;

    let exact = n_x.min(n_y) <= 8 && !pooled.has_ties();
    let (p_value, method) = if exact {
        // No ties, so both U are integers.
        let u_min = (u2_x.min(u2_y) / 2) as usize;
        let lower = exact_lower_tail(n_x, n_y, u_min);
        ((2.0 * lower).min(1.0), MannWhitneyMethod::Exact)
    } else {
        let n = (n_x + n_y) as f64;
        // Operations in scipy's order (_get_mwu_z).
        let s = (nxy_f / 12.0 * ((n + 1.0) - pooled.tie_term / (n * (n - 1.0)))).sqrt();
        // U - mean - 1/2 is a multiple of 1/2, exact in f64.
        let z = (u2_x.max(u2_y) as f64 / 2.0 - nxy_f / 2.0 - 0.5) / s;
        let p = if z <= 0.0 {
            1.0 // 2 Phi(-z) >= 1, clipped as scipy does
        } else {
            chi_square_sf(1, z * z).min(1.0)
        };
        (p, MannWhitneyMethod::Normal)
    };
    Ok(MannWhitney {
        n_x,
        n_y,
        u,
        rank_biserial,
        p_value,
        method,
    })
}

/// Kruskal-Wallis H test that two or more independent groups come from the same
/// distribution.
///
/// Matches scipy 1.17 `kruskal(*groups)`: with midranks R over the N pooled values, R_i the
/// rank sum of group i (n_i values),
/// H = 12 / (N (N + 1)) sum_i (R_i - n_i (N + 1) / 2)^2 / n_i, divided by the tie correction
/// 1 - sum(t^3 - t) / (N^3 - N) over tie groups of size t; p = P(chi-square_{k-1} > H) for k
/// groups (statrs's chi-square survival function). The sum of squared deviations is the same
/// H as scipy's 12 / (N (N + 1)) sum R_i^2 / n_i - 3 (N + 1) without its cancellation.
///
/// Errors on fewer than 2 groups, an empty group, a NaN or infinite value, or all values
/// identical (where scipy gives NaN).
pub fn kruskal_wallis(groups: &[&[f64]]) -> Result<KruskalWallis, RankTestError> {
    if groups.len() < 2 {
        return Err(RankTestError::TooFewGroups { got: groups.len() });
    }
    for (i, g) in groups.iter().enumerate() {
        if g.is_empty() {
            return Err(RankTestError::EmptySample {
                test: KRUSKAL_WALLIS,
                sample: Sample::Group(i),
            });
        }
    }
    for (i, g) in groups.iter().enumerate() {
        check_finite(Sample::Group(i), g)?;
    }
    let pooled = pool(KRUSKAL_WALLIS, groups)?;
    let n: usize = groups.iter().map(|g| g.len()).sum();
    let nu = n as u128;
    let mut deviations = 0.0;
    let mut mean_ranks = Vec::with_capacity(groups.len());
    for (g, &r2) in groups.iter().zip(&pooled.doubled_rank_sums) {
        let n_i = g.len() as u128;
        // 2 (R_i - n_i (N + 1) / 2), an exact integer.
        let d2 = r2 as i128 - (n_i * (nu + 1)) as i128;
        let d2 = d2 as f64;
        deviations += d2 * d2 / (4.0 * n_i as f64);
        mean_ranks.push(r2 as f64 / (2.0 * n_i as f64));
    }
    let nf = n as f64;
    let ties = 1.0 - pooled.tie_term / ((nu * nu * nu - nu) as f64);
    let h = 12.0 / (nf * (nf + 1.0)) * deviations / ties;
    let df = groups.len() - 1;
    Ok(KruskalWallis {
        n,
        h,
        df,
        p_value: chi_square_sf(df, h),
        mean_ranks,
    })
}

/// The first NaN or infinity in `values` as an error naming `sample`.
fn check_finite(sample: Sample, values: &[f64]) -> Result<(), RankTestError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) if values[index].is_nan() => Err(RankTestError::NaN { sample, index }),
        Some(index) => Err(RankTestError::Infinite {
            sample,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Rank sums and ties of finite samples ranked together.
struct Pooled {
    /// Twice the sum of each sample's midranks (an integer: ties share (first + last) / 2).
    doubled_rank_sums: Vec<u128>,
    /// Sum over groups of tied values of t^3 - t (t = group size), exact while below 2^53.
    tie_term: f64,
}

impl Pooled {
    fn has_ties(&self) -> bool {
        self.tie_term > 0.0
    }
}

/// Ranks the non-empty, finite `samples` together (midranks; -0.0 ties with 0.0). Errors if
/// every value is the same.
fn pool(test: &'static str, samples: &[&[f64]]) -> Result<Pooled, RankTestError> {
    let mut all: Vec<(f64, usize)> = samples
        .iter()
        .enumerate()
        .flat_map(|(s, v)| v.iter().map(move |&a| (a, s)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = all.len();
    if all[0].0 == all[n - 1].0 {
        return Err(RankTestError::AllIdentical {
            test,
            n,
            value: all[0].0,
        });
    }
    let mut doubled_rank_sums = vec![0u128; samples.len()];
    let mut tie_term = 0u128;
    let mut start = 0;
    while start < n {
        let v = all[start].0;
        let t = all[start..].iter().take_while(|a| a.0 == v).count();
        let end = start + t;
        // 1-based positions start + 1 ..= end share (start + 1 + end) / 2.
        let doubled = (start + 1 + end) as u128;
        for &(_, s) in &all[start..end] {
            doubled_rank_sums[s] += doubled;
        }
        let t = t as u128;
        tie_term += t * t * t - t;
        start = end;
    }
    Ok(Pooled {
        doubled_rank_sums,
        tie_term: tie_term as f64,
    })
}

/// P(chi-square with `df` degrees of freedom > x), 1 for x <= 0.
fn chi_square_sf(df: usize, x: f64) -> f64 {
    ChiSquared::new(df as f64)
        .expect("df >= 1 is a valid chi-square")
        .sf(x)
}

/// P(U <= u_max) under the null for samples of sizes n1 and n2 without ties.
fn exact_lower_tail(n1: usize, n2: usize, u_max: usize) -> f64 {
    let (m, n) = (n1.min(n2), n1.max(n2));
    match binomial_i128(m + n, m) {
        Some(total) => {
            let cum: i128 = u_counts(m, n, u_max, 0i128, 1i128).into_iter().sum();
            cum as f64 / total as f64
        }
        None => {
            let total: f64 = (1..=m).map(|i| (n + i) as f64 / i as f64).product();
            let cum: f64 = u_counts(m, n, u_max, 0.0, 1.0).into_iter().sum();
            cum / total
        }
    }
}

/// C(n, k) if it fits in an i128.
fn binomial_i128(n: usize, k: usize) -> Option<i128> {
    let mut c: i128 = 1;
    for i in 1..=k {
        // c = C(n - k + i - 1, i - 1), so c (n - k + i) is divisible by i.
        c = c.checked_mul((n - k + i) as i128)? / i as i128;
    }
    Some(c)
}

/// Number of arrangements with U = u for u = 0..=u_max, for samples of sizes m <= n: the
/// coefficients of the Gaussian binomial [m + n choose m]_q = prod_{k=1}^{m} (1 - q^{n+k}) /
/// (1 - q^k) (partitions of u into at most m parts of at most n), built one factor at a
/// time; every partial product is a polynomial, so the truncation at u_max is exact.
/// In i128 the counts are exact (every intermediate lies in [-C(m+n, m), C(m+n, m)]).
fn u_counts<T: Copy + AddAssign + SubAssign>(
    m: usize,
    n: usize,
    u_max: usize,
    zero: T,
    one: T,
) -> Vec<T> {
    let mut c = vec![zero; u_max + 1];
    c[0] = one;
    for k in 1..=m {
        let shift = n + k;
        // Times (1 - q^shift): descending, so c[u - shift] is still the old coefficient.
        for u in (shift..=u_max).rev() {
            let v = c[u - shift];
            c[u] -= v;
        }
        // Divided by (1 - q^k): ascending, so c[u - k] is already the new coefficient.
        for u in k..=u_max {
            let v = c[u - k];
            c[u] += v;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::super::assert_close;
    use super::*;

    struct MwCase {
        name: &'static str,
        x: &'static [f64],
        y: &'static [f64],
        method: MannWhitneyMethod,
        u: f64,
        p_value: f64,
    }

    // scipy 1.17.1, numpy 2.4.6 (Python 3.11):
    //     r = scipy.stats.mannwhitneyu(x, y, alternative="two-sided", method="auto")
    //     u, p = float(r.statistic), float(r.pvalue)   # printed with repr
    // `method` is the branch "auto" took, checked by repeating the call with
    // method="exact" / method="asymptotic" and getting the identical result. Inputs: the
    // literals below (random ones from numpy.random.default_rng(7), rounded).
    const MANN_WHITNEY_GOLDEN: &[MwCase] = &[
        MwCase {
            name: "exact_3v4",
            x: &[1.1, 3.4, 2.2],
            y: &[4.5, 5.0, 0.3, 6.1],
            method: MannWhitneyMethod::Exact,
            u: 3.0,
            p_value: 0.4,
        },
        MwCase {
            name: "exact_separated_8v8",
            x: &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
            y: &[9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0],
            method: MannWhitneyMethod::Exact,
            u: 0.0,
            p_value: 0.0001554001554001554,
        },
        MwCase {
            name: "exact_8v8",
            x: &[0.001, 0.299, -0.274, -0.891, -0.455, -0.992, 0.06, 1.34],
            y: &[0.308, 0.18, 1.29, 1.157, 0.905, -0.13, 0.771, 1.495],
            method: MannWhitneyMethod::Exact,
            u: 11.0,
            p_value: 0.028127428127428127,
        },
        MwCase {
            // Only one sample needs to be small for "auto" to pick the exact distribution.
            name: "exact_5v40",
            x: &[-0.344, 0.542, -0.901, -0.29, -0.842],
            y: &[
                -0.235, -1.267, 0.271, 0.157, -0.187, -2.517, -0.539, -0.049, 0.113, -1.53, -0.478,
                -0.979, -0.809, 1.061, -0.808, -0.033, 0.884, -0.584, -0.112, 0.11, 0.064, -1.225,
                0.076, 1.359, -1.547, 0.859, 0.119, -0.641, 2.0, 0.762, -1.199, 0.075, 0.577,
                -0.189, 0.683, -0.067, 0.667, 1.439, -0.676, 0.203,
            ],
            method: MannWhitneyMethod::Exact,
            u: 72.0,
            p_value: 0.3311438671620181,
        },
        MwCase {
            name: "normal_9v9",
            x: &[
                -0.463, 0.127, -1.187, -0.579, -0.196, 0.899, 1.145, -1.324, -0.795,
            ],
            y: &[
                1.647, -0.992, 0.537, 0.903, 2.257, 1.689, 0.673, 0.631, 0.75,
            ],
            method: MannWhitneyMethod::Normal,
            u: 16.0,
            p_value: 0.034069195144143936,
        },
        MwCase {
            name: "normal_ties_6v7",
            x: &[1.0, 2.0, 2.0, 3.0, 5.0, 5.0],
            y: &[2.0, 3.0, 4.0, 5.0, 6.0, 6.0, 7.0],
            method: MannWhitneyMethod::Normal,
            u: 9.5,
            p_value: 0.11105494577590766,
        },
        MwCase {
            // U at its mean: 2 Phi(-z) > 1 (continuity correction), clipped to 1.
            name: "normal_u_at_mean",
            x: &[1.0, 4.0],
            y: &[2.0, 3.0, 2.0, 3.0],
            method: MannWhitneyMethod::Normal,
            u: 4.0,
            p_value: 1.0,
        },
        MwCase {
            name: "normal_separated_30v30",
            x: &[
                1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
                16.0, 17.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0, 24.0, 25.0, 26.0, 27.0, 28.0, 29.0,
                30.0,
            ],
            y: &[
                31.0, 32.0, 33.0, 34.0, 35.0, 36.0, 37.0, 38.0, 39.0, 40.0, 41.0, 42.0, 43.0, 44.0,
                45.0, 46.0, 47.0, 48.0, 49.0, 50.0, 51.0, 52.0, 53.0, 54.0, 55.0, 56.0, 57.0, 58.0,
                59.0, 60.0,
            ],
            method: MannWhitneyMethod::Normal,
            u: 0.0,
            p_value: 3.019859359162157e-11,
        },
        MwCase {
            // -0.0 and 0.0 tie, as in scipy.
            name: "normal_ties_60v45",
            x: &[
                2.25, -0.75, -0.5, 0.5, -0.25, -0.25, -1.75, -0.0, -0.75, 1.75, 1.0, -0.0, 1.0,
                -0.5, 1.5, -0.0, 1.0, -2.0, 0.5, -2.5, -3.0, -0.5, -1.25, 0.25, 3.25, -1.25, -1.0,
                0.25, 0.75, -0.25, -0.25, 1.0, 0.75, -1.5, -0.0, 0.0, -1.5, 0.5, -1.25, 1.5, 0.25,
                0.25, -1.0, -0.25, -3.0, -1.75, 0.5, -3.25, 1.25, -2.5, 1.25, -1.25, 1.25, 0.25,
                -2.25, 1.75, 2.25, -0.0, -0.5, -0.25,
            ],
            y: &[
                -1.0, 2.25, -0.25, 0.5, -0.75, -0.5, -1.5, 2.5, 0.25, 2.0, 0.5, -0.5, 0.0, -0.25,
                0.5, -0.0, 0.0, -1.5, -0.75, 3.0, -0.5, -1.0, 1.0, 2.5, -1.75, 0.25, -0.5, -2.25,
                1.5, 0.5, 0.5, -0.75, 1.25, -0.25, 0.25, -1.25, -1.25, 2.5, -0.25, 1.0, 0.5, -0.25,
                -0.25, 1.5, 0.0,
            ],
            method: MannWhitneyMethod::Normal,
            u: 1215.5,
            p_value: 0.3844188448066047,
        },
    ];

    struct KwCase {
        name: &'static str,
        groups: &'static [&'static [f64]],
        h: f64,
        p_value: f64,
    }

    // scipy 1.17.1, numpy 2.4.6 (Python 3.11):
    //     r = scipy.stats.kruskal(*groups); h, p = float(r.statistic), float(r.pvalue)
    // The first two are scipy's docstring examples. H was also computed exactly with
    // fractions.Fraction: scipy's H is within 8e-15 relative of it in every case.
    const KRUSKAL_GOLDEN: &[KwCase] = &[
        KwCase {
            name: "docstring_two_groups",
            groups: &[&[1.0, 3.0, 5.0, 7.0, 9.0], &[2.0, 4.0, 6.0, 8.0, 10.0]],
            h: 0.2727272727272734,
            p_value: 0.6015081344405895,
        },
        KwCase {
            name: "docstring_ties",
            groups: &[&[1.0, 1.0, 1.0], &[2.0, 2.0, 2.0], &[2.0, 2.0]],
            h: 7.0,
            p_value: 0.0301973834223185,
        },
        KwCase {
            name: "singletons",
            groups: &[&[3.0], &[1.0], &[2.0]],
            h: 2.0,
            p_value: 0.36787944117144245,
        },
        KwCase {
            name: "three_groups_ties",
            groups: &[
                &[2.5, 3.0, 3.0, 4.5, 1.0],
                &[3.0, 5.5, 6.0, 4.5],
                &[1.0, 1.0, 2.5, 7.0, 3.0, 2.0, 0.5],
            ],
            h: 4.835305507745277,
            p_value: 0.08913058353306753,
        },
        KwCase {
            name: "four_groups_ties",
            groups: &[
                &[-0.25, 0.0, 1.25, 0.75, 0.5, -0.5],
                &[-1.0, 1.25, 1.25, 0.25, 0.75, 1.0, 1.25, 1.25, -0.25],
                &[2.5, -0.25, 1.75, 1.5],
                &[0.25, 1.5, 1.0, -1.75, -2.25, 0.25, -1.5],
            ],
            h: 5.703525219117841,
            p_value: 0.12695982730349342,
        },
        KwCase {
            name: "four_groups_large_ties",
            groups: &[
                &[
                    -0.0, 1.75, -3.25, -4.25, 0.5, 0.0, -0.5, 0.0, -1.75, -3.0, -0.25, -2.0, -3.25,
                    1.0, -0.0, 0.75, -2.0, -1.25, -2.0, -1.75, 0.5, -1.5, 0.75, 0.75, 4.0, -2.75,
                    1.75, -0.25, -0.0, -3.0, -1.0, 1.5, -0.25, 0.25, -0.5, 2.25, -0.0, -4.5, -1.5,
                    -4.0, -6.5, -1.0, 2.75, 0.0, -2.25, -2.0, 2.25, 0.25, 0.0, -0.0,
                ],
                &[
                    0.5, 2.0, 1.5, 0.75, -1.75, 1.5, -1.0, 2.5, -2.25, 0.0, 0.5, -2.25, 3.75, 3.25,
                    -0.5, 2.0, 1.25, -4.75, 1.0, 0.25, 0.5, -1.75, -0.25, 0.0, 2.75, 1.0, 0.5, 3.5,
                    -0.75, -0.5, -3.25, 3.5, 2.25, 2.25, 1.75, 0.5, 0.75, -0.0, -0.0, 0.5, 3.5,
                    1.5, 0.25, -0.75, -0.75, 3.5, 1.5, 0.5, -0.25, -1.75, 0.25, 2.25, -0.5, -0.0,
                    -0.0, 0.5, -2.75, -0.0, -1.25, 2.25, -1.25, 1.5, 3.5, -0.25, -0.75,
                ],
                &[
                    0.5, 0.0, -2.0, 1.0, 4.25, -0.5, -0.25, -2.0, 0.75, -2.5, -2.0, 2.75, -1.75,
                    2.25, 3.25, 0.5, 1.25, 4.0, -0.25, -1.0, -2.5, 0.25, 3.0, 2.0, -1.75, -1.5,
                    -1.0, 0.75, -0.25, 0.5, 0.75, -0.5, 0.0, 0.5, -0.0, 1.0, 3.75, 1.25, 0.25,
                    -3.25, 1.0, -3.75, -2.75, 1.75, 1.5, -0.25, -3.25, -0.75, -1.25, 1.25, 4.5,
                    0.5, -1.5, -2.25, -0.0, -0.25, -2.25, 0.25, -2.25, 2.25, 2.25, 2.25, -0.75,
                    1.25, -0.25, -0.75, -0.5, -2.5, -2.75, 1.75, -0.25, 0.5, 2.0, -3.25, -1.5, 0.5,
                    1.0, -0.75, 2.25, 0.5,
                ],
                &[
                    -2.75, -2.25, 1.25, 0.75, -4.0, 2.5, 1.0, 2.5, -1.0, -1.0, -2.5, 4.75, -0.75,
                    3.0, -1.5, 0.0, -3.75, -1.0, 1.75, -2.75, 1.75, 0.25, -2.5, -1.25, -1.25, -0.5,
                    -1.25, -2.0, -1.0, -2.25, -3.0, -0.5, 1.5, -3.25, -0.25, -1.5, -2.25, 1.5,
                    -1.25, 2.75, -1.75, 0.5, -0.75, -1.75, 1.0, -0.5, 1.0, -0.5, -2.5, -0.5, -0.25,
                    1.5, -2.0, -0.5, -3.75,
                ],
            ],
            h: 15.480846359856367,
            p_value: 0.0014486023081826164,
        },
        KwCase {
            name: "three_groups_40_each_tiny_p",
            groups: &[
                &[
                    0.651, -1.081, -1.806, -0.059, 1.106, -1.524, -1.088, -0.743, -1.129, 0.379,
                    -0.807, -0.722, 0.583, -0.756, 0.433, -0.971, -1.212, -1.835, 1.861, -0.32,
                    0.244, -0.031, 0.16, 0.05, 1.908, -1.039, -1.557, -1.012, -1.335, 0.747, 0.82,
                    -0.961, -1.39, -0.355, 1.391, -2.82, 0.527, -1.076, 1.04, -1.078,
                ],
                &[
                    1.215, -0.006, 0.523, 2.886, 2.321, 1.098, 0.63, -0.394, 1.106, 1.469, 1.416,
                    1.406, 0.378, 1.434, 1.461, 2.791, 3.367, 1.363, 0.734, 1.435, 0.892, 0.758,
                    1.441, 0.457, 2.106, 1.396, 1.75, 1.317, 0.773, 0.552, 1.263, 0.951, 1.734,
                    1.496, 0.138, 1.567, 0.157, 0.884, 1.206, -0.575,
                ],
                &[
                    3.092, 3.151, 2.842, 2.576, 2.626, 2.023, 2.73, 2.447, 3.092, 1.796, 3.236,
                    3.143, 2.858, 2.561, 3.552, 1.335, 3.46, 3.243, 3.283, 3.383, 2.346, 2.741,
                    3.637, 3.431, 3.207, 1.486, 3.538, 4.169, 4.01, 3.234, 1.442, 3.943, 2.853,
                    0.467, 3.377, 1.508, 1.704, 2.365, 4.273, 2.629,
                ],
            ],
            h: 81.47369599413845,
            p_value: 2.0333479618212552e-18,
        },
    ];

    #[test]
    fn mann_whitney_matches_scipy_auto_to_1e12() {
        for case in MANN_WHITNEY_GOLDEN {
            let r = mann_whitney_u(case.x, case.y).unwrap();
            assert_eq!(r.method, case.method, "{}", case.name);
            assert_eq!(r.u, case.u, "{}", case.name);
            assert_close(case.name, r.p_value, case.p_value, 1e-12);
            assert_eq!(
                (r.n_x, r.n_y),
                (case.x.len(), case.y.len()),
                "{}",
                case.name
            );
            let pairs = (r.n_x * r.n_y) as f64;
            let r_want = 2.0 * r.u / pairs - 1.0;
            assert!((r.rank_biserial - r_want).abs() <= 1e-15, "{}", case.name);
        }
    }

    #[test]
    fn mann_whitney_golden_covers_both_methods() {
        for method in [MannWhitneyMethod::Exact, MannWhitneyMethod::Normal] {
            assert!(
                MANN_WHITNEY_GOLDEN.iter().any(|c| c.method == method),
                "{method:?}"
            );
        }
    }

    #[test]
    fn kruskal_matches_scipy_to_1e12() {
        for case in KRUSKAL_GOLDEN {
            let r = kruskal_wallis(case.groups).unwrap();
            assert_eq!(r.df, case.groups.len() - 1, "{}", case.name);
            assert_eq!(r.n, case.groups.iter().map(|g| g.len()).sum::<usize>());
            assert_close(case.name, r.h, case.h, 1e-12);
            assert_close(case.name, r.p_value, case.p_value, 1e-12);
        }
    }

    #[test]
    fn kruskal_h_is_exact_where_scipy_loses_digits() {
        // H = 35/124218 exactly (fractions.Fraction from the midranks). scipy 1.17.1's
        // kruskal(a, b) gives H = 0.0002817627075043866, 2.2e-11 relative off: its
        // 12/(N(N+1)) sum R_i^2/n_i - 3(N+1) subtracts 108 from a number 3e-4 above it. The
        // p-value (scipy: 0.9866075071516902) hardly moves.
        let a = [
            2.0, 1.0, -1.0, -1.0, 0.0, 1.0, -2.0, 0.0, 0.0, 5.0, 0.0, 2.0, -3.0, 2.0, 2.0, -2.0,
            2.0, 1.0,
        ];
        let b = [
            -3.0, 0.0, 2.0, 1.0, 2.0, 1.0, 3.0, -1.0, 1.0, 0.0, 6.0, 0.0, 1.0, -0.0, -3.0, -1.0,
            1.0,
        ];
        let r = kruskal_wallis(&[&a, &b]).unwrap();
        assert_close("H", r.h, 35.0 / 124218.0, 1e-15);
        assert_close("p", r.p_value, 0.9866075071516902, 1e-12);
    }

    #[test]
    fn chi_square_sf_matches_scipy_to_1e12() {
        // scipy 1.17.1: float(scipy.stats.chi2.sf(x, df)) (= scipy.special.chdtrc(df, x)).
        let golden = [
            (1, 0.3, 0.583882420770365),
            (1, 4.0, 0.04550026389635857),
            (1, 60.0, 9.485737571073857e-15),
            (2, 7.5, 0.023517745856009114),
            (3, 0.05, 0.9970706672353801),
            (3, 21.7, 7.531108164314014e-05),
            (5, 100.0, 5.285148360943219e-20),
        ];
        for (df, x, want) in golden {
            assert_close(&format!("df={df} x={x}"), chi_square_sf(df, x), want, 1e-12);
        }
        assert_eq!(chi_square_sf(2, 0.0), 1.0);
        assert_eq!(chi_square_sf(2, -1e-15), 1.0);
    }

    #[test]
    fn auto_is_exact_iff_a_sample_has_at_most_8_values_and_no_ties() {
        let seq = |a: usize, b: usize| (a..b).map(|i| i as f64).collect::<Vec<_>>();
        let method = |x: &[f64], y: &[f64]| mann_whitney_u(x, y).unwrap().method;
        assert_eq!(method(&[1.0], &[0.0]), MannWhitneyMethod::Exact);
        assert_eq!(method(&seq(0, 8), &seq(8, 108)), MannWhitneyMethod::Exact);
        assert_eq!(method(&seq(8, 108), &seq(0, 8)), MannWhitneyMethod::Exact);
        assert_eq!(method(&seq(0, 9), &seq(9, 18)), MannWhitneyMethod::Normal);
        // One tie anywhere in the pooled sample forces the normal approximation.
        assert_eq!(
            method(&[1.0, 2.0, 3.0], &[3.0, 4.0, 5.0]),
            MannWhitneyMethod::Normal
        );
        assert_eq!(
            method(&[1.0, 2.0, 2.0], &[3.0, 4.0, 5.0]),
            MannWhitneyMethod::Normal
        );
    }

    #[test]
    fn exact_p_and_rank_biserial_by_hand() {
        // Every x below every y: U = 0, the least likely of C(7, 3) = 35 arrangements.
        let r = mann_whitney_u(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0, 7.0]).unwrap();
        assert_eq!((r.u, r.rank_biserial), (0.0, -1.0));
        assert_eq!(
            (r.p_value, r.method),
            (2.0 / 35.0, MannWhitneyMethod::Exact)
        );
        // U counts for sizes 2 and 2 (u = 0..=4): 1 1 2 1 1 of 6; U = 1 gives p = 2 * 2/6.
        let r = mann_whitney_u(&[1.0, 3.0], &[2.0, 4.0]).unwrap();
        assert_eq!((r.u, r.rank_biserial), (1.0, -0.5));
        assert_eq!(r.p_value, 2.0 * 2.0 / 6.0);
        // U at the centre: 2 P(U <= 2) = 8/6, clipped to 1.
        let r = mann_whitney_u(&[1.0, 4.0], &[2.0, 3.0]).unwrap();
        assert_eq!((r.u, r.rank_biserial, r.p_value), (2.0, 0.0, 1.0));
    }

    #[test]
    fn swapping_samples_mirrors_u_and_rank_biserial_and_keeps_p() {
        let cases: [(&[f64], &[f64]); 3] = [
            (&[0.3, 1.7, 2.2], &[1.0, 4.5, 5.0, 6.1]),
            (
                &[1.0, 2.0, 2.0, 3.0, 5.0, 5.0],
                &[2.0, 3.0, 4.0, 5.0, 6.0, 6.0, 7.0],
            ),
            (MANN_WHITNEY_GOLDEN[4].x, MANN_WHITNEY_GOLDEN[4].y),
        ];
        for (x, y) in cases {
            let a = mann_whitney_u(x, y).unwrap();
            let b = mann_whitney_u(y, x).unwrap();
            assert_eq!(a.u + b.u, (x.len() * y.len()) as f64);
            assert_eq!(a.rank_biserial, -b.rank_biserial);
            assert_eq!((a.p_value, a.method), (b.p_value, b.method));
        }
    }

    #[test]
    fn u_counts_f64_agree_with_exact_i128_counts() {
        // C(2008, 8) is about 5e21 > 2^53, so the f64 counts are rounded; the tail
        // probabilities still agree to 1e-13 relative, below and above n (where the
        // recurrence starts subtracting).
        let (m, n, u_max) = (8, 2000, 8000);
        let exact = u_counts(m, n, u_max, 0i128, 1i128);
        let float = u_counts(m, n, u_max, 0.0, 1.0);
        let total = binomial_i128(m + n, m).unwrap();
        let (mut cum_exact, mut cum_float) = (0i128, 0.0);
        for u in 0..=u_max {
            cum_exact += exact[u];
            cum_float += float[u];
            if u % 500 == 0 || u == u_max {
                let want = cum_exact as f64 / total as f64;
                assert_close(&format!("u={u}"), cum_float / total as f64, want, 1e-13);
            }
        }
        // The whole distribution (by symmetry, u up to m n / 2 is half of it plus the centre).
        let full = u_counts(3, 4, 12, 0i128, 1i128);
        assert_eq!(full, [1, 1, 2, 3, 4, 4, 5, 4, 4, 3, 2, 1, 1]);
        assert_eq!(full.iter().sum::<i128>(), binomial_i128(7, 3).unwrap());
    }

    #[test]
    fn exact_tail_beyond_i128_matches_partition_counts() {
        // 8 against 250000 values: C(250008, 8) ~ 3.8e38 overflows i128, so the f64
        // recurrence runs. For u <= n, the count with U = u is the number of partitions of
        // u into parts of size at most 8, counted here independently.
        let n = 250_000;
        assert!(binomial_i128(n + 8, 8).is_none());
        let y: Vec<f64> = (1..=n).map(|i| i as f64).collect();
        // Seven x below every y, one above exactly 100 of them: U of x = 100.
        let x = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 100.5];
        let r = mann_whitney_u(&x, &y).unwrap();
        assert_eq!((r.u, r.method), (100.0, MannWhitneyMethod::Exact));
        let mut partitions = vec![0.0f64; 101];
        partitions[0] = 1.0;
        for part in 1..=8 {
            for u in part..=100 {
                partitions[u] += partitions[u - part];
            }
        }
        let total: f64 = (1..=8).map(|i| (n + i) as f64 / i as f64).product();
        let want = 2.0 * partitions.iter().sum::<f64>() / total;
        assert_close("p", r.p_value, want, 1e-13);
    }

    #[test]
    fn kruskal_by_hand_with_ties_and_mean_ranks() {
        // Pooled ranks: three 1s share 2, five 2s share 6.
        let r = kruskal_wallis(&[&[1.0, 1.0, 1.0], &[2.0, 2.0, 2.0], &[2.0, 2.0]]).unwrap();
        assert_eq!((r.n, r.df, r.h), (8, 2, 7.0));
        assert_eq!(r.mean_ranks, [2.0, 6.0, 6.0]);
        // Equal mean ranks: H = 0 exactly and p = 1.
        let r = kruskal_wallis(&[&[1.0, 4.0], &[2.0, 3.0]]).unwrap();
        assert_eq!((r.h, r.p_value, r.mean_ranks), (0.0, 1.0, vec![2.5, 2.5]));
    }

    #[test]
    fn kruskal_of_two_groups_is_the_squared_mann_whitney_z_without_continuity() {
        let (x, y) = (MANN_WHITNEY_GOLDEN[8].x, MANN_WHITNEY_GOLDEN[8].y);
        let mw = mann_whitney_u(x, y).unwrap();
        let kw = kruskal_wallis(&[x, y]).unwrap();
        let pooled = pool(MANN_WHITNEY, &[x, y]).unwrap();
        let (n1, n2) = (x.len() as f64, y.len() as f64);
        let n = n1 + n2;
        let var = n1 * n2 / 12.0 * ((n + 1.0) - pooled.tie_term / (n * (n - 1.0)));
        let z = (mw.u - n1 * n2 / 2.0) / var.sqrt();
        assert_close("H = z^2", kw.h, z * z, 1e-12);
    }

    #[test]
    fn invalid_input_is_an_error_naming_the_sample() {
        let e = mann_whitney_u(&[], &[1.0]).unwrap_err();
        assert_eq!(
            e,
            RankTestError::EmptySample {
                test: "Mann-Whitney U test",
                sample: Sample::X
            }
        );
        assert_eq!(
            e.to_string(),
            "x is empty: the Mann-Whitney U test needs at least one value in every sample"
        );
        let e = mann_whitney_u(&[1.0], &[]).unwrap_err();
        assert!(matches!(
            e,
            RankTestError::EmptySample {
                sample: Sample::Y,
                ..
            }
        ));
        let e = mann_whitney_u(&[1.0, f64::NAN], &[2.0]).unwrap_err();
        assert_eq!(
            e,
            RankTestError::NaN {
                sample: Sample::X,
                index: 1
            }
        );
        assert_eq!(e.to_string(), "x[1] is NaN");
        let e = mann_whitney_u(&[1.0], &[2.0, 3.0, f64::NEG_INFINITY]).unwrap_err();
        assert_eq!(
            e,
            RankTestError::Infinite {
                sample: Sample::Y,
                index: 2,
                value: f64::NEG_INFINITY
            }
        );
        assert_eq!(
            e.to_string(),
            "y[2] is -inf: rank tests here take finite values only"
        );

        assert_eq!(
            kruskal_wallis(&[]).unwrap_err(),
            RankTestError::TooFewGroups { got: 0 }
        );
        let e = kruskal_wallis(&[&[1.0, 2.0]]).unwrap_err();
        assert_eq!(e, RankTestError::TooFewGroups { got: 1 });
        assert_eq!(
            e.to_string(),
            "the Kruskal-Wallis test needs at least 2 groups, got 1"
        );
        let e = kruskal_wallis(&[&[1.0], &[2.0], &[]]).unwrap_err();
        assert_eq!(
            e,
            RankTestError::EmptySample {
                test: "Kruskal-Wallis test",
                sample: Sample::Group(2)
            }
        );
        assert!(e.to_string().starts_with("groups[2] is empty"), "{e}");
        let e = kruskal_wallis(&[&[1.0], &[2.0, f64::INFINITY]]).unwrap_err();
        assert!(
            matches!(e, RankTestError::Infinite { sample: Sample::Group(1), index: 1, value }
                if value == f64::INFINITY),
            "{e:?}"
        );
        let e = kruskal_wallis(&[&[1.0], &[2.0], &[f64::NAN]]).unwrap_err();
        assert_eq!(
            e,
            RankTestError::NaN {
                sample: Sample::Group(2),
                index: 0
            }
        );
        assert_eq!(e.to_string(), "groups[2][0] is NaN");
    }

    #[test]
    fn all_identical_values_are_an_error_not_nan() {
        // scipy 1.17.1: mannwhitneyu gives p = 1 here (z = -inf), kruskal gives H = p = NaN.
        let e = mann_whitney_u(&[2.0, 2.0, 2.0], &[2.0, 2.0]).unwrap_err();
        assert_eq!(
            e,
            RankTestError::AllIdentical {
                test: "Mann-Whitney U test",
                n: 5,
                value: 2.0
            }
        );
        assert_eq!(
            e.to_string(),
            "all 5 values are 2: with every rank tied the Mann-Whitney U test is undefined"
        );
        assert!(matches!(
            mann_whitney_u(&[1.0], &[1.0]),
            Err(RankTestError::AllIdentical { n: 2, .. })
        ));
        // -0.0 equals 0.0.
        let e = kruskal_wallis(&[&[0.0, -0.0], &[0.0], &[-0.0, 0.0]]).unwrap_err();
        assert!(
            matches!(e, RankTestError::AllIdentical { test: "Kruskal-Wallis test", n: 5, value }
                if value == 0.0),
            "{e:?}"
        );
        // One differing value is enough.
        assert!(mann_whitney_u(&[2.0, 2.0, 2.0], &[2.0, 2.5]).is_ok());
        assert!(kruskal_wallis(&[&[1.0, 1.0], &[1.0], &[1.0, 1.0 + f64::EPSILON]]).is_ok());
    }
}
