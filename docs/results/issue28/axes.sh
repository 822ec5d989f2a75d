#!/usr/bin/env bash
# Issue 28, the posterior factor by the grid's axes (gp/axes.rs): whole missions per planner
# (scenario 1, a GP draw, and 7, a mixture) at the paper's grid and two larger areas, one
# process per mission (`tidepool bench missions`: seconds per mission, peak memory).
# Usage: axes.sh TIDEPOOL OUT   (a release build: cargo build --release -p tidepool)
set -euo pipefail
T=$(realpath "$1"); OUT=$2
mkdir -p "$OUT"
big=(--cols 201 --rows 101 --budget 1000 --max-waypoints 200)
"$T" bench missions --planners entropy,variance_rate,mi,ucb --scenarios 1,7 \
  --out "$OUT/axes_41x21.csv"
"$T" bench missions --planners entropy,variance_rate,mi,ucb --scenarios 1,7 \
  --cols 101 --rows 51 --budget 500 --max-waypoints 100 --out "$OUT/axes_101x51.csv"
"$T" bench missions --planners entropy,mi,ucb --scenarios 1,7 "${big[@]}" \
  --out "$OUT/axes_201x101.csv"
"$T" bench missions --planners variance_rate --scenarios 1,7 "${big[@]}" --segment-cap 4 \
  --out "$OUT/axes_201x101_c4.csv"
"$T" bench missions --planners entropy,mi,ucb --scenarios 1,7 "${big[@]}" --refit-every 10 \
  --out "$OUT/axes_201x101_k10.csv"
"$T" bench missions --planners variance_rate --scenarios 1,7 "${big[@]}" --segment-cap 4 \
  --refit-every 10 --out "$OUT/axes_201x101_c4_k10.csv"
