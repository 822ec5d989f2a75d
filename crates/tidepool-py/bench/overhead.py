"""Per-decision overhead of a Python planner run in-process by tidepool.simulate.

Not a test: prints the median over repeats of (run time - the planner's own time) /
decisions, for a trivial planner that returns the next cell east (or the first cell of the
row below). Run against an installed wheel:

    python crates/tidepool-py/bench/overhead.py [--repeats 30]

The planner's own time is measured inside `choose` with perf_counter and subtracted, so
what is left is the binding's cost per decision: building the View, the call, checking the
answer, and core's Mission.tell with its step record.
"""

import argparse
import platform
import statistics
import time

import numpy as np

import tidepool


class Trivial:
    """Next cell east, else the first cell of the row below; times itself."""

    def __init__(self):
        self.own = 0.0

    def choose(self, view):
        t0 = time.perf_counter()
        col, row = view.position
        out = (col + 1, row) if col + 1 < view.cols else (0, row - 1)
        self.own += time.perf_counter() - t0
        return out


class Touching(Trivial):
    """The same rule, reading the View's arrays too (what a real planner would)."""

    def choose(self, view):
        t0 = time.perf_counter()
        _ = view.sample_cells, view.sample_values, view.waypoints
        self.own += time.perf_counter() - t0
        return super().choose(view)


def measure(cls, field, decisions, repeats):
    per = []
    for _ in range(repeats):
        planner = cls()
        t0 = time.perf_counter()
        run = tidepool.simulate(planner, field, budget=decisions + 1, max_waypoints=decisions)
        total = time.perf_counter() - t0
        n = len(run.waypoints)
        per.append((total - planner.own) / n)
    return statistics.median(per), n


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--decisions", type=int, default=800)
    a = ap.parse_args()
    field = tidepool.Field(np.zeros((21, 41)))
    print(f"tidepool {tidepool.__version__}, Python {platform.python_version()}, {platform.machine()}")
    for cls in (Trivial, Touching):
        med, n = measure(cls, field, a.decisions, a.repeats)
        print(f"{cls.__name__:9s}: median overhead {med * 1e6:6.1f} us per decision "
              f"({n} decisions per run, {a.repeats} runs)")


if __name__ == "__main__":
    main()
