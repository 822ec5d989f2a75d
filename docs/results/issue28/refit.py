"""The effect of --refit-every k on RMSE: each planner's k-variant against the same
planner refitted before every waypoint, paired by field (same scenario, seed and
reconstruction), from a sweep's merged/runs.csv. Writes refit_<name>.csv and .svg.
Usage: refit.py SWEEP_DIR NAME   (NAME labels the grid, e.g. 41x21)"""
import csv, random, statistics, sys
from collections import defaultdict

sweep, name = sys.argv[1], sys.argv[2]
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


rows = []
for who in sorted(rmse):
    if "_k" not in who:
        continue
    base, k = who.rsplit("_k", 1)
    for rec in ["gp", "v4_m", "v4_deg"]:
        for fam in ["all", "GP", "GMM"]:
            keys = [
                key
                for key in rmse[who]
                if key[2] == rec and key in rmse[base] and fam in ("all", families[key])
            ]
            if not keys:
                continue
            # Relative difference per field: (k-variant - every waypoint) / every waypoint.
            rel = [rmse[who][key] / rmse[base][key] - 1 for key in keys]
            lo, hi = interval(rel)
            rows.append(
                {
                    "grid": name,
                    "planner": base,
                    "refit_every": int(k),
                    "reconstruction": rec,
                    "family": fam,
                    "fields": len(keys),
                    "mean_rmse_every_waypoint": statistics.fmean(rmse[base][q] for q in keys),
                    "mean_rmse_refit_k": statistics.fmean(rmse[who][q] for q in keys),
                    "mean_relative_difference": statistics.fmean(rel),
                    "ci95_lo": lo,
                    "ci95_hi": hi,
                    "fields_worse": sum(r > 0 for r in rel),
                }
            )

with open(f"refit_{name}.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)

# The picture: per planner and k, the mean relative RMSE difference of the GP
# reconstruction over all fields, with its interval.
pts = [r for r in rows if r["reconstruction"] == "gp" and r["family"] == "all"]
W, H, left, top, rowh = 640, 60 + 34 * len(pts), 170, 40, 34
lo = min(min(r["ci95_lo"] for r in pts), -0.05)
hi = max(max(r["ci95_hi"] for r in pts), 0.05)
x = lambda v: left + (v - lo) / (hi - lo) * (W - left - 30)
svg = [
    f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="13">',
    f'<text x="10" y="22">{name}: RMSE of the GP reconstruction, refit every k against every waypoint (mean over {pts[0]["fields"]} fields, 95% interval)</text>',
    f'<line x1="{x(0):.1f}" y1="{top}" x2="{x(0):.1f}" y2="{H - 30}" stroke="#888"/>',
]
for i, r in enumerate(pts):
    y = top + 14 + i * rowh
    svg.append(f'<text x="10" y="{y + 4}">{r["planner"]}, k = {r["refit_every"]}</text>')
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
open(f"refit_{name}.svg", "w").write("\n".join(svg) + "\n")

for r in pts:
    print(
        f'{r["grid"]:>8} {r["planner"]:>8} k={r["refit_every"]:<3} gp RMSE {r["mean_rmse_every_waypoint"]:.4f} -> '
        f'{r["mean_rmse_refit_k"]:.4f} ({100 * r["mean_relative_difference"]:+.1f}%, '
        f'95% [{100 * r["ci95_lo"]:+.1f}%, {100 * r["ci95_hi"]:+.1f}%]), worse on {r["fields_worse"]}/{r["fields"]}'
    )
