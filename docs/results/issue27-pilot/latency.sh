#!/usr/bin/env bash
# The pilot's answer times (issue 27): for each of the paper's 12 scenarios (seed 1), a
# `tidepool pilot --planner mi` on the paper's grid (budget 190, 40 waypoints) driven to
# the end by `tidepool vehicle` (1.5 m/s, a row every 2 s, 1 m of position noise, 0.05 of
# sensor noise) over loopback; every answer's time from sending its batch to reading the
# answer (a planner decision, a SQLite commit, the mission's files). Writes latency.csv
# (scenario, seq, seconds), summary.json and latency.svg into OUT.
# Usage: latency.sh TIDEPOOL OUT
set -euo pipefail
T=$(realpath "$1"); OUT=$2
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT" && cd "$OUT"
rm -rf area missions ./*.part.csv
"$T" scenarios --seed 1 --out area > /dev/null
port=8790
for k in $(seq -w 1 12); do
    n=$((10#$k))
    "$T" pilot --state "missions/$k" --area area --scenario "$n" --planner mi \
        --listen "127.0.0.1:$port" > "missions.$k.addr" 2> /dev/null &
    pid=$!
    while [ ! -s "missions.$k.addr" ]; do sleep 0.1; done
    "$T" vehicle --pilot "127.0.0.1:$port" --token "missions/$k/token" \
        --truth "area/scenario_$k.csv" --speed 1.5 --rate 0.5 --position-noise 1 \
        --sensor-noise 0.05 --seed "$n" --latency "$k.part.csv" 2>&1 | tail -n 1
    kill "$pid"; wait "$pid" 2> /dev/null || true
    rm -f "missions.$k.addr"
done
python3 "$HERE/summarise.py" .
