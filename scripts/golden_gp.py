#!/usr/bin/env python3
"""Golden data for the Tidepool GP (crates/tidepool-core/src/gp/).

Reference: scikit-learn GaussianProcessRegressor with
kernel = ConstantKernel(sf2) * RBF(ell) + WhiteKernel(sn2), normalize_y=False, alpha=0
(Matern(ell, nu=1.5) or Matern(ell, nu=2.5) in place of RBF for the `_matern32` and
`_matern52` cases, which record "kernel" in their JSON). The `_warp_log` case is a GP on
ln(y + c) as scikit-learn composes it, TransformedTargetRegressor(regressor=GPR,
func=ln(y + c), inverse_func=exp(z) - c): its mean is that map of the GP's mean (the
median); std and LML are the inner GP's, on the warped targets.
(the white kernel carries all the noise). For each case we store, at fixed hyperparameters
(the paper's evaluation start and its planner start): the log marginal likelihood and its
gradient w.r.t. theta = (ln sf2, ln ell, ln sn2), and predictions on all 861 cells
(mean, latent std, std with noise). We also store sklearn's own maximum-likelihood fit
(fmin_l_bfgs_b, n_restarts_optimizer=0, default bounds 1e-5..1e5) from each start.

Seeded: `python3 scripts/golden_gp.py` rewrites crates/tidepool-core/tests/data/gp_*.json
identically.
"""

import json
import math
import os

import numpy as np
from scipy.linalg import solve_triangular
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.compose import TransformedTargetRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern, WhiteKernel

OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "tidepool-core", "tests", "data")
COLS, ROWS, SPACING = 41, 21, 10.0

# The paper's two starts, in metres (SPEC.md): evaluation GP and planner GP.
STARTS = {
    "evaluation": dict(ell=55.0, sf2=math.exp(2 * 1.5), sn2=math.exp(2 * -1.0)),
    "planner": dict(ell=55.0, sf2=math.exp(2 * 0.5), sn2=math.exp(2 * 1.0) + math.exp(2 * -1.0)),
}


def grid_xy():
    """All cell centres in metres, flat index = COLS * row + col."""
    return np.array([[c * SPACING, r * SPACING] for r in range(ROWS) for c in range(COLS)])


def smooth_field(xy, rng):
    """A smooth field: a few Gaussian bumps plus a gentle slope, roughly 0..20."""
    v = 0.01 * xy[:, 0] + 0.02 * xy[:, 1]
    for _ in range(4):
        cx, cy = rng.uniform(0, 400), rng.uniform(0, 200)
        s = rng.uniform(40, 90)
        a = rng.uniform(4, 12)
        v = v + a * np.exp(-((xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2) / (2 * s * s))
    return v


NU = {"matern32": 1.5, "matern52": 2.5}


def kernel_for(h, kernel="se"):
    shape = RBF(h["ell"]) if kernel == "se" else Matern(h["ell"], nu=NU[kernel])
    return ConstantKernel(h["sf2"]) * shape + WhiteKernel(h["sn2"])


def fixed_block(x, y, xq, h, kernel):
    """LML, gradient and predictions at fixed hyperparameters h (sklearn internals)."""
    gpr = GaussianProcessRegressor(kernel=kernel_for(h, kernel), optimizer=None, normalize_y=False, alpha=0.0)
    gpr.fit(x, y)
    theta = gpr.kernel_.theta
    lml, grad = gpr.log_marginal_likelihood(theta, eval_gradient=True)
    mean, std_noisy = gpr.predict(xq, return_std=True)
    # Latent variance: sklearn's own formula with the signal part of the kernel only.
    k1 = gpr.kernel_.k1
    v = solve_triangular(gpr.L_, k1(xq, x).T, lower=True, check_finite=False)
    var_latent = k1.diag(xq) - np.einsum("ij,ji->i", v.T, v)
    std_latent = np.sqrt(np.maximum(var_latent, 0.0))
    return dict(
        hyper=h,
        theta=list(theta),
        lml=float(lml),
        grad=list(map(float, grad)),
        mean=list(map(float, mean)),
        std=list(map(float, std_latent)),
        std_noisy=list(map(float, std_noisy)),
    )


def optimised_block(x, y, h, kernel):
    gpr = GaussianProcessRegressor(kernel=kernel_for(h, kernel), normalize_y=False, alpha=0.0,
                                   n_restarts_optimizer=0)
    gpr.fit(x, y)
    th = gpr.kernel_.theta
    return dict(
        start=h,
        theta=list(map(float, th)),
        hyper=dict(sf2=float(math.exp(th[0])), ell=float(math.exp(th[1])), sn2=float(math.exp(th[2]))),
        lml=float(gpr.log_marginal_likelihood_value_),
        at_bound=[bool(abs(t - math.log(1e-5)) < 1e-9 or abs(t - math.log(1e5)) < 1e-9) for t in th],
    )


def peaky_field(xy, rng):
    """A positive plume-like field: three narrow Gaussian blobs on a zero background."""
    v = np.zeros(len(xy))
    for _ in range(3):
        cx, cy = rng.uniform(50, 350), rng.uniform(30, 170)
        s = rng.uniform(15, 40)
        v = v + rng.uniform(5, 18) * np.exp(-((xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2) / (2 * s * s))
    return v


def make_warp_case(name, n, seed, offset):
    """The log-warped GP through scikit-learn's TransformedTargetRegressor."""
    rng = np.random.default_rng(seed)
    xy = grid_xy()
    field = peaky_field(xy, rng)
    idx = rng.choice(len(xy), size=n, replace=False)
    y = np.abs(field[idx] + 0.05 * rng.standard_normal(n))
    x = xy[idx]
    fwd = lambda v: np.log(v + offset)
    inv = lambda z: np.exp(z) - offset

    def ttr(h, optimizer):
        gpr = GaussianProcessRegressor(kernel=kernel_for(h), optimizer=optimizer, normalize_y=False,
                                       alpha=0.0, n_restarts_optimizer=0)
        t = TransformedTargetRegressor(regressor=gpr, func=fwd, inverse_func=inv, check_inverse=True)
        t.fit(x, y)
        return t

    fixed, optimised = {}, {}
    for k, h in STARTS.items():
        t = ttr(h, None)
        inner = t.regressor_
        blk = fixed_block(x, fwd(y), xy, h, "se")
        blk["mean"] = list(map(float, t.predict(xy)))
        assert np.allclose(blk["mean"], inv(inner.predict(xy)))
        fixed[k] = blk
        t = ttr(h, "fmin_l_bfgs_b")
        th = t.regressor_.kernel_.theta
        optimised[k] = dict(
            start=h,
            theta=list(map(float, th)),
            hyper=dict(sf2=float(math.exp(th[0])), ell=float(math.exp(th[1])), sn2=float(math.exp(th[2]))),
            lml=float(t.regressor_.log_marginal_likelihood_value_),
        )
    case = dict(name=name, n=n, seed=seed, warp=dict(kind="log", offset=offset), x=x.tolist(),
                y=y.tolist(), xq=xy.tolist(), fixed=fixed, optimised=optimised)
    path = os.path.join(OUT, f"gp_{name}.json")
    with open(path, "w") as f:
        json.dump(case, f, indent=None, separators=(",", ":"))
        f.write("\n")
    print(f"{path}: n={n} opt(eval)={optimised['evaluation']['lml']:.6f} {optimised['evaluation']['hyper']}")


def scale_h(h, s):
    return dict(ell=h["ell"] * s, sf2=h["sf2"], sn2=h["sn2"])


def make_case(name, n, seed, noise_sd, scale=1.0, kernel="se"):
    rng = np.random.default_rng(seed)
    xy = grid_xy()
    field = smooth_field(xy, rng)
    idx = rng.choice(len(xy), size=n, replace=False)
    y = field[idx] + noise_sd * rng.standard_normal(n)
    x = xy[idx] * scale
    xq = xy * scale
    case = dict(
        name=name,
        n=n,
        seed=seed,
        noise_sd=noise_sd,
        coord_scale=scale,
        **({} if kernel == "se" else dict(kernel=kernel)),
        x=x.tolist(),
        y=y.tolist(),
        xq=xq.tolist(),
        fixed={k: fixed_block(x, y, xq, scale_h(h, scale), kernel) for k, h in STARTS.items()},
        optimised={k: optimised_block(x, y, scale_h(h, scale), kernel) for k, h in STARTS.items()},
    )
    path = os.path.join(OUT, f"gp_{name}.json")
    with open(path, "w") as f:
        json.dump(case, f, indent=None, separators=(",", ":"))
        f.write("\n")
    o = case["optimised"]
    print(f"{path}: n={n} lml_eval={case['fixed']['evaluation']['lml']:.6f} "
          f"opt(eval)={o['evaluation']['lml']:.6f} {o['evaluation']['hyper']} "
          f"opt(plan)={o['planner']['lml']:.6f} {o['planner']['hyper']}")


def main():
    os.makedirs(OUT, exist_ok=True)
    make_case("n5", 5, 101, 0.3)
    make_case("n20", 20, 102, 0.3)
    make_case("n80", 80, 103, 0.5)
    make_case("n190", 190, 104, 0.5)
    # Degree-like units: the same kind of data with coordinates scaled by 1e-4.
    make_case("n80_deg", 80, 105, 0.5, scale=1e-4)
    # Almost noise-free data: checks the noise floor against sklearn's bound of 1e-5.
    make_case("n80_clean", 80, 106, 1e-3)
    # The Matern kernels: the lattice table path (metres), the direct path (degrees).
    for kernel, seed in [("matern32", 110), ("matern52", 120)]:
        make_case(f"n20_{kernel}", 20, seed + 1, 0.3, kernel=kernel)
        make_case(f"n190_{kernel}", 190, seed + 2, 0.5, kernel=kernel)
        make_case(f"n80_deg_{kernel}", 80, seed + 3, 0.5, scale=1e-4, kernel=kernel)
    # A GP on ln(y + 1) of a positive, peaky field.
    make_warp_case("n80_warp_log", 80, 130, 1.0)


if __name__ == "__main__":
    main()
