"""The built-in `entropy` planner, written again in Python with scikit-learn's GP and run
through the package, chooses the built-in's waypoints on the paper's fields wherever the
two fits agree.

`SklearnEntropy` is the built-in's rule (crates/tidepool-core/src/planner/entropy.rs) with
scikit-learn in place of the Rust GP: before every waypoint it fits
ConstantKernel(sf2) * RBF(ell) + WhiteKernel(sn2) (alpha=0, normalize_y=False) by maximum
likelihood from the planner GP's start, predicts the latent standard deviation on every
cell and goes to the cell of the highest entropy 0.5 ln(2 pi e var) among the cells the
built-in allows (Candidates::All: any cell the vehicle can visit but its position). The
first decision has no data; the built-in draws it at random, so the test hands it over.

The test replays each built-in run in lockstep: for every step k it rebuilds the mission
with `tidepool.Mission` and the built-in's first k waypoints, asks `SklearnEntropy` and
compares with the built-in's waypoint k. The two optimisers differ (the built-in: Newton on
the likelihood profiled over sf2; scikit-learn: L-BFGS-B over all three log
hyperparameters), and from the same start they do not always reach the same optimum, so
the waypoints are required to agree where the fitted hyperparameters agree, and the fits
are required to agree on most steps.

Ties. The built-in takes the first cell in flat order (cols * row + col) among equal best
scores. Cells far from every sample have a variance of sf2 up to the last bits, so the best
score is often shared by many cells, and which of them has the largest variance is decided
by rounding, which differs between the two GPs. Scores within one unit in the last place of
the best are therefore taken as tied, and the first such cell is chosen. Measured over the
54 steps whose fits agree (seed 1, all twelve fields): treating exact equality only as a tie
gives the built-in's cell at all 54 with single-threaded BLAS but at 53 with threaded BLAS
(one step, scenario 7 step 3, where scikit-learn's best is one ulp above the built-in's
cell); a window of 1, 2 or 3 ulps gives all 54 with either; 4 ulps or more merges cells the
built-in tells apart (53 of 54, and 50 at 64 ulps).
"""

import math
import time
import warnings

import numpy as np
import pytest
from scipy.linalg import solve_triangular
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from threadpoolctl import threadpool_limits

import tidepool

# The built-in GP works in grid units, 10 per cell (Grid::xy_grid): metres on the paper's
# 10 m grid.
GRID_UNITS_PER_CELL = 10.0

# The planner GP's start (GpConfig::planner): ell 55, sf2 = e^1, sn2 = e^2 + e^-2.
ELL0, SF2_0, SN2_0 = 55.0, math.exp(1.0), math.exp(2.0) + math.exp(-2.0)

# The built-in's bounds (gp/optimize.rs). ln ell may move at most 30 from its start
# (MAX_LOG_MOVE): a box scikit-learn takes as it is.
ELL_BOUNDS = (ELL0 * math.exp(-30.0), ELL0 * math.exp(30.0))
# sf2 has no bound there (it is profiled out in closed form), and the noise is bounded only
# as a ratio, sn2 / sf2 >= 1e-6 (the noise floor), which is no box. scikit-learn needs a
# box: one wide enough never to bind on these fields, whose variances are 1 to 100.
SF2_BOUNDS = (1e-10, 1e10)
SN2_BOUNDS = (1e-10, 1e10)
NOISE_FLOOR = 1e-6

# Fits agree when ell, sf2 and sn2 each agree to this relative tolerance. At one optimum
# the two optimisers stop on different tests (the built-in: a gradient norm of -LML/n below
# 3e-5; L-BFGS-B: its own gradient and decrease tests), a few 1e-4 apart at most (measured:
# 3.1e-4 over the agreeing steps); steps that reach different optima differ by 35% or more
# (measured minimum). 1e-3 lies between, 3x above the worst same-optimum difference.
AGREE_RTOL = 1e-3

# Measured (seed 1, full paper budget 190 and 40 waypoints, 85 steps with data): the fits
# agree on 54 of 85 steps (63.5%): 21 of 45 on the GP fields (47%), 33 of 40 on the mixture
# fields (82.5%). The floors below are a little under those.
AGREE_FLOOR = 0.55
AGREE_FLOOR_GP = 0.40
AGREE_FLOOR_MIXTURE = 0.75


def grid_xy(cols, rows):
    """Every cell's coordinates in grid units in flat order (cols * row + col), (rows*cols, 2)."""
    col, row = np.meshgrid(np.arange(cols), np.arange(rows))
    return np.column_stack([col.ravel(), row.ravel()]).astype(float) * GRID_UNITS_PER_CELL


def entropy(var):
    """0.5 ln(2 pi e var) per cell, the variance floored at the smallest positive double
    (as entropy.rs does, so that a zero variance scores finite and low)."""
    return 0.5 * np.log(2.0 * math.pi * math.e * np.maximum(var, np.finfo(float).tiny))


def first_best(scores, allowed):
    """Flat index of the best allowed score: the first in flat order among ties (the
    built-in's argmax_where), scores within one ulp of the best counting as tied (see the
    module doc); NaN is never chosen. None when no allowed cell has a number."""
    s = np.where(allowed & ~np.isnan(scores), scores, -np.inf)
    best = s.max()
    if best == -np.inf:
        return None
    return int(np.flatnonzero(s >= best - np.spacing(abs(best)))[0])


def fit_planner_gp(x, y):
    """scikit-learn's maximum-likelihood GP from the planner GP's start, within the
    built-in's bounds (fmin_l_bfgs_b, one start)."""
    kernel = ConstantKernel(SF2_0, SF2_BOUNDS) * RBF(ELL0, ELL_BOUNDS) + WhiteKernel(SN2_0, SN2_BOUNDS)
    gpr = GaussianProcessRegressor(kernel=kernel, alpha=0.0, normalize_y=False, n_restarts_optimizer=0)
    with warnings.catch_warnings():
        # A fit that stops early is kept as it is; the comparison of the fits shows it.
        warnings.simplefilter("ignore", ConvergenceWarning)
        gpr.fit(x, y)
    return gpr


def latent_var(gpr, xq):
    """The latent posterior variance at xq (the signal kernel's, without the white noise),
    clipped at zero as the built-in does."""
    k1 = gpr.kernel_.k1
    v = solve_triangular(gpr.L_, k1(xq, gpr.X_train_).T, lower=True, check_finite=False)
    return np.maximum(k1.diag(xq) - np.einsum("ij,ij->j", v, v), 0.0)


class SklearnEntropy:
    """The built-in `entropy` planner with scikit-learn's GP.

    ``first`` is the first waypoint, taken when there are no samples yet (the built-in's
    is random). After each decision ``last_fit`` holds the fitted ell, sf2, sn2 and LML
    (None for the first).
    """

    name = "sklearn_entropy"
    version = "1"

    def __init__(self, first=None):
        self.first = None if first is None else (int(first[0]), int(first[1]))
        self.last_fit = None

    def choose(self, view):
        """The allowed cell of the highest latent entropy under the refitted GP."""
        if len(view.sample_values) == 0:
            if self.first is None:
                raise ValueError("no samples yet: give the first waypoint as first=(col, row)")
            self.last_fit = None
            return self.first
        x = view.sample_cells.astype(float) * GRID_UNITS_PER_CELL
        gpr = fit_planner_gp(x, np.asarray(view.sample_values, dtype=float))
        sf2, ell, sn2 = np.exp(gpr.kernel_.theta)
        self.last_fit = dict(ell=ell, sf2=sf2, sn2=sn2, lml=gpr.log_marginal_likelihood_value_)
        cols, rows = view.cols, view.rows
        scores = entropy(latent_var(gpr, grid_xy(cols, rows)))
        here = view.position[1] * cols + view.position[0]
        allowed = np.array([i != here and view.can_visit(i % cols, i // cols) for i in range(cols * rows)])
        best = first_best(scores, allowed)
        if best is None:
            # The built-in goes to a random cell here (StepNote::NanPredictions).
            raise RuntimeError("no allowed cell has a finite entropy")
        return (best % cols, best // cols)


def relative_gap(ours, theirs):
    """The largest relative difference of ell, sf2 and sn2."""
    return max(abs(ours[k] - theirs[k]) / abs(theirs[k]) for k in ("ell", "sf2", "sn2"))


@pytest.fixture(scope="module")
def one_blas_thread():
    """BLAS on one thread: on a shared 2-core machine threaded BLAS made each fit about 45
    times slower (measured 2.2 s against 0.05 s for one fit of 155 samples)."""
    with threadpool_limits(1):
        yield


@pytest.fixture(scope="module")
def lockstep(scenarios, one_blas_thread):
    """Every step with data of the built-in entropy runs (seed 1, the paper's rules) on all
    twelve fields, with scikit-learn's decision and fit made on the same mission state."""
    t0 = time.perf_counter()
    out = []
    for sc in scenarios:
        run = tidepool.simulate("entropy", sc, seed=1)
        wps = [tuple(w) for w in run.waypoints.tolist()]
        assert run.steps[0]["fit"] is None, "the first waypoint has no data behind it"
        planner = SklearnEntropy(first=wps[0])
        for k, step in enumerate(run.steps):
            mission = tidepool.Mission(sc.field, budget=run.rules["budget"], max_waypoints=run.rules["max_waypoints"])
            for w in wps[:k]:
                mission.tell(w)
            view = mission.view()
            ours = planner.choose(view)
            if k == 0:
                assert ours == wps[0]
                continue
            # A built-in fallback (a failed fit, NaN scores) is a random cell, no choice of
            # the rule's; none happen on these fields, and none may pass unseen.
            assert step["note"] is None, (sc.id, k, step["note"])
            fit = step["fit"]
            gap = relative_gap(planner.last_fit, fit["hyper"])
            out.append(
                dict(
                    scenario=sc.id,
                    family=sc.family,
                    step=k,
                    builtin=wps[k],
                    ours=ours,
                    builtin_fit=fit,
                    our_fit=dict(planner.last_fit),
                    gap=gap,
                    agree=gap <= AGREE_RTOL,
                )
            )
    print(f"lockstep replay: {len(out)} steps in {time.perf_counter() - t0:.1f} s")
    return out


def test_lockstep_covers_gp_and_mixture_fields(lockstep):
    assert {s["family"] for s in lockstep} == {"gp", "mixture"}
    assert len({s["scenario"] for s in lockstep}) == 12


def test_where_the_fits_agree_sklearn_entropy_chooses_the_builtins_waypoint(lockstep):
    agreeing = [s for s in lockstep if s["agree"]]
    assert agreeing
    wrong = [(s["scenario"], s["step"], s["ours"], s["builtin"]) for s in agreeing if s["ours"] != s["builtin"]]
    assert wrong == [], f"{len(wrong)} of {len(agreeing)} agreeing steps chose another cell: {wrong}"


def test_the_fits_agree_on_most_steps_and_on_each_family(lockstep):
    def fraction(steps):
        return sum(s["agree"] for s in steps) / len(steps)

    gp = [s for s in lockstep if s["family"] == "gp"]
    mixture = [s for s in lockstep if s["family"] == "mixture"]
    summary = f"all {fraction(lockstep):.3f}, gp {fraction(gp):.3f}, mixture {fraction(mixture):.3f}"
    print("fits agree:", summary)
    assert fraction(lockstep) >= AGREE_FLOOR, summary
    assert fraction(gp) >= AGREE_FLOOR_GP, summary
    assert fraction(mixture) >= AGREE_FLOOR_MIXTURE, summary


def test_agreeing_fits_have_the_same_likelihood_and_are_off_the_bounds(lockstep):
    for s in (s for s in lockstep if s["agree"]):
        ours, theirs = s["our_fit"], s["builtin_fit"]
        assert ours["lml"] == pytest.approx(theirs["lml"], rel=1e-6), (s["scenario"], s["step"])
        # Neither fit sits where the built-in's floor or scikit-learn's box would set it.
        assert ours["sn2"] / ours["sf2"] > 10 * NOISE_FLOOR
        assert SN2_BOUNDS[0] < ours["sn2"] < SN2_BOUNDS[1] and SF2_BOUNDS[0] < ours["sf2"] < SF2_BOUNDS[1]
        assert ELL_BOUNDS[0] < ours["ell"] < ELL_BOUNDS[1]


def test_where_the_fits_differ_the_builtins_fit_is_at_least_as_likely(lockstep):
    # From the same start scikit-learn's L-BFGS-B stops at a lower optimum, or at the start,
    # (on the GP fields mostly at a long length scale with much noise), or on a flat ridge
    # (a length scale far beyond the grid, where the LML barely changes with ell).
    for s in (s for s in lockstep if not s["agree"]):
        ours, theirs = s["our_fit"]["lml"], s["builtin_fit"]["lml"]
        assert theirs >= ours - 1e-6 * abs(ours), (s["scenario"], s["step"], ours, theirs)


def test_sklearn_entropy_run_through_simulate_is_the_builtin_run_where_every_fit_agrees(
    scenarios, lockstep, one_blas_thread
):
    whole = sorted(
        {s["scenario"] for s in lockstep} - {s["scenario"] for s in lockstep if not s["agree"]}
    )
    assert whole, "no field whose fits all agree"
    for sid in whole:
        sc = scenarios[sid - 1]
        builtin = tidepool.simulate("entropy", sc, seed=1)
        first = tuple(builtin.waypoints[0].tolist())
        ours = tidepool.simulate(SklearnEntropy, sc, seed=1, options={"first": first})
        assert ours.who.startswith("py:test_sklearn_entropy:SklearnEntropy"), ours.who
        assert ours.waypoints.tolist() == builtin.waypoints.tolist(), sid
        assert ours.sample_cells.tolist() == builtin.sample_cells.tolist(), sid


def test_first_best_takes_the_first_of_ties_never_nan_and_only_allowed_cells():
    tiny = np.spacing(2.5)
    allowed = np.ones(5, dtype=bool)
    assert first_best(np.array([1.0, 2.5, 2.5, 0.0, 2.5]), allowed) == 1
    # One ulp below the best is rounding: still a tie, the first cell wins.
    assert first_best(np.array([1.0, 2.5 - tiny, 2.5, 0.0, 0.0]), allowed) == 1
    assert first_best(np.array([1.0, 2.5 - 2 * tiny, 2.5, 0.0, 0.0]), allowed) == 2
    assert first_best(np.array([np.nan, 1.0, 3.0, np.nan, 0.0]), allowed) == 2
    assert first_best(np.array([5.0, 1.0, 3.0, 0.0, 0.0]), np.array([False, True, True, True, True])) == 2
    assert first_best(np.array([np.nan, np.nan]), np.ones(2, dtype=bool)) is None
    # Negative entropies (variances below 1/(2 pi e)) keep the rule.
    assert first_best(np.array([-3.0, -1.0 - np.spacing(1.0), -1.0]), np.ones(3, dtype=bool)) == 1
