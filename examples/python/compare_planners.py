#!/usr/bin/env python3
"""Compare a planner of your own with Tidepool's `mi`, `entropy` and the virtual agents.

    python compare_planners.py              # the paper's 12 scenarios, budget 190
    python compare_planners.py --quick      # 2 scenarios: a first try in seconds
    python compare_planners.py --out mydir  # where to write (default: compare_out)

Writes the scenarios, every run and the report (open <out>/report/index.html).
"""

import argparse
import csv
import time
from pathlib import Path

import numpy as np

import tidepool


class FarthestFromSamples:
    """Your planner: goes to the cell farthest from every sample taken so far.

    A planner is any class with ``choose(self, view) -> (col, row)``. The view is what
    the vehicle knows (never the true field): the grid, where it is, the samples so
    far, what is left of the budget, and which cells it may go to next.
    """

    name = "farthest"
    version = "1"

    def choose(self, view):
        """The visitable cell whose nearest sample is farthest away (the first on ties)."""
        cols, rows = np.meshgrid(np.arange(view.cols), np.arange(view.rows))
        cells = np.column_stack([cols.ravel(), rows.ravel()])
        samples = view.sample_cells
        if len(samples) == 0:
            # Nothing sampled yet (the start cell is revealed by the first move): go to
            # the cell farthest from the start.
            samples = np.array([view.position])
        # Distance in metres from every cell to its nearest sample.
        dx = (cells[:, None, 0] - samples[None, :, 0]) * view.dx_m
        dy = (cells[:, None, 1] - samples[None, :, 1]) * view.dy_m
        nearest = np.hypot(dx, dy).min(axis=1)
        for i in np.argsort(-nearest, kind="stable"):
            col, row = int(cells[i, 0]), int(cells[i, 1])
            if (col, row) != tuple(view.position) and view.can_visit(col, row):
                return (col, row)
        raise RuntimeError("no cell to go to")


def main():
    """Runs every planner over the scenarios, writes the runs and builds the report."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("compare_out"), help="output folder")
    ap.add_argument("--seed", type=int, default=1, help="seed of the scenarios and the runs")
    ap.add_argument("--quick", action="store_true", help="2 scenarios (a GP draw and a mixture), fewer resamples")
    args = ap.parse_args()

    scenarios = tidepool.paper_scenarios(args.seed)
    if args.quick:
        # One of each family: the first GP draw and the first mixture.
        scenarios = [scenarios[0], scenarios[6]]
    agents = [p for p in tidepool.planners() if p.startswith("agent_")]
    planners = [FarthestFromSamples, "mi", "entropy", *agents]

    tidepool.write_scenarios(args.out / "scenarios", scenarios, master_seed=args.seed)
    for planner in planners:
        t0 = time.perf_counter()
        # The paper's mission: 190 samples, at most 40 waypoints, from the top-left cell.
        runs = tidepool.simulate(planner, scenarios, seed=args.seed)
        tidepool.write_runs(runs, args.out / "runs", scenarios)
        print(f"{runs[0].who:40s} {len(runs)} runs in {time.perf_counter() - t0:5.1f} s")

    files = tidepool.report(
        args.out / "scenarios",
        [args.out / "runs"],
        args.out / "report",
        resamples=200 if args.quick else 10000,
    )
    # The report's Table 1: RMSE of the GP reconstruction over all scenarios, per planner.
    with open(args.out / "report" / "tables" / "table1.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["reconstruction"] == "gp" and r["family"] == "all"]
    print("\nRMSE of the GP reconstruction, all scenarios (lower is better):")
    for r in sorted(rows, key=lambda r: float(r["rmse"])):
        print(f"  {r['method']:40s} {float(r['rmse']):.3f}  (n={r['n']})")
    print(f"\nreport: {args.out / 'report' / 'index.html'} ({len(files)} files)")


if __name__ == "__main__":
    main()
