#!/usr/bin/env python3
"""The robot half of the study in numpy/scipy: the peer of
`tidepool reproduce --planners entropy,entropy_mean,random --coords deg --no-figures`.

For each of the 12 scenario fields of a `tidepool scenarios` folder, runs the three
planners (start top-left, 190 revealed cells, at most 40 waypoints, the planner GP refitted
by maximum likelihood from the paper's start before every waypoint but the first, which is
random), then scores every run: V4 in lon/lat degrees, the evaluation GP in metres, and the
GP refitted after the first 20, 40, ..., 180, 190 samples. Prints Table 1 (mean true RMSE,
the paper's unit sqrt(SSE)/N in brackets) and the wall time.

    python3 benches/peer/study.py --scenarios DIR [--seed 1] [--jobs 1] [--out DIR]

The first waypoints come from numpy's default_rng([seed, scenario]), one stream per
scenario shared by the three planners (the random planner draws on from it): seeded and
repeatable, not the Rust stream, so the random runs and numbers differ from Rust's.
"""

import argparse
import os
import sys
import time

T_START = time.perf_counter()

PLANNERS = ("entropy", "entropy_mean", "random")
PAPER = {  # Table 1 of the paper, its unit sqrt(SSE)/N
    "gp": {"entropy": 0.029, "entropy_mean": 0.037, "random": 0.056},
    "v4_deg": {"entropy": 0.042, "entropy_mean": 0.048, "random": 0.083},
}


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", required=True,
                    help="folder made by `tidepool scenarios --seed 1 --out DIR`")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random waypoints")
    ap.add_argument("--jobs", type=int, default=1,
                    help="worker processes over the 36 missions (default 1: one process)")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="OpenBLAS/OpenMP threads per process (default 1: on 190 x 190 "
                         "matrices more threads only cost; 0 leaves the library's default)")
    ap.add_argument("--planners", default=",".join(PLANNERS),
                    help="comma-separated subset of entropy,entropy_mean,random")
    ap.add_argument("--out", help="also write per_run.csv and summary.json here")
    ap.add_argument("--quiet", action="store_true", help="print only the wall time")
    a = ap.parse_args(argv)
    a.planners = [p for p in a.planners.split(",") if p]
    for p in a.planners:
        if p not in PLANNERS:
            ap.error(f"unknown planner {p!r}")
    if a.jobs < 1:
        ap.error("--jobs must be at least 1")
    return a


def one_task(task):
    """One mission and its scores (a unit of work for the worker pool)."""
    import numpy as np
    import peer
    sid, family, planner, seed = task
    lonlat, values = FIELDS[sid]
    stats = peer.new_stats()
    t0 = time.perf_counter()
    rng = np.random.default_rng([seed, sid])
    m = peer.run_mission(values, planner, rng, stats)
    t1 = time.perf_counter()
    sc = peer.score_run(m.cells, lonlat, values, stats)
    t2 = time.perf_counter()
    return dict(scenario=sid, family=family, planner=planner, samples=len(m.cells),
                waypoints=len(m.waypoints), first_waypoint=m.waypoints[0],
                scores=sc, stats=stats, seconds=(t1 - t0, t2 - t1))


FIELDS = {}


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    if a.blas_threads > 0:
        # Set before numpy is first imported (forked workers inherit it). With OpenBLAS's
        # default (a thread per core) a 190 x 190 Cholesky is 1.7x slower on the 2-core VM,
        # the study keeps both cores busy for no gain, and on a shared machine it took 40x
        # longer (docs/guide/performance.md): the waiting threads spin.
        for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[v] = str(a.blas_threads)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import numpy as np
    import peer

    t_read = time.perf_counter()
    scen = peer.read_scenarios(a.scenarios)
    for sid, fam, lonlat, values in scen:
        FIELDS[sid] = (lonlat, values)
    tasks = [(sid, fam, p, a.seed) for sid, fam, _, _ in scen for p in a.planners]
    t_run = time.perf_counter()
    if a.jobs == 1:
        results = [one_task(t) for t in tasks]
    else:
        import multiprocessing as mp
        # Longest first (GP planners), results back in task order.
        order = sorted(range(len(tasks)), key=lambda i: tasks[i][2] == "random")
        with mp.get_context("fork").Pool(a.jobs) as pool:
            got = pool.map(one_task, [tasks[i] for i in order], chunksize=1)
        results = [None] * len(tasks)
        for i, r in zip(order, got):
            results[i] = r
    t_done = time.perf_counter()

    # Table 1.
    fam_of = {sid: fam for sid, fam, _, _ in scen}
    lines = ["Table 1 (numpy peer): mean RMSE over scenarios "
             "[true RMSE (paper's unit sqrt(SSE)/N) runs]",
             f"{'model':8} {'method':14} {'all fields':24} {'GP fields':24} "
             f"{'GMM fields':25} paper"]
    for key in ("gp", "v4_deg"):
        for p in a.planners:
            cols = []
            for fam in (None, "GP", "GMM"):
                rs = [r for r in results if r["planner"] == p
                      and (fam is None or fam_of[r["scenario"]] == fam)]
                if not rs:
                    cols.append(f"{'-':24}")
                    continue
                m = np.mean([r["scores"][key] for r in rs])
                u = np.mean([r["scores"][key + "_paper"] for r in rs])
                cols.append(f"{f'{m:.3f} ({u:.4f}) n={len(rs)}':24}")
            lines.append(f"{key:8} {p:14} {' '.join(cols)}  {PAPER[key][p]}")
    lines.append("")
    lines.append("GP RMSE over time (mean over runs), samples: "
                 + " ".join(f"{k:>5}" for k in peer.CHECKPOINTS))
    for p in a.planners:
        for fam in ("GP", "GMM"):
            rs = [r for r in results if r["planner"] == p and fam_of[r["scenario"]] == fam]
            if not rs:
                continue
            by_k = {}
            for r in rs:
                for k, e in r["scores"]["over_time"]:
                    by_k.setdefault(k, []).append(e)
            lines.append(f"  {p:14} {fam:4} fields{' ' * 21}"
                         + " ".join(f"{np.mean(by_k[k]):5.2f}" for k in peer.CHECKPOINTS
                                    if k in by_k))
    tot = peer.new_stats()
    for r in results:
        for k, v in r["stats"].items():
            tot[k] += v
    pf, ef = max(tot["planner_fits"], 1), max(tot["eval_fits"], 1)
    lines.append("")
    lines.append(f"planner GP fits {tot['planner_fits']}: {tot['planner_evals']} LML evaluations "
                 f"({tot['planner_evals'] / pf:.2f} per fit), {tot['planner_resumes']} L-BFGS "
                 f"restarts from the best point, {tot['planner_not_converged']} not converged, "
                 f"{tot['planner_fit_failures']} failed")
    lines.append(f"evaluation GP fits {tot['eval_fits']}: {tot['eval_evals']} LML evaluations "
                 f"({tot['eval_evals'] / ef:.2f} per fit), {tot['eval_resumes']} restarts, "
                 f"{tot['eval_not_converged']} not converged")
    per_planner = {}
    for p in a.planners:
        rs = [r for r in results if r["planner"] == p]
        f = sum(r["stats"]["planner_fits"] for r in rs)
        e = sum(r["stats"]["planner_evals"] for r in rs)
        per_planner[p] = dict(fits=f, evaluations=e, per_fit=e / f if f else None,
                              missions_s=sum(r["seconds"][0] for r in rs),
                              scoring_s=sum(r["seconds"][1] for r in rs))
        if f:
            lines.append(f"  {p}: {f} planner fits, {e / f:.2f} evaluations per fit")
    wall = time.perf_counter() - T_START
    miss = sum(r["seconds"][0] for r in results)
    scor = sum(r["seconds"][1] for r in results)
    lines.append(f"peer: {len(scen)} scenarios x {len(a.planners)} planners, jobs {a.jobs}: "
                 f"wall {wall:.3f} s (read {t_run - t_read:.3f} s, compute {t_done - t_run:.3f} s; "
                 f"summed over tasks: missions {miss:.3f} s, scoring {scor:.3f} s)")
    if a.quiet:
        print(lines[-1])
    else:
        print("\n".join(lines))
    if a.out:
        import json
        os.makedirs(a.out, exist_ok=True)
        with open(os.path.join(a.out, "per_run.csv"), "w") as f:
            f.write("scenario,family,planner,samples,waypoints,v4_deg,gp,v4_deg_paper,gp_paper,"
                    "planner_fits,planner_evals\n")
            for r in results:
                s = r["scores"]
                f.write(f"{r['scenario']},{r['family']},{r['planner']},{r['samples']},"
                        f"{r['waypoints']},{s['v4_deg']!r},{s['gp']!r},{s['v4_deg_paper']!r},"
                        f"{s['gp_paper']!r},{r['stats']['planner_fits']},"
                        f"{r['stats']['planner_evals']}\n")
        with open(os.path.join(a.out, "summary.json"), "w") as f:
            json.dump(dict(command=sys.argv, seed=a.seed, jobs=a.jobs,
                           blas_threads=a.blas_threads, wall_s=wall,
                           totals=tot, per_planner=per_planner,
                           versions=dict(python=sys.version.split()[0], numpy=np.__version__,
                                         scipy=__import__("scipy").__version__),
                           runs=[{k: r[k] for k in ("scenario", "family", "planner", "samples",
                                                    "waypoints", "first_waypoint", "scores",
                                                    "stats")} for r in results]),
                      f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
