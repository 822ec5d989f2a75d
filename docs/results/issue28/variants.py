"""The effect of a planner option on RMSE: each variant `<planner>_<tag>` of a sweep
(`_k10`: --refit-every 10, `_c4`: --segment-cap 4) against `<planner>` itself, paired by
field (same scenario, seed and reconstruction), from the sweep's merged/runs.csv, and how
many of the paired missions chose the very same waypoints (from its units). Writes
<prefix>_<name>.csv and .svg.
Usage: variants.py SWEEP_DIR NAME PREFIX   (NAME labels the grid, e.g. 41x21)"""
import csv, glob, json, os, random, statistics, sys
from collections import defaultdict

sweep, name, prefix = sys.argv[1], sys.argv[2], sys.argv[3]
rmse = defaultdict(dict)  # (who) -> (scenario, seed, reconstruction) -> rmse
families = {}
for r in csv.DictReader(open(f"{sweep}/merged/runs.csv")):
    key = (r["scenario"], r["seed"], r["reconstruction"])
    rmse[r["who"]][key] = float(r["rmse"])
    families[key] = r["family"]


def interval(xs, level=0.95, resamples=10000, seed=28):
    """Bootstrap percentile interval of the mean."""
    rng = random.Random(seed)
    n = len(xs)
    means = sorted(statistics.fmean(rng.choices(xs, k=n)) for _ in range(resamples))
    lo = means[int((1 - level) / 2 * resamples)]
    hi = means[int((1 + level) / 2 * resamples) - 1]
    return lo, hi


# Each unit's waypoints, by planner and (scenario, seed).
waypoints = {}
for path in glob.glob(f"{sweep}/units/*/*/*.json"):
    u = json.load(open(path))
    waypoints[(u["unit"]["planner"], str(u["unit"]["scenario"]), str(u["unit"]["seed"]))] = u[
        "result"
    ]["run"]["waypoints"]

TAGS = {"k": "refit_every", "c": "segment_cap"}
rows = []
for who in sorted(rmse):
    base, _, tag = who.rpartition("_")
    if base not in rmse or tag[:1] not in TAGS or not tag[1:].isdigit():
        continue
    option, k = TAGS[tag[0]], int(tag[1:])
    for rec in ["gp", "v4_m", "v4_deg"]:
        for fam in ["all", "GP", "GMM"]:
            keys = [
                key
                for key in rmse[who]
                if key[2] == rec and key in rmse[base] and fam in ("all", families[key])
            ]
            if not keys:
                continue
            # Relative difference per field: (variant - planner) / planner.
            rel = [rmse[who][key] / rmse[base][key] - 1 for key in keys]
            lo, hi = interval(rel)
            same = sum(
                waypoints.get((who, q[0], q[1])) == waypoints.get((base, q[0], q[1]))
                for q in keys
            )
            rows.append(
                {
                    "grid": name,
                    "planner": base,
                    "option": option,
                    "value": k,
                    "reconstruction": rec,
                    "family": fam,
                    "fields": len(keys),
                    "mean_rmse_planner": statistics.fmean(rmse[base][q] for q in keys),
                    "mean_rmse_variant": statistics.fmean(rmse[who][q] for q in keys),
                    "mean_relative_difference": statistics.fmean(rel),
                    "ci95_lo": lo,
                    "ci95_hi": hi,
                    "fields_worse": sum(r > 0 for r in rel),
                    "same_waypoints": same,
                }
            )

with open(f"{prefix}_{name}.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)

# The picture: per planner and k, the mean relative RMSE difference of the GP
# reconstruction over all fields, with its interval.
pts = [r for r in rows if r["reconstruction"] == "gp" and r["family"] == "all"]
W, H, left, top, rowh = 700, 60 + 34 * len(pts), 200, 40, 34
lo = min(min(r["ci95_lo"] for r in pts), -0.05)
hi = max(max(r["ci95_hi"] for r in pts), 0.05)
x = lambda v: left + (v - lo) / (hi - lo) * (W - left - 80)
svg = [
    f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="13">',
    f'<text x="10" y="22">{name}: RMSE of the GP reconstruction, each variant against its planner (mean over {pts[0]["fields"]} fields, 95% interval)</text>',
    f'<line x1="{x(0):.1f}" y1="{top}" x2="{x(0):.1f}" y2="{H - 30}" stroke="#888"/>',
]
for i, r in enumerate(pts):
    y = top + 14 + i * rowh
    svg.append(f'<text x="10" y="{y + 4}">{r["planner"]}, {r["option"]} {r["value"]}</text>')
    svg.append(
        f'<line x1="{x(r["ci95_lo"]):.1f}" y1="{y}" x2="{x(r["ci95_hi"]):.1f}" y2="{y}" stroke="#246" stroke-width="2"/>'
    )
    svg.append(f'<circle cx="{x(r["mean_relative_difference"]):.1f}" cy="{y}" r="4" fill="#246"/>')
    svg.append(
        f'<text x="{W - 25}" y="{y + 4}" text-anchor="end" fill="#444">{100 * r["mean_relative_difference"]:+.1f}%</text>'
    )
for v in [lo, 0, hi]:
    svg.append(f'<text x="{x(v):.1f}" y="{H - 12}" text-anchor="middle">{100 * v:+.0f}%</text>')
svg.append("</svg>")
open(f"{prefix}_{name}.svg", "w").write("\n".join(svg) + "\n")

for r in pts:
    print(
        f'{r["grid"]:>8} {r["planner"]:>13} {r["option"]}={r["value"]:<3} gp RMSE {r["mean_rmse_planner"]:.4f} -> '
        f'{r["mean_rmse_variant"]:.4f} ({100 * r["mean_relative_difference"]:+.1f}%, '
        f'95% [{100 * r["ci95_lo"]:+.1f}%, {100 * r["ci95_hi"]:+.1f}%]), worse on {r["fields_worse"]}/{r["fields"]}, '
        f'same waypoints {r["same_waypoints"]}/{r["fields"]}'
    )
