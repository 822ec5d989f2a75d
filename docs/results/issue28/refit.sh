#!/usr/bin/env bash
# The RMSE effect of --refit-every k (the planner GP optimised every k waypoints, its
# hyperparameters held in between) against the paper's protocol, on the same fields, at
# three grid sizes; and the seconds it saves at 201 x 101 (bench missions).
# Usage: refit.sh TIDEPOOL OUT   (a release build: cargo build --release -p tidepool)
set -euo pipefail
T=$(realpath "$1"); OUT=$(realpath -m "$2"); HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
for g in 41x21 101x51 201x101; do
  "$T" sweep --plan "$HERE/refit_$g.toml" --out "$OUT/sweep_$g"
  (cd "$OUT" && python3 "$HERE/variants.py" "sweep_$g" "$g" refit)
done
for k in 5 10; do
  "$T" bench missions --planners mi,entropy,ucb --scenarios 1,7 --cols 201 --rows 101 \
    --budget 1000 --max-waypoints 200 --refit-every "$k" --out "$OUT/refit${k}_201x101.csv"
done
