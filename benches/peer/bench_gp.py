#!/usr/bin/env python3
"""Micro-benchmark of the peer's GP, the counterpart of the Rust criterion bench
(`cargo bench -p tidepool-core --bench gp`): one planner-GP fit from the paper's start plus
the prediction (mean and latent variance) on all 861 cells, and one LML + gradient, for
n = 20, 80, 190 samples of scenario 1 along a fixed random set of cells. Medians.

    python3 benches/peer/bench_gp.py --scenarios DIR [--repeats 50]
"""

import argparse
import math
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

import peer  # noqa: E402


def median_ms(fn, repeats):
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", required=True)
    ap.add_argument("--repeats", type=int, default=50)
    a = ap.parse_args()
    _, _, _, values = peer.read_scenarios(a.scenarios)[0]
    cells = np.random.default_rng(7).permutation(peer.N_CELLS)
    for n in (20, 80, 190):
        idx = cells[:n]
        x, y = peer.CELL_XY_M[idx], values[idx]
        twins = np.full(peer.N_CELLS, -1)
        twins[idx] = np.arange(n)

        def fit_predict():
            gp = peer.fit_gp(x, y, peer.PLANNER_START)
            gp.predict(peer.CELL_XY_M, twins)
            return gp

        gp = fit_predict()
        obj = peer.ProfileLML(x, y, math.log(55.0), budget=10**9)
        p = np.array([math.log(gp.ell), math.log(gp.r - peer.NOISE_FLOOR)])

        def one_eval():
            obj.last = None
            obj(p)

        t_fit = median_ms(fit_predict, a.repeats)
        t_eval = median_ms(one_eval, 10 * a.repeats)
        t_pred = median_ms(lambda: gp.predict(peer.CELL_XY_M, twins), a.repeats)
        print(f"n = {n:3}: fit + prediction {t_fit:7.3f} ms ({gp.evaluations} evaluations), "
              f"one LML + gradient {1e3 * t_eval:7.1f} us, prediction (mean + variance) "
              f"{t_pred:6.3f} ms")


if __name__ == "__main__":
    main()
