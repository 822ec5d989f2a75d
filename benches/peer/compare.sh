#!/usr/bin/env bash
# Times Tidepool's `reproduce` against the numpy peer on the same work, whole processes,
# alternating, and prints the medians and their ratio.
#
#   benches/peer/compare.sh [TIDEPOOL_BIN] [ROUNDS]
#
# TIDEPOOL_BIN defaults to target/release/tidepool (relative to the repository root), ROUNDS
# to 5. The binary is copied first so that a rebuild during the runs cannot mix versions.
# EXTRA=1 also times `reproduce --threads 1` and `study.py --jobs 2` (one core against one
# core, two against two). PYTHON overrides the interpreter (default python3).
# On a shared machine, MAX_OTHERS=0.3 keeps only rounds in which no run saw other processes
# use more than 0.3 CPU-seconds, repeating rounds (at most MAX_TRIES, default 20 x ROUNDS)
# until ROUNDS clean ones are in.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${1:-$root/target/release/tidepool}"
bin_given="$bin"
rounds="${2:-5}"
python="${PYTHON:-python3}"
extra="${EXTRA:-0}"
max_others="${MAX_OTHERS:-}"
max_tries="${MAX_TRIES:-$((20 * rounds))}"

if [[ ! -x "$bin" ]]; then
    echo "compare.sh: no executable tidepool at $bin (build it with cargo build --release)" >&2
    exit 1
fi
"$python" -c 'import numpy, scipy' 2>/dev/null || {
    echo "compare.sh: $python lacks numpy/scipy (python3 -m pip install numpy scipy)" >&2
    exit 1
}

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cp "$bin" "$tmp/tidepool"
bin="$tmp/tidepool"
"$bin" scenarios --seed 1 --out "$tmp/scenarios" >/dev/null 2>&1

# name -> command
declare -A cmd
names=(rust peer)
cmd[rust]="$bin reproduce --planners entropy,entropy_mean,random --coords deg --no-figures --out $tmp/rust"
cmd[peer]="$python $here/study.py --scenarios $tmp/scenarios --out $tmp/peer"
if [[ "$extra" == 1 ]]; then
    names+=(rust_1thread peer_jobs2)
    cmd[rust_1thread]="${cmd[rust]} --threads 1"
    cmd[peer_jobs2]="${cmd[peer]} --jobs 2"
fi

echo "tidepool: $bin_given (sha256 $(sha256sum "$bin" | cut -c1-16), built $(date -r "$bin_given" "+%F %T")), $(nproc) cores, $("$python" -c 'import sys, numpy, scipy; print("python", sys.version.split()[0], "numpy", numpy.__version__, "scipy", scipy.__version__)')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"

now() { date +%s.%N; }
# CPU-seconds used by the whole machine (user, nice, system, irq, softirq; USER_HZ = 100).
machine_cpu() { awk '/^cpu / { printf "%.2f", ($2 + $3 + $4 + $7 + $8) / 100 }' /proc/stat; }
# CPU-seconds of this shell's finished children (user + system), from `times` (run in this
# shell, not in a $(...) subshell, which has children of its own).
children_cpu() {
    times >"$tmp/times"
    awk 'NR == 2 {
        s = 0
        for (i = 1; i <= 2; i++) { split($i, p, "m"); sub("s", "", p[2]); s += p[1] * 60 + p[2] }
        printf "%.2f", s }' "$tmp/times"
}
declare -A times
# One untimed warm-up of each (page cache, first-run costs), then ROUNDS alternating rounds.
# Each run also shows the CPU time other processes took meanwhile ("others"): more than a
# few tenths of a second means the machine was shared and that run's time is suspect.
for n in "${names[@]}"; do ${cmd[$n]} >/dev/null 2>&1; done
kept=0
tries=0
while ((kept < rounds)); do
    if ((tries == max_tries)); then
        echo "compare.sh: only $kept clean rounds in $tries tries (MAX_OTHERS=$max_others)" >&2
        ((kept > 0)) || exit 1
        break
    fi
    tries=$((tries + 1))
    line="round $tries:"
    clean=1
    declare -A got=()
    for n in "${names[@]}"; do
        m0=$(machine_cpu)
        children_cpu >"$tmp/c0"
        t0=$(now)
        ${cmd[$n]} >"$tmp/$n.out" 2>"$tmp/$n.err"
        t1=$(now)
        children_cpu >"$tmp/c1"
        m1=$(machine_cpu)
        c0=$(<"$tmp/c0")
        c1=$(<"$tmp/c1")
        t=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')
        o=$(awk -v m0="$m0" -v m1="$m1" -v c0="$c0" -v c1="$c1" \
            'BEGIN { o = (m1 - m0) - (c1 - c0); printf "%.2f", o < 0 ? 0 : o }')
        if [[ -n "$max_others" ]] && awk -v o="$o" -v m="$max_others" 'BEGIN { exit !(o > m) }'; then
            clean=0
        fi
        got[$n]="$t"
        line="$line  $n $t s (others $o)"
    done
    if ((clean)); then
        kept=$((kept + 1))
        for n in "${names[@]}"; do times[$n]="${times[$n]:-} ${got[$n]}"; done
    else
        line="$line  -- discarded"
    fi
    echo "$line"
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"

median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{ v[NR] = $1 } END { if (NR % 2) print v[(NR + 1) / 2]; else printf "%.3f\n", (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
declare -A med
for n in "${names[@]}"; do
    med[$n]=$(echo "${times[$n]}" | median)
    printf '%-13s median %6.3f s  (%s )\n' "$n" "${med[$n]}" "${times[$n]}"
done
awk -v r="${med[rust]}" -v p="${med[peer]}" \
    'BEGIN { printf "ratio peer / rust (medians): %.2fx\n", p / r }'
if [[ "$extra" == 1 ]]; then
    awk -v r="${med[rust_1thread]}" -v p="${med[peer]}" -v r2="${med[rust]}" -v p2="${med[peer_jobs2]}" \
        'BEGIN { printf "one core each (peer / rust --threads 1): %.2fx; two each (peer --jobs 2 / rust): %.2fx\n", p / r, p2 / r2 }'
fi
# The work done, from the last runs: Table 1 of each side and the fits.
echo
echo "rust, last run:"
sed -n '1,9p' "$tmp/rust/results/table1.txt"
"$python" - "$tmp/rust/manifest.json" <<'EOF'
import json, sys
m = json.load(open(sys.argv[1]))
f, e = m["planner_gp_fits"], m["planner_lml_evaluations"]
print(f"planner GP fits {f}, LML evaluations {e} ({e / f:.2f} per fit)")
EOF
echo "peer, last run:"
sed -n '1,9p;/planner GP fits/,$p' "$tmp/peer.out"
