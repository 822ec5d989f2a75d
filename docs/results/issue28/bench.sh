#!/usr/bin/env bash
# Issue 28's benchmarks: whole missions per planner on generated fields (scenario 1, a GP
# draw, and 7, a mixture) at the paper's grid and two larger areas of its 10 m cells, one
# process per mission (`tidepool bench missions`: seconds per mission, peak memory).
# Usage: bench.sh TIDEPOOL OUT   (a release build: cargo build --release -p tidepool)
set -euo pipefail
T=$(realpath "$1"); OUT=$2
mkdir -p "$OUT"
"$T" bench missions --planners entropy,variance_rate,mi,lookahead --scenarios 1,7 \
  --out "$OUT/grid_41x21.csv"
"$T" bench missions --planners entropy,variance_rate,mi --scenarios 1,7 \
  --cols 101 --rows 51 --budget 500 --max-waypoints 100 --out "$OUT/grid_101x51.csv"
# variance_rate and lookahead still form the posterior covariance over every cell (two
# dense 20,301 x 20,301 matrices, 6.6 GB): not run at this size.
"$T" bench missions --planners entropy,mi --scenarios 1,7 \
  --cols 201 --rows 101 --budget 1000 --max-waypoints 200 --out "$OUT/grid_201x101.csv"
python3 "$(dirname "$0")/summarise.py" "$OUT"
