#!/usr/bin/env python3
"""Golden data for the Tidepool statistics (crates/tidepool-eval/src/stats/).

References, all from scipy/numpy (the numbers in the committed golden file were produced
with scipy 1.17.1 and numpy 2.4.6, Python 3.11):

- quantiles: numpy.quantile(..., method="linear") (numpy's default, R type 7);
- average ranks: scipy.stats.rankdata(..., method="average");
- percentile_among: 100 - scipy.stats.percentileofscore(population, value, kind="mean")
  (share of the population strictly above the value, ties counting one half);
- Wilcoxon: scipy.stats.wilcoxon(x, y, zero_method="wilcox", correction=False,
  alternative="two-sided", method="auto"); the branch that "auto" takes (exact null
  distribution, exact permutation over all 2^n sign flips, or normal approximation) is
  recorded with each case so the Rust test can check it took the same one;
- Spearman: scipy.stats.spearmanr(x, y) (two-sided, Student t with n - 2 df).

The inputs are fixed (seeded generator, then printed exactly), so the output is identical
on every run. Run from the repository root:

    python3 scripts/golden_stats.py > crates/tidepool-eval/src/stats/golden.rs && cargo fmt

It prints a Rust source file of constants that the unit tests in stats/ compare against.
"""

import math

import numpy as np
import scipy
import scipy.stats as st

RNG = np.random.default_rng(20240611)


def lit(v):
    """An f64 literal that parses back to exactly `v` (Python's repr is shortest round-trip)."""
    v = float(v)
    if math.isnan(v):
        return "f64::NAN"
    if math.isinf(v):
        return "f64::INFINITY" if v > 0 else "f64::NEG_INFINITY"
    s = repr(v)
    if "e" in s:
        mant, exp = s.split("e")
        if "." not in mant:
            mant += ".0"
        s = f"{mant}e{exp}"
    elif "." not in s:
        s += ".0"
    return s


def arr(xs):
    return "&[" + ", ".join(lit(x) for x in xs) + "]"


def decimals(n, scale=1.0, shift=0.0, digits=3):
    """n values with 3 decimals: distinct with overwhelming probability (checked by callers)."""
    return [round(float(v), digits) for v in RNG.normal(shift, scale, n)]


def quarters(n, lo, hi):
    """n multiples of 1/4 in [lo, hi]: exact in binary, so ties are exact ties."""
    return [float(v) / 4 for v in RNG.integers(4 * lo, 4 * hi + 1, n)]


# ---------------------------------------------------------------- quantiles, ranks, percentile

PS = [0.0, 0.1, 0.25, 1.0 / 3.0, 0.5, 0.75, 0.9, 1.0]
QUANTILE_CASES = {
    "one_to_eight": [float(v) for v in range(1, 9)],
    "single": [2.5],
    "two": [-1.0, 3.0],
    "ties_n6": [1.0, 2.0, 2.0, 2.0, 5.0, 9.5],
    "negatives_n11": sorted(decimals(11, scale=3.0, shift=-1.0)),
    "n60": sorted(decimals(60, scale=10.0)),
}

RANK_CASES = {
    "ties": [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0, 5.0, 3.0, 5.0],
    "negative_zero": [0.0, -0.0, -1.5, 2.0, -1.5],
    "distinct": decimals(7),
}

PERCENTILE_CASES = [
    ("middle_with_tie", 3.0, [1.0, 2.0, 3.0, 4.0, 5.0]),
    ("best", 0.5, [1.0, 2.0, 3.0]),
    ("worst", 7.0, [1.0, 2.0, 3.0]),
    ("all_tied", 2.0, [2.0, 2.0, 2.0, 2.0]),
    ("many_ties", 1.25, quarters(25, 0, 3)),
]

# ---------------------------------------------------------------- Wilcoxon


def wilcoxon_branch(x, y):
    """The branch scipy 1.17's method='auto' takes (see scipy/stats/_wilcoxon.py)."""
    d = np.asarray(x) - np.asarray(y)
    nz = d[d != 0]
    ties = len(np.unique(np.abs(nz))) < len(nz)
    zeros = int(np.sum(d == 0))
    if len(d) > 50:
        return "Normal"
    if not (ties or zeros > 0):
        return "Exact"
    if len(d) <= 13:
        return "Permutation"
    return "Normal"


def distinct_abs_diffs(n, scale=1.0, shift=0.0):
    while True:
        x = decimals(n, scale, shift)
        y = decimals(n, scale)
        d = np.asarray(x) - np.asarray(y)
        if np.all(d != 0) and len(np.unique(np.abs(d))) == n:
            return x, y


def with_zeros(x, y, idx):
    y = list(y)
    for i in idx:
        y[i] = x[i]
    return x, y


WILCOXON_CASES = {}
WILCOXON_CASES["exact_n5_all_positive"] = ([3.0, 5.0, 7.0, 9.0, 11.0], [2.0, 3.0, 4.0, 5.0, 6.0])
WILCOXON_CASES["exact_n5"] = distinct_abs_diffs(5, shift=0.3)
WILCOXON_CASES["exact_n6"] = distinct_abs_diffs(6, shift=0.5)
WILCOXON_CASES["exact_n12"] = distinct_abs_diffs(12, shift=0.6)
WILCOXON_CASES["exact_n12_negative"] = distinct_abs_diffs(12, scale=2.0, shift=-3.0)
WILCOXON_CASES["exact_n30"] = distinct_abs_diffs(30, shift=0.2)
WILCOXON_CASES["exact_n50"] = distinct_abs_diffs(50, shift=0.4)
WILCOXON_CASES["normal_n51"] = distinct_abs_diffs(51, shift=0.3)
WILCOXON_CASES["permutation_n6_ties"] = (
    [1.0, 2.5, 3.0, 0.75, 4.0, 2.0],
    [0.5, 2.0, 3.5, 1.25, 2.0, 1.0],
)
WILCOXON_CASES["permutation_n12_zero_ties"] = with_zeros(
    quarters(12, -2, 3), quarters(12, -2, 2), [4]
)
WILCOXON_CASES["permutation_n13_zero"] = with_zeros(*distinct_abs_diffs(13, shift=0.5), [7])
WILCOXON_CASES["normal_n14_two_zeros"] = with_zeros(*distinct_abs_diffs(14, shift=0.5), [2, 9])
WILCOXON_CASES["normal_n20_ties"] = (quarters(20, -1, 4), quarters(20, -2, 3))
WILCOXON_CASES["normal_n60_ties_zeros"] = with_zeros(
    quarters(60, -4, 3), quarters(60, -5, 2), [0, 17, 33, 59]
)

# ---------------------------------------------------------------- Spearman


def correlated(n, r, digits=3):
    x = RNG.normal(0, 1, n)
    y = r * x + math.sqrt(1 - r * r) * RNG.normal(0, 1, n)
    return [round(float(v), digits) for v in x], [round(float(v), digits) for v in y]


SPEARMAN_CASES = {
    "n3": ([1.0, 2.0, 3.0], [1.0, 3.0, 2.0]),
    "n5": correlated(5, 0.5),
    "n6_ties_negative": ([-3.0, -1.0, -1.0, 0.5, 2.0, 2.0], [4.0, 2.5, 3.0, 3.0, -1.0, 0.0]),
    "n12_ties": (quarters(12, -2, 2), quarters(12, -2, 2)),
    "n40_strong": correlated(40, 0.8),
    "n60_ties": (quarters(60, -3, 3), quarters(60, -3, 3)),
}


def main():
    out = []
    p = out.append
    p("//! Golden values from scipy/numpy, generated by `scripts/golden_stats.py`")
    p(f"//! (scipy {scipy.__version__}, numpy {np.__version__}). Do not edit by hand: rerun the")
    p("//! script (its header says how).")
    p("")
    p("pub struct QuantileCase {")
    p("    pub name: &'static str,")
    p("    pub sorted: &'static [f64],")
    p("    pub ps: &'static [f64],")
    p("    /// numpy.quantile(sorted, ps, method=\"linear\").")
    p("    pub expected: &'static [f64],")
    p("}")
    p("")
    p("pub const QUANTILE: &[QuantileCase] = &[")
    for name, xs in QUANTILE_CASES.items():
        q = np.quantile(np.asarray(xs), PS, method="linear")
        p(f'    QuantileCase {{ name: "{name}", sorted: {arr(xs)}, ps: {arr(PS)}, expected: {arr(q)} }},')
    p("];")
    p("")
    p("pub struct RanksCase {")
    p("    pub name: &'static str,")
    p("    pub values: &'static [f64],")
    p("    /// scipy.stats.rankdata(values, method=\"average\").")
    p("    pub ranks: &'static [f64],")
    p("}")
    p("")
    p("pub const RANKS: &[RanksCase] = &[")
    for name, xs in RANK_CASES.items():
        r = st.rankdata(xs, method="average")
        p(f'    RanksCase {{ name: "{name}", values: {arr(xs)}, ranks: {arr(r)} }},')
    p("];")
    p("")
    p("pub struct PercentileCase {")
    p("    pub name: &'static str,")
    p("    pub value: f64,")
    p("    pub population: &'static [f64],")
    p("    /// 100 - scipy.stats.percentileofscore(population, value, kind=\"mean\").")
    p("    pub percent: f64,")
    p("}")
    p("")
    p("pub const PERCENTILE: &[PercentileCase] = &[")
    for name, v, pop in PERCENTILE_CASES:
        pc = 100.0 - st.percentileofscore(pop, v, kind="mean")
        p(f'    PercentileCase {{ name: "{name}", value: {lit(v)}, population: {arr(pop)}, percent: {lit(pc)} }},')
    p("];")
    p("")
    p("pub struct WilcoxonCase {")
    p("    pub name: &'static str,")
    p("    pub x: &'static [f64],")
    p("    pub y: &'static [f64],")
    p("    /// Branch of scipy's method=\"auto\": \"Exact\", \"Permutation\" or \"Normal\".")
    p("    pub branch: &'static str,")
    p("    /// scipy.stats.wilcoxon(x, y, zero_method=\"wilcox\", correction=False).statistic.")
    p("    pub statistic: f64,")
    p("    /// The same call's two-sided p-value.")
    p("    pub p_value: f64,")
    p("}")
    p("")
    p("pub const WILCOXON: &[WilcoxonCase] = &[")
    for name, (x, y) in WILCOXON_CASES.items():
        branch = wilcoxon_branch(x, y)
        assert name.split("_")[0] == branch.lower(), (name, branch)
        res = st.wilcoxon(x, y, zero_method="wilcox", correction=False,
                          alternative="two-sided", method="auto")
        p(f'    WilcoxonCase {{ name: "{name}", x: {arr(x)}, y: {arr(y)}, branch: "{branch}", '
          f"statistic: {lit(res.statistic)}, p_value: {lit(res.pvalue)} }},")
    p("];")
    p("")
    p("pub struct SpearmanCase {")
    p("    pub name: &'static str,")
    p("    pub x: &'static [f64],")
    p("    pub y: &'static [f64],")
    p("    /// scipy.stats.spearmanr(x, y).statistic.")
    p("    pub rho: f64,")
    p("    /// The same call's two-sided p-value.")
    p("    pub p_value: f64,")
    p("}")
    p("")
    p("pub const SPEARMAN: &[SpearmanCase] = &[")
    for name, (x, y) in SPEARMAN_CASES.items():
        res = st.spearmanr(x, y)
        p(f'    SpearmanCase {{ name: "{name}", x: {arr(x)}, y: {arr(y)}, '
          f"rho: {lit(res.statistic)}, p_value: {lit(res.pvalue)} }},")
    p("];")
    print("\n".join(out))


if __name__ == "__main__":
    main()
