#!/usr/bin/env bash
# Both cores (docs/performance.md, "Both cores"): the same learning run and the same
# reproduction rows on 1 thread and on 2 (RAYON_NUM_THREADS), alternating, ROUNDS times;
# rollouts/s on 2 threads over 1 thread within each round, and the results of the two thread
# counts compared bit for bit (scripts/same_results.py).
#   run: `causal-probe run --case CASE --actions 10 --seeds 2` (the default profile).
#   reproduce: `causal-probe reproduce --seeds 2 --cases CASE --actions 10 --profiles default`.
# Usage: scripts/scaling.sh [ROUNDS] [CASE] [path/to/causal-probe]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-2}
case=${2:-mass}
bin=${3:-target/release/causal-probe}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
seconds() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.2f}')" "$@"; }
now() { date +%s.%N; }
echo "| round | command | 1 thread | 2 threads | 2 over 1 |"
echo "| --- | --- | --- | --- | --- |"
for r in $(seq 1 "$rounds"); do
  declare -A run_rate=() rep_s=()
  for t in 1 2; do
    line=$(RAYON_NUM_THREADS=$t "$bin" run --case "$case" --actions 10 --seeds 2 --out "$tmp/run$t-$r" | grep "rollouts in")
    run_rate[$t]=$(echo "$line" | sed -E 's/.*\(([0-9.]+) rollouts\/s\).*/\1/')
    t0=$(now)
    RAYON_NUM_THREADS=$t "$bin" reproduce --seeds 2 --cases "$case" --actions 10 --profiles default --out "$tmp/rep$t-$r" > /dev/null
    rep_s[$t]=$(seconds "$t0" "$(now)")
  done
  python3 - "$r" "$case" "${run_rate[1]}" "${run_rate[2]}" "${rep_s[1]}" "${rep_s[2]}" <<'PY'
import sys
r, case, a, b, s1, s2 = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:])
print(f"| {r} | run --case {case} --actions 10 --seeds 2 | {a:.0f} rollouts/s | {b:.0f} rollouts/s | x{b / a:.2f} |")
print(f"| {r} | reproduce --seeds 2 --cases {case} --actions 10 | {s1:.1f} s | {s2:.1f} s | x{s1 / s2:.2f} |")
PY
  python3 scripts/same_results.py "$tmp/run1-$r" "$tmp/run2-$r" > /dev/null
  for d in "$tmp"/rep1-"$r"/*/; do
    python3 scripts/same_results.py "$d" "$tmp/rep2-$r/$(basename "$d")" > /dev/null
  done
done
echo "results on 1 and 2 threads: the same, bit for bit (scripts/same_results.py, every round)"
