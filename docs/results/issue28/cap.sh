#!/usr/bin/env bash
# variance_rate and lookahead scoring only the segments of at most k paces (--segment-cap)
# against every segment exactly: RMSE and waypoints on the same fields at 41 x 21 and
# 101 x 51 (both run there); and the seconds of variance_rate and lookahead at every size.
# Usage: cap.sh TIDEPOOL OUT   (a release build: cargo build --release -p tidepool)
set -euo pipefail
T=$(realpath "$1"); OUT=$(realpath -m "$2"); HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
for g in 41x21 101x51; do
  "$T" sweep --plan "$HERE/cap_$g.toml" --out "$OUT/sweep_$g"
  (cd "$OUT" && python3 "$HERE/variants.py" "sweep_$g" "$g" cap)
done
"$T" bench missions --planners variance_rate,lookahead --scenarios 1,7 \
  --out "$OUT/rate_41x21.csv"
"$T" bench missions --planners variance_rate --scenarios 1,7 --cols 101 --rows 51 \
  --budget 500 --max-waypoints 100 --out "$OUT/rate_101x51.csv"
"$T" bench missions --planners variance_rate,lookahead --scenarios 1,7 --cols 101 --rows 51 \
  --budget 500 --max-waypoints 100 --segment-cap 4 --out "$OUT/rate_101x51_c4.csv"
"$T" bench missions --planners variance_rate,lookahead --scenarios 1,7 --cols 201 --rows 101 \
  --budget 1000 --max-waypoints 200 --segment-cap 4 --out "$OUT/rate_201x101_c4.csv"
"$T" bench missions --planners variance_rate,lookahead --scenarios 1,7 --cols 201 --rows 101 \
  --budget 1000 --max-waypoints 200 --segment-cap 4 --refit-every 10 \
  --out "$OUT/rate_201x101_c4_k10.csv"
