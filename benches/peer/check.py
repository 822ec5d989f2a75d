#!/usr/bin/env python3
"""Checks the numpy peer against a Rust `tidepool reproduce` folder (same seed's scenarios).

1. Path rule: every Rust run's waypoints, replayed through the peer's Mission, reveal the
   same cells in the same order.
2. Scoring: the peer's V4 (degrees) and evaluation-GP RMSE of every Rust run's samples,
   and its over-time series, against Rust's results/scores.json.
3. Planners: the GP planners re-run by the peer from the Rust run's first waypoint (so no
   random choice is left); counts the runs whose waypoints agree with Rust's throughout.

    python3 benches/peer/check.py --rust out/reproduce [--scenarios out/reproduce/scenarios]
"""

import argparse
import json
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

import peer  # noqa: E402


def replay_gp_planner(values, planner, first, stats):
    m = peer.Mission(values)
    m.tell(first)
    while not m.done():
        here = peer.COLS * m.position[1] + m.position[0]
        idx = np.array(m.cells)
        gp = peer.fit_gp(peer.CELL_XY_M[idx], values[idx], peer.PLANNER_START)
        stats["planner_fits"] += 1
        stats["planner_evals"] += gp.evaluations
        twins = np.full(peer.N_CELLS, -1)
        twins[idx] = np.arange(len(idx))
        mean, var = gp.predict(peer.CELL_XY_M, twins)
        s = peer.acquisition(planner, mean, var)
        s[here] = -np.inf
        nxt = int(np.argmax(s))
        m.tell((nxt % peer.COLS, nxt // peer.COLS))
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rust", required=True, help="a `tidepool reproduce` output folder")
    ap.add_argument("--scenarios", help="its scenarios (default RUST/scenarios)")
    a = ap.parse_args()
    scen = {sid: (fam, ll, v) for sid, fam, ll, v in
            peer.read_scenarios(a.scenarios or os.path.join(a.rust, "scenarios"))}
    with open(os.path.join(a.rust, "results", "scores.json")) as f:
        rust_scores = {(s["who"], s["scenario"]): s for s in json.load(f)}
    worst = dict(v4_deg=0.0, gp=0.0, over_time=0.0)
    path_ok = path_n = 0
    same_runs, gp_runs, first_split = 0, 0, []
    stats = peer.new_stats()
    for planner in sorted(os.listdir(os.path.join(a.rust, "runs"))):
        folder = os.path.join(a.rust, "runs", planner)
        for name in sorted(os.listdir(folder)):
            if not name.endswith("_run.json"):
                continue
            with open(os.path.join(folder, name)) as f:
                run = json.load(f)
            sid = run["scenario"]
            fam, lonlat, values = scen[sid]
            cells = [peer.COLS * s["cell"]["row"] + s["cell"]["col"] for s in run["samples"]]
            wps = [(w["col"], w["row"]) for w in run["waypoints"]]
            # 1. path rule
            m = peer.Mission(values)
            for w in wps:
                m.tell(w)
            path_n += 1
            path_ok += m.cells == cells
            # 2. scoring
            sc = peer.score_run(cells, lonlat, values, stats)
            rs = rust_scores[(planner, sid)]
            by = {s["reconstruction"]: s["rmse"] for s in rs["scores"]}
            worst["v4_deg"] = max(worst["v4_deg"], abs(sc["v4_deg"] - by["v4_deg"]))
            worst["gp"] = max(worst["gp"], abs(sc["gp"] - by["gp"]))
            for (k, e), t in zip(sc["over_time"], rs["over_time"]):
                assert k == t["samples"]
                worst["over_time"] = max(worst["over_time"], abs(e - t["rmse"]))
            # 3. GP planners from Rust's first waypoint
            if planner in ("entropy", "entropy_mean"):
                gp_runs += 1
                mm = replay_gp_planner(values, planner, wps[0], stats)
                if mm.waypoints == wps:
                    same_runs += 1
                else:
                    diff = [i for i, (p, q) in enumerate(zip(mm.waypoints, wps)) if p != q]
                    k = diff[0] if diff else min(len(wps), len(mm.waypoints))
                    first_split.append((planner, sid, k, len(wps)))
    print(f"path rule: {path_ok}/{path_n} runs reveal the same cells in the same order")
    print("scoring Rust's samples, largest |peer - Rust| RMSE: "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))
    print(f"GP planners from Rust's first waypoint: {same_runs}/{gp_runs} runs with the same "
          f"waypoints throughout")
    for p, sid, k, n in first_split:
        print(f"  {p} scenario {sid}: first differs at waypoint {k + 1} of {n}")
    pf, ef = max(1, stats["planner_fits"]), max(1, stats["eval_fits"])
    print(f"fits: planner {stats['planner_fits']} ({stats['planner_evals'] / pf:.2f} "
          f"evaluations each), evaluation {stats['eval_fits']} "
          f"({stats['eval_evals'] / ef:.2f} each)")


if __name__ == "__main__":
    main()
