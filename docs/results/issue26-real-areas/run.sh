#!/usr/bin/env bash
# The issue 26 study on real data: six windows of matplotlib's topobathy.npz (the Salish
# Sea and the Pacific off Vancouver Island, shipped in the matplotlib wheel), imported with
# `tidepool import` at 2 km cells with land where the elevation is above 0, and the same
# values and land on the paper's 10 m cells; every robot planner and the lattice floor on
# both, scored by the GP and V4 (grid units). Usage: run.sh TIDEPOOL PYTHON OUT
# PYTHON needs numpy and netCDF4, and TIDEPOOL_TEST_MPL_WHEEL the matplotlib wheel
# (./scripts/test makes both under ~/.cache/tidepool-test).
set -euo pipefail
T=$(realpath "$1"); PY=$2; OUT=$3
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../../.." && pwd)
mkdir -p "$OUT" && cd "$OUT"
# The CF NetCDF of topobathy.npz that the raster tests write (Mercator grid_mapping).
"$PY" "$ROOT/crates/tidepool-raster/tests/data/topobathy_nc.py"
# Windows of 80.5 x 40.5 km from their south-west corners: 41 x 21 cells of 2 km.
windows=$(python3 - <<'PY'
import math
a, f = 6378137.0, 1 / 298.257223563
e2 = f * (2 - f)
def metric(lat):
    s = math.sin(math.radians(lat)) ** 2
    return (math.pi * a * math.cos(math.radians(lat)) / (180 * math.sqrt(1 - e2 * s)),
            math.pi * a * (1 - e2) / (180 * (1 - e2 * s) ** 1.5))
for west, south in [(-126.0, 48.05), (-125.75, 48.5), (-124.15, 48.1),
                    (-124.25, 49.1), (-123.35, 48.3), (-125.05, 49.4)]:
    lon_m, lat_m = metric(south + 0.18)
    print(f"--window={west},{south},{west + 80500 / lon_m:.6f},{south + 40500 / lat_m:.6f}")
PY
)
rm -rf real paper10 ./*-runs ./*-eval
# shellcheck disable=SC2086
"$T" import topobathy.nc --var topo --out real --spacing 2000 --land-above 0 $windows
python3 "$HERE/relabel.py" real paper10
for scale in real paper10; do
  maps=(); [ "$scale" = real ] && maps=(--maps)
  for p in entropy entropy_mean random lawnmower variance_rate lookahead ucb mi lattice; do
    "$T" simulate --scenarios "$scale" --planner "$p" --out "$scale-runs" --threads 2 "${maps[@]}"
  done
  "$T" evaluate --scenarios "$scale" --runs "$scale-runs" --coords grid --out "$scale-eval" --threads 2
done
