//! Statistics for the study report: summaries (quantiles, boxplot numbers, mean, sd),
//! a seeded bootstrap interval of the mean, the Wilcoxon signed-rank test, Spearman's
//! rank correlation. Each matches its numpy/scipy counterpart (named in its doc), checked
//! against golden values from `scripts/golden_stats.py`.
//!
//! Everything takes plain slices and does no I/O. Bad input never panics: functions that
//! return `Option` give `None` (the doc says when), the tests give a [`StatsError`].

mod bootstrap;
mod ranks;
mod spearman;
mod summary;
mod wilcoxon;

#[cfg(test)]
mod golden;

pub use bootstrap::{Interval, bootstrap_mean_ci};
pub use ranks::{
    KruskalWallis, MannWhitney, MannWhitneyMethod, RankTestError, Sample, kruskal_wallis,
    mann_whitney_u,
};
pub use spearman::{Spearman, spearman};
pub use summary::{BoxStats, box_stats, mean, percentile_among, quantile, ranks, sd};
pub use wilcoxon::{Wilcoxon, WilcoxonMethod, wilcoxon_signed_rank};

/// Why a test could not be computed; the message names the input and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// Paired samples of different lengths.
    #[error("paired samples differ in length: x has {x} values, y has {y}")]
    LengthMismatch {
        /// Length of x.
        x: usize,
        /// Length of y.
        y: usize,
    },
    /// A NaN among the values (`input` is "x", "y" or "x - y", e.g. for inf - inf).
    #[error("{input}[{index}] is NaN")]
    NaN {
        /// Which input holds the NaN.
        input: &'static str,
        /// Position of the first NaN.
        index: usize,
    },
    /// Every difference x - y is zero (or there are no pairs), so no rank is left to test.
    #[error(
        "no non-zero difference x - y among {pairs} pairs: the Wilcoxon test needs at least one"
    )]
    NoNonZeroDifference {
        /// Number of pairs given.
        pairs: usize,
    },
    /// Fewer values than the method needs.
    #[error("{what} needs at least {needed} pairs, got {got}")]
    TooFew {
        /// The method.
        what: &'static str,
        /// Minimum number of pairs.
        needed: usize,
        /// Number given.
        got: usize,
    },
    /// An input whose values are all equal: its ranks have no variance.
    #[error("{input} is constant (every value is {value}), so the rank correlation is undefined")]
    ConstantInput {
        /// "x" or "y".
        input: &'static str,
        /// The value every element has.
        value: f64,
    },
}

/// The first NaN in `values` as an error naming `input`, so tests reject NaN up front.
fn check_nan(input: &'static str, values: &[f64]) -> Result<(), StatsError> {
    match values.iter().position(|v| v.is_nan()) {
        Some(index) => Err(StatsError::NaN { input, index }),
        None => Ok(()),
    }
}

/// Checks paired inputs: equal lengths and no NaN in either.
fn check_pairs(x: &[f64], y: &[f64]) -> Result<(), StatsError> {
    if x.len() != y.len() {
        return Err(StatsError::LengthMismatch {
            x: x.len(),
            y: y.len(),
        });
    }
    check_nan("x", x)?;
    check_nan("y", y)
}

/// Relative-or-absolute closeness for the tests: |a - b| <= tol * max(|a|, |b|, tiny).
#[cfg(test)]
fn assert_close(what: &str, got: f64, want: f64, rel: f64) {
    let scale = got.abs().max(want.abs()).max(f64::MIN_POSITIVE);
    assert!(
        (got - want).abs() <= rel * scale,
        "{what}: got {got:e}, want {want:e} (relative error {:e} > {rel:e})",
        (got - want).abs() / scale
    );
}
