#!/usr/bin/env bash
# mi and entropy with land: two windows of matplotlib's topobathy (the CF NetCDF the raster
# tests write) imported at 101 x 51 cells of 1 km, land where the elevation is above 0
# (2,040 and 2,744 land cells of 5,151). Usage: land.sh TIDEPOOL PYTHON OUT
# PYTHON needs numpy and netCDF4, and TIDEPOOL_TEST_MPL_WHEEL the matplotlib wheel
# (./scripts/test makes both under ~/.cache/tidepool-test).
set -euo pipefail
T=$(realpath "$1"); PY=$2; OUT=$3
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
mkdir -p "$OUT" && cd "$OUT"
"$PY" "$ROOT/crates/tidepool-raster/tests/data/topobathy_nc.py"
rm -rf real
"$T" import topobathy.nc --var topo --out real --spacing 1000 --land-above 0 \
  --window=-125.75,48.5,-124.383889,48.954118 --window=-124.25,48.6,-122.881172,49.054110
"$T" bench missions --from real --planners entropy,mi --scenarios 1,2 \
  --budget 500 --max-waypoints 100 --out "$OUT/land_101x51.csv"
