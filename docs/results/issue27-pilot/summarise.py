"""Joins the answer times of latency.sh into latency.csv, summary.json and latency.svg."""
import glob, json, os, statistics, sys

os.chdir(sys.argv[1])
rows = []
for path in sorted(glob.glob("*.part.csv")):
    scenario = int(path.split(".")[0])
    for line in open(path).read().splitlines()[1:]:
        seq, s = line.split(",")
        rows.append((scenario, int(seq), float(s)))
with open("latency.csv", "w") as f:
    f.write("scenario,seq,seconds\n")
    for r in rows:
        f.write("%d,%d,%.6f\n" % r)
ms = sorted(r[2] * 1e3 for r in rows)
q = lambda p: ms[min(len(ms) - 1, round(p * (len(ms) - 1)))]
summary = {"answers": len(ms), "median_ms": statistics.median(ms), "p90_ms": q(0.9),
           "p99_ms": q(0.99), "max_ms": ms[-1], "target_p99_ms": 100}
json.dump(summary, open("summary.json", "w"), indent=1)
# A histogram of 2 ms bins, the p99 and the 100 ms target marked.
w, h, pad = 640, 320, 50
top = max(100.0, ms[-1] * 1.05)
bins = [0] * (int(top // 2) + 1)
for v in ms:
    bins[int(v // 2)] += 1
peak = max(bins)
x = lambda v: pad + (w - 2 * pad) * v / top
y = lambda c: h - pad - (h - 2 * pad) * c / peak
svg = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" font-size="12">' % (w, h),
       '<rect width="100%" height="100%" fill="white"/>']
for i, c in enumerate(bins):
    if c:
        svg.append('<rect x="%.1f" y="%.1f" width="%.1f" height="%.1f" fill="#3a7ca5"/>'
                   % (x(2 * i), y(c), x(2) - x(0) - 0.5, h - pad - y(c)))
for v, label, colour in [(summary["p99_ms"], "p99 %.1f ms" % summary["p99_ms"], "#d1495b"),
                         (100.0, "target 100 ms", "#444")]:
    svg.append('<line x1="%.1f" x2="%.1f" y1="%d" y2="%d" stroke="%s" stroke-dasharray="4 3"/>'
               % (x(v), x(v), pad - 10, h - pad, colour))
    svg.append('<text x="%.1f" y="%d" fill="%s">%s</text>' % (x(v) + 4, pad - 14, colour, label))
svg.append('<line x1="%d" x2="%d" y1="%d" y2="%d" stroke="black"/>' % (pad, w - pad, h - pad, h - pad))
for t in range(0, int(top) + 1, 20):
    svg.append('<text x="%.1f" y="%d" text-anchor="middle">%d</text>' % (x(t), h - pad + 16, t))
svg.append('<text x="%d" y="%d" text-anchor="middle">answer time, ms (%d answers, median %.1f ms)</text>'
           % (w // 2, h - 12, len(ms), summary["median_ms"]))
svg.append('<text x="14" y="%d" transform="rotate(-90 14 %d)" text-anchor="middle">answers</text>' % (h // 2, h // 2))
svg.append("</svg>")
open("latency.svg", "w").write("\n".join(svg) + "\n")
print(json.dumps(summary))
