"""The numpy/scipy peer of Tidepool's robot study: the numerical parts.

Everything here follows ../../docs/guide/methods.md (the reproduced study's facts and
"Choices where the paper leaves room"); `study.py` drives it. Import this module only
after the BLAS thread count is set (study.py does that).

Grid: 41 x 21 cells, 10 m spacing; cell index = 41 * row + col, row 0 at the south edge.
GP models work in metres, V4 in lon/lat degrees (as MATLAB ran it).
"""

import csv
import json
import math
import os

import numpy as np
from scipy.linalg import cho_factor, cho_solve, lu_factor, lu_solve, solve_triangular
from scipy.linalg.lapack import dgecon, dpotri
from scipy.optimize import minimize

COLS, ROWS, SPACING = 41, 21, 10.0
N_CELLS = COLS * ROWS
TOP_LEFT = (0, ROWS - 1)  # (col, row): min x, max y
BUDGET, MAX_WAYPOINTS = 190, 40
CHECKPOINTS = (20, 40, 60, 80, 100, 120, 140, 160, 180, 190)
LN_2PI = math.log(2.0 * math.pi)

# The paper's two GPs in metres (docs/guide/methods.md, "Planner GP", "Evaluation GP"). With sf2 profiled
# out only ell and the ratio r = sn2 / sf2 of the start matter.
PLANNER_START = dict(ell=55.0, sf2=math.e, sn2=math.exp(2.0) + math.exp(-2.0))
EVAL_START = dict(ell=55.0, sf2=math.exp(3.0), sn2=math.exp(-2.0))
NOISE_FLOOR = 1e-6  # sn2 / sf2 = NOISE_FLOOR + e^u
MAX_EVALS = 500  # GPML minimize(-500)
GTOL = 3e-5  # on the gradient of -LML / n in (ln ell, u), as the Rust fit
FTOL = 1e-10  # relative change of -LML / n (scipy's rule)
ACCEPT_GNORM = 1e-4  # a stop for another reason still counts as converged below this
RESUMES = 2  # fresh L-BFGS runs from the best point after an early stop (as the Rust fit)
MAX_LOG_MOVE = 30.0  # |ln ell - ln ell0| and |u| / 2 beyond this: the step is refused
LBFGS_MEMORY = 7
ALPHA = 0.25  # entropy + mean weight

# Metres of every cell, in file order.
_IDX = np.arange(N_CELLS)
CELL_XY_M = np.column_stack([(_IDX % COLS) * SPACING, (_IDX // COLS) * SPACING]).astype(float)
# Squared east and north distances between columns and between rows, metres^2: on the grid
# the SE correlation factors as exp(-dx^2 / 2 ell^2) exp(-dy^2 / 2 ell^2), so the 861 x n
# cross-correlations are one broadcast product of two small tables (no 861 x n exp).
_DC2 = ((np.arange(COLS)[:, None] - np.arange(COLS)) * SPACING) ** 2
_DR2 = ((np.arange(ROWS)[:, None] - np.arange(ROWS)) * SPACING) ** 2


# ----------------------------------------------------------------------------- files

def read_field(path):
    """A field CSV (3 header lines, then Longitude,Latitude,Value in file order)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))[3:]
    a = np.array([[float(v) for v in r[:3]] for r in rows if r])
    if a.shape != (N_CELLS, 3):
        raise ValueError(f"{path}: expected {N_CELLS} rows of 3 numbers, got {a.shape}")
    return a[:, :2].copy(), a[:, 2].copy()


def read_scenarios(folder):
    """[(id, family, lonlat (861x2), values (861,))] from a `tidepool scenarios` folder."""
    man = os.path.join(folder, "manifest.json")
    out = []
    if os.path.exists(man):
        with open(man) as f:
            entries = json.load(f)["scenarios"]
        for e in entries:
            lonlat, v = read_field(os.path.join(folder, e["file"]))
            out.append((int(e["id"]), "GP" if e["family"] == "gp" else "GMM", lonlat, v))
    else:  # no manifest: scenario_NN.csv, 1-6 GP draws, 7-12 mixtures (the paper's set)
        for k in range(1, 13):
            lonlat, v = read_field(os.path.join(folder, f"scenario_{k:02d}.csv"))
            out.append((k, "GP" if k <= 6 else "GMM", lonlat, v))
    if not out:
        raise ValueError(f"{folder}: no scenarios")
    return out


# ----------------------------------------------------------------------------- path rule

def _round_div(n, d):
    """n / d rounded to the nearest integer, halves away from zero (d > 0)."""
    return (2 * n + d) // (2 * d) if n >= 0 else -((-2 * n + d) // (2 * d))


def segment(frm, to):
    """Cells (col, row) from `frm` to `to`, both ends included: one step at a time along the
    axis with the larger change, the other coordinate on the line rounded half away from 0."""
    c0, r0 = frm
    dc, dr = to[0] - c0, to[1] - r0
    steps = max(abs(dc), abs(dr))
    if steps == 0:
        return [frm]
    sc = (dc > 0) - (dc < 0)
    sr = (dr > 0) - (dr < 0)
    if abs(dc) >= abs(dr):
        return [(c0 + t * sc, r0 + _round_div(t * dr, steps)) for t in range(steps + 1)]
    return [(c0 + _round_div(t * dc, steps), r0 + t * sr) for t in range(steps + 1)]


class Mission:
    """A budgeted run: start top-left, reveal segments' unseen cells until the budget."""

    def __init__(self, values, budget=BUDGET, max_waypoints=MAX_WAYPOINTS, start=TOP_LEFT):
        self.values = values
        self.budget = budget
        self.max_waypoints = max_waypoints
        self.position = start
        self.revealed = np.zeros(N_CELLS, dtype=bool)
        self.cells = []  # flat indices in collection order
        self.waypoints = []

    def done(self):
        return len(self.cells) >= self.budget or len(self.waypoints) >= self.max_waypoints

    def tell(self, waypoint):
        """Travels to `waypoint` (col, row); returns the number of cells revealed."""
        new = 0
        for c, r in segment(self.position, waypoint):
            i = COLS * r + c
            if self.revealed[i]:
                continue
            if len(self.cells) == self.budget:
                break
            self.revealed[i] = True
            self.cells.append(i)
            new += 1
        self.position = waypoint
        self.waypoints.append(waypoint)
        return new


# ----------------------------------------------------------------------------- GP

def sq_dists(a, b):
    """Squared Euclidean distances between the rows of a (n x 2) and b (m x 2)."""
    dx = a[:, 0:1] - b[:, 0]
    dy = a[:, 1:2] - b[:, 1]
    return dx * dx + dy * dy


class FitFailed(Exception):
    pass


class _Refused(Exception):
    """Raised inside the objective; L-BFGS is stopped and resumed from its best point."""


class ProfileLML:
    """-LML / n of a zero-mean GP, K = sf2 (R + r I) with R the SE correlation, sf2 at its
    closed-form optimum y^T (R + r I)^-1 y / n, as a function of p = (ln ell, u) with
    r = floor + e^u; analytic gradient. Keeps the factorisation of the last evaluation."""

    def __init__(self, x, y, ln_ell0, floor=NOISE_FLOOR, budget=MAX_EVALS):
        self.y = np.ascontiguousarray(y, dtype=float)
        self.n = len(y)
        # Squared distances, strict lower triangle (zeros above), Fortran order for LAPACK.
        self.d2_low = np.asfortranarray(np.tril(sq_dists(x, x)))
        self.floor = floor
        self.ln_ell0 = ln_ell0
        self.budget = budget
        self.evals = 0
        self.best = None  # (f, p, g)
        self.last = None  # dict of the last successful evaluation

    def __call__(self, p):
        p = np.array(p, dtype=float)
        if self.last is not None and np.array_equal(self.last["p"], p):
            return self.last["f"], self.last["g"].copy()
        if not np.all(np.isfinite(p)) or abs(p[0] - self.ln_ell0) > MAX_LOG_MOVE \
                or abs(p[1]) > 2.0 * MAX_LOG_MOVE:
            raise _Refused(f"step left the sane range: {p}")
        if self.evals >= self.budget:
            raise _Refused("evaluation budget exhausted")
        self.evals += 1
        n = self.n
        ell = math.exp(p[0])
        eu = math.exp(p[1])
        r = self.floor + eu
        # Only lower triangles are used: d2_low is zero above the diagonal, so there A holds
        # exp(0) = 1 (never read by the lower Cholesky) and B = A o d2_low holds 0.
        A = np.exp(self.d2_low * (-0.5 / (ell * ell)))
        A.flat[:: n + 1] += r  # R + r I
        B = A * self.d2_low  # strict lower triangle of R o D; dR / d ln ell = (R o D) / ell^2
        try:
            c = cho_factor(A, lower=True, overwrite_a=True, check_finite=False)
        except np.linalg.LinAlgError as e:
            raise _Refused(f"Cholesky failed: {e}") from None
        L = c[0]
        a = cho_solve(c, self.y, check_finite=False)
        q = float(self.y @ a)
        if not (q > 0.0 and math.isfinite(q)):
            raise _Refused(f"y^T K^-1 y = {q}")
        sf2 = q / n
        logdet = 2.0 * float(np.sum(np.log(np.diagonal(L))))
        # (R + r I)^-1 from the factor, in the lower triangle (above it: A's leftover ones).
        inv, info = dpotri(L, lower=1, overwrite_c=0)
        if info != 0:
            raise _Refused(f"dpotri info {info}")
        inv_diag = np.diagonal(inv).copy()
        # tr((R + r I)^-1 (R o D)) and a^T (R o D) a, from the strict lower triangles.
        tb = 2.0 * float(np.einsum("ij,ij->", inv, B))
        aba = 2.0 * float(a @ (B @ a))
        t0 = float(np.sum(inv_diag))
        a2 = float(a @ a)
        lml = -0.5 * n - 0.5 * (n * math.log(sf2) + logdet) - 0.5 * n * LN_2PI
        l2 = ell * ell
        g_ell = 0.5 * (aba / (sf2 * l2) - tb / l2)
        g_lnr = 0.5 * r * (a2 / sf2 - t0)
        f = -lml / n
        g = np.array([-g_ell / n, -g_lnr * (eu / r) / n])
        if not (math.isfinite(f) and np.all(np.isfinite(g))):
            raise _Refused("non-finite likelihood")
        self.last = dict(p=p, f=f, g=g, L=L, a=a, sf2=sf2, r=r, ell=ell, lml=lml,
                         inv_diag=inv_diag)
        if self.best is None or f < self.best["f"]:
            self.best = self.last
        return f, g.copy()


class Gp:
    """A fitted GP: hyperparameters, factor and weights for prediction on the grid."""

    def __init__(self, x, y, st, evaluations, converged, notes, resumes=0):
        self.x, self.y = x, y
        self.resumes = resumes
        self.ell, self.sf2, self.r = st["ell"], st["sf2"], st["r"]
        self.sn2 = self.r * self.sf2
        self.L, self.a, self.inv_diag = st["L"], st["a"], st["inv_diag"]
        self.lml = st["lml"]
        self.evaluations = evaluations
        self.converged = converged
        self.notes = notes

    def _cross(self, xq):
        """R(xq, x), m x n; from the lattice tables when both are the grid's cells."""
        c = -0.5 / (self.ell * self.ell)
        if xq is CELL_XY_M:
            cols = np.rint(self.x[:, 0] / SPACING).astype(np.intp)
            rows = np.rint(self.x[:, 1] / SPACING).astype(np.intp)
            if (np.array_equal(cols * SPACING, self.x[:, 0])
                    and np.array_equal(rows * SPACING, self.x[:, 1])
                    and cols.min() >= 0 and cols.max() < COLS
                    and rows.min() >= 0 and rows.max() < ROWS):
                ex = np.exp(_DC2[:, cols] * c)  # 41 x n
                ey = np.exp(_DR2[:, rows] * c)  # 21 x n
                return (ey[:, None, :] * ex[None, :, :]).reshape(N_CELLS, len(cols))
        return np.exp(sq_dists(xq, self.x) * c)

    def predict_mean(self, xq):
        return self._cross(xq) @ self.a

    def predict(self, xq, twins=None):
        """Mean and latent variance at xq (scikit-learn's semantics: noise only on the
        training diagonal). `twins[j]` = training index at query j or -1: there the mean is
        y_i - r a_i and the variance sf2 r (1 - r [(R + r I)^-1]_ii), without a solve."""
        Rs = self._cross(xq)
        mean = Rs @ self.a
        V = solve_triangular(self.L, Rs.T, lower=True, check_finite=False)
        var = self.sf2 * (1.0 - np.einsum("ij,ij->j", V, V))
        if twins is not None:
            j = np.nonzero(twins >= 0)[0]
            i = twins[j]
            mean[j] = self.y[i] - self.r * self.a[i]
            var[j] = self.sf2 * self.r * (1.0 - self.r * self.inv_diag[i])
        np.maximum(var, 0.0, out=var)
        return mean, var


def fit_gp(x, y, start, floor=NOISE_FLOOR, max_evals=MAX_EVALS):
    """Maximum profile likelihood from `start` by scipy's L-BFGS-B (no bounds) on
    (ln ell, u), resumed from the best point (at most RESUMES times) when it stops early
    away from a stationary point. Raises FitFailed when no evaluation succeeds."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    r0 = start["sn2"] / start["sf2"]
    notes = []
    if r0 > 2.0 * floor:
        u0 = math.log(r0 - floor)
    else:
        u0 = math.log(floor)
        notes.append("initial noise ratio at or below the floor")
    p0 = np.array([math.log(start["ell"]), u0])
    obj = ProfileLML(x, y, p0[0], floor, max_evals)
    if not np.any(y != 0.0):
        # Hyperparameters stay at the start (as the Rust fit): factor there once.
        obj.budget += 1
        obj(p0)
        st = dict(obj.last, sf2=start["sf2"])
        return Gp(x, y, st, 0, True, ["all targets are zero"])
    frm = p0
    converged = False
    resumes = 0
    for attempt in range(RESUMES + 1):
        reason = "converged"
        try:
            res = minimize(obj, frm, jac=True, method="L-BFGS-B",
                           options=dict(maxcor=LBFGS_MEMORY, gtol=GTOL, ftol=FTOL,
                                        maxfun=max(1, obj.budget - obj.evals), maxiter=max_evals,
                                        maxls=20))
            if not res.success:
                reason = str(res.message)
        except _Refused as e:
            reason = str(e)
        if obj.best is None:
            raise FitFailed(f"no successful evaluation ({reason})")
        gnorm = float(np.hypot(*obj.best["g"]))
        if reason == "converged" or gnorm <= ACCEPT_GNORM:
            converged = True
            if reason != "converged":
                notes.append(f"stopped ({reason}); accepted, gradient norm {gnorm:.2e}")
            break
        if obj.evals >= obj.budget or attempt == RESUMES:
            notes.append(f"not converged ({reason}); gradient norm {gnorm:.2e}")
            break
        notes.append(f"stopped ({reason}), gradient norm {gnorm:.2e}; resumed from its best point")
        frm = obj.best["p"]
        resumes += 1
    # Every evaluation has arrays of its own, so the best point's factor is still there
    # (the Rust workspace refactors when the best point was not the last one).
    best = obj.best
    return Gp(x, y, best, obj.evals, converged, notes, resumes)


# ----------------------------------------------------------------------------- planners

def entropy(var):
    return 0.5 * np.log(2.0 * math.pi * math.e * np.maximum(var, np.finfo(float).tiny))


def _scale(v):
    """Sign-safe normaliser: max(v) when positive, else max|v| (docs/guide/methods.md, "Entropy + mean")."""
    m = float(np.max(v))
    return m if m > 0.0 else float(np.max(np.abs(v)))


def acquisition(kind, mean, var):
    h = entropy(var)
    if kind == "entropy":
        return h
    hs, ms = _scale(h), _scale(mean)
    s = h / hs if hs != 0.0 else h.copy()
    if ms != 0.0:
        s += ALPHA * mean / ms
    return s


def random_cell(here, rng):
    """A uniformly random cell other than `here` (flat index)."""
    i = int(rng.integers(0, N_CELLS - 1))
    return i + 1 if i >= here else i


def run_mission(values, planner, rng, stats):
    """One mission of `planner` ('entropy', 'entropy_mean', 'random') on the field `values`.
    Every random choice comes from `rng`; fits are counted in `stats`."""
    m = Mission(values)
    while not m.done():
        here = COLS * m.position[1] + m.position[0]
        if planner == "random" or not m.cells:
            nxt = random_cell(here, rng)
        else:
            idx = np.array(m.cells)
            x = CELL_XY_M[idx]
            y = values[idx]
            try:
                gp = fit_gp(x, y, PLANNER_START)
            except FitFailed:
                stats["planner_fit_failures"] += 1
                nxt = random_cell(here, rng)
            else:
                stats["planner_fits"] += 1
                stats["planner_evals"] += gp.evaluations
                stats["planner_not_converged"] += not gp.converged
                stats["planner_resumes"] += gp.resumes
                twins = np.full(N_CELLS, -1)
                twins[idx] = np.arange(len(idx))
                mean, var = gp.predict(CELL_XY_M, twins)
                s = acquisition(planner, mean, var)
                s[here] = -np.inf  # any cell but the current one; first on ties
                nxt = int(np.argmax(s))
        m.tell((nxt % COLS, nxt // COLS))
    return m


# ----------------------------------------------------------------------------- V4

def _merge_duplicates(pts, v):
    """Coincident points become one carrying the mean of their values (MATLAB's rule; on
    the grid its tolerance ulp(range/2)^(1/3) only merges identical cells)."""
    u, first, inv, counts = np.unique(pts, axis=0, return_index=True, return_inverse=True,
                                      return_counts=True)
    if len(u) == len(pts):
        return pts, v
    order = np.argsort(first)  # order of first occurrence
    means = np.bincount(inv.ravel(), weights=v, minlength=len(u)) / counts
    return pts[first[order]], means[order]


def _green(d2):
    """r^2 (ln r - 1) from the squared distance, 0 at 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        g = d2 * (0.5 * np.log(d2) - 1.0)
    g[d2 == 0.0] = 0.0
    return g


def v4(pts, v, query):
    """MATLAB griddata(..., 'v4'): weights by LU through the samples, no polynomial term."""
    pts, v = _merge_duplicates(pts, v)
    if len(pts) < 2:
        raise ValueError("V4 needs at least 2 distinct points")
    G = _green(sq_dists(pts, pts))
    anorm = float(np.max(np.sum(np.abs(G), axis=0)))
    lu, piv = lu_factor(G, overwrite_a=True, check_finite=False)
    rcond, info = dgecon(lu, anorm, norm="1")
    if not rcond >= np.finfo(float).eps:
        raise ValueError(f"V4 matrix singular to working precision (rcond {rcond:.2e})")
    w = lu_solve((lu, piv), v, check_finite=False)
    return _green(sq_dists(query, pts)) @ w


# ----------------------------------------------------------------------------- scoring

def rmse(est, truth):
    return float(np.sqrt(np.mean((est - truth) ** 2)))


def paper_unit(est, truth):
    return float(np.sqrt(np.sum((est - truth) ** 2)) / len(truth))


def checkpoints_for(n):
    cps = [c for c in CHECKPOINTS if c <= n]
    if n > 0 and (not cps or cps[-1] != n) and n < CHECKPOINTS[-1]:
        cps.append(n)
    return cps


def score_run(cells, lonlat, values, stats):
    """V4 (degrees) on all samples; the evaluation GP (metres) on the first k samples for
    every checkpoint k (the last, all samples, is the final GP score)."""
    cells = np.asarray(cells)
    y = values[cells]
    est = v4(lonlat[cells], y, lonlat)
    out = dict(v4_deg=rmse(est, values), v4_deg_paper=paper_unit(est, values), over_time=[])
    for k in checkpoints_for(len(cells)):
        gp = fit_gp(CELL_XY_M[cells[:k]], y[:k], EVAL_START)
        stats["eval_fits"] += 1
        stats["eval_evals"] += gp.evaluations
        stats["eval_not_converged"] += not gp.converged
        stats["eval_resumes"] += gp.resumes
        mu = gp.predict_mean(CELL_XY_M)
        out["over_time"].append((k, rmse(mu, values)))
        if k == len(cells):
            out["gp"] = rmse(mu, values)
            out["gp_paper"] = paper_unit(mu, values)
            out["gp_hyper"] = dict(ell=gp.ell, sf2=gp.sf2, sn2=gp.sn2, lml=gp.lml,
                                   evaluations=gp.evaluations)
    return out


def new_stats():
    return dict(planner_fits=0, planner_evals=0, planner_not_converged=0, planner_resumes=0,
                planner_fit_failures=0, eval_fits=0, eval_evals=0, eval_not_converged=0,
                eval_resumes=0)
