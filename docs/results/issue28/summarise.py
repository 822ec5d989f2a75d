"""Joins bench.sh's grid_*.csv into summary.csv/json (median seconds per mission and peak
memory per planner and grid, against issue 28's targets) and seconds.svg (log scale).
With a second argument PREFIX (axes.sh's `axes_`), joins PREFIX*.csv into PREFIXsummary.csv/json
and PREFIXseconds.svg, a group per file: its grid and options (`201x101_c4_k10`)."""
import csv, glob, json, math, os, statistics, sys

os.chdir(sys.argv[1])
prefix = sys.argv[2] if len(sys.argv) > 2 else "grid_"
out = "" if prefix == "grid_" else prefix
# Issue 28's targets, seconds per mission (the paper's grid: mi at most 0.3 s).
targets = {("41x21", "mi"): 0.3, ("101x51", "mi"): 5.0, ("101x51", "entropy"): 1.0,
           ("201x101", "mi"): 60.0, ("201x101", "entropy"): 30.0,
           ("201x101", "variance_rate"): 30.0}
rows = []
paths = [p for p in glob.glob(prefix + "*.csv") if p != out + "summary.csv"]
for path in sorted(paths, key=lambda p: (int(p[len(prefix):].split("x")[0]), p)):
    group = path[len(prefix):-len(".csv")]
    rows += [dict(r, group=group) for r in csv.DictReader(open(path))]
summary = []
for grid in dict.fromkeys(r["group"] for r in rows):
    for planner in dict.fromkeys(r["planner"] for r in rows):
        mine = [r for r in rows if r["group"] == grid and r["planner"] == planner]
        if not mine:
            continue
        summary.append({
            "grid": grid, "planner": planner, "missions": len(mine),
            "budget": int(mine[0]["budget"]), "max_waypoints": int(mine[0]["max_waypoints"]),
            "median_seconds": statistics.median(float(r["seconds"]) for r in mine),
            "max_seconds": max(float(r["seconds"]) for r in mine),
            "max_peak_mb": max(float(r["peak_mb"]) for r in mine),
            "median_waypoints": statistics.median(int(r["waypoints"]) for r in mine),
            "target_seconds": targets.get((grid.split("_")[0], planner)),
        })
with open(out + "summary.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(summary[0]))
    w.writeheader()
    w.writerows(summary)
json.dump(summary, open(out + "summary.json", "w"), indent=1)
# Bars of median seconds per mission, grouped by grid, log scale; targets as ticks.
planners = list(dict.fromkeys(s["planner"] for s in summary))
grids = list(dict.fromkeys(s["grid"] for s in summary))
colours = ["#3a7ca5", "#d1495b", "#edae49", "#00798c", "#66a182"]
W, H, pad, bw = max(720, 130 * len(grids) + 120), 360, 60, 22
lo, hi = 1e-2, 1e3
y = lambda v: H - pad - (H - 2 * pad) * (math.log10(max(v, lo)) - math.log10(lo)) / (math.log10(hi) - math.log10(lo))
gw = (W - 2 * pad) / len(grids)
svg = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" font-size="12">' % (W, H),
       '<rect width="100%" height="100%" fill="white"/>']
for e in range(-2, 4):
    svg.append('<line x1="%d" x2="%d" y1="%.1f" y2="%.1f" stroke="#ddd"/>' % (pad, W - pad, y(10 ** e), y(10 ** e)))
    svg.append('<text x="%d" y="%.1f" text-anchor="end">%g</text>' % (pad - 6, y(10 ** e) + 4, 10 ** e))
for gi, grid in enumerate(grids):
    x0 = pad + gi * gw + (gw - bw * len(planners)) / 2
    for pi, planner in enumerate(planners):
        s = next((s for s in summary if s["grid"] == grid and s["planner"] == planner), None)
        x = x0 + pi * bw
        if s is None:
            svg.append('<text x="%.1f" y="%.1f" font-size="10" text-anchor="middle" fill="#999">not run</text>'
                       % (x + bw / 2, y(lo) - 4 - 12 * (pi % 2)))
            continue
        v = s["median_seconds"]
        svg.append('<rect x="%.1f" y="%.1f" width="%d" height="%.1f" fill="%s"/>'
                   % (x, y(v), bw - 3, y(lo) - y(v), colours[pi % len(colours)]))
        if s["target_seconds"]:
            t = s["target_seconds"]
            svg.append('<line x1="%.1f" x2="%.1f" y1="%.1f" y2="%.1f" stroke="black" stroke-width="2"/>'
                       % (x - 2, x + bw - 1, y(t), y(t)))
    label = grid.replace("_", " ")
    svg.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>' % (pad + gi * gw + gw / 2, H - pad + 18, label))
for pi, planner in enumerate(planners):
    svg.append('<rect x="%d" y="%d" width="10" height="10" fill="%s"/><text x="%d" y="%d">%s</text>'
               % (pad + 10 + pi * 120, 18, colours[pi % len(colours)], pad + 24 + pi * 120, 27, planner))
svg.append('<text x="%d" y="%d">black ticks: issue 28 targets</text>' % (W - pad - 190, 27))
svg.append('<text x="16" y="%d" transform="rotate(-90 16 %d)" text-anchor="middle">seconds per mission (median)</text>' % (H // 2, H // 2))
svg.append("</svg>")
open(out + "seconds.svg", "w").write("\n".join(svg) + "\n")
for s in summary:
    print(s)
