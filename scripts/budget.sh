#!/usr/bin/env bash
# Regenerates docs/budget.md: structure sizes and measured stack (causal-probe budget), and
# instruction counts of one scored action and one control tick (valgrind --tool=callgrind,
# which counts instructions repeatably whatever else the machine is doing).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p causal-probe-sim
bin=target/release/causal-probe
count() { # what reps symbol
  local out; out=$(mktemp)
  valgrind --tool=callgrind --collect-atstart=no --toggle-collect="*workload*$3*" --callgrind-out-file="$out" \
    "$bin" workload "$1" --reps "$2" >/dev/null 2>&1
  local ir; ir=$(callgrind_annotate "$out" | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}')
  rm -f "$out"
  echo $(( ir / $2 ))
}
score=$(count score 20 score_once)
trial=$(count trial 5 trial_once)
cap=$(count kmeans-cap 3 kmeans_cap_once)
tick=$(( trial / 600 ))
{
  echo "# Resource budget of the core"
  echo
  echo "Regenerate with \`scripts/budget.sh\` (sizes: \`causal-probe budget\`, from \`size_of\` at the reference"
  echo "capacities W 3, T 50, N 16, M 60, I 20; stack: measured by painting a thread's stack; instructions:"
  echo "\`valgrind --tool=callgrind\` on the release build, x86-64)."
  echo
  echo "Targets: core RAM <= 32 KiB, stack <= 16 KiB, zero heap."
  echo
  "$bin" budget
  echo
  echo "| work | instructions (x86-64, callgrind) |"
  echo "| --- | --- |"
  echo "| one scored action (k-means, 4 restarts + F1 + silhouette, 16 x 50 x 3) | $score |"
  echo "| one trial of 600 control ticks (IK, speed limiter, command, sensor; kinematic rig) | $trial |"
  echo "| one control tick (the trial / 600) | $tick |"
  echo "| k-means at its work cap (\`kmeans::MAX_LLOYD_WORK\`: 256 Lloyd iterations of 64 x 50 x 3, none stopping early) | $cap |"
  echo
  awk -v s="$score" -v t="$tick" -v c="$cap" 'BEGIN {
    printf "**Estimate, not a measurement:** on a 200 MHz rover-class processor retiring about one\n"
    printf "instruction per cycle, one scored action takes about %.1f ms and one control tick about\n", s / 200e3
    printf "%.1f us, i.e. %.2f%% of the 4.17 ms control period at 240 Hz. A learning iteration of 20\n", t / 200, 100 * t / 200 / 4166.7
    printf "actions adds 20 scored actions (about %.0f ms) to the time the arm spends moving. The x86-64\n", 20 * s / 200e3
    printf "count is only a proxy for another instruction set and FPU.\n"
    printf "The k-means work cap bounds the worst case of one fit at about %.0f ms there.\n", c / 200e3
  }'
  echo
  echo "Zero heap: \`tests/tests/no_heap.rs\` counts allocations during a whole learner run (0). The"
  echo "no_std build: \`nostd-check\` (\`.ci/run\`)."
} > docs/budget.md
cat docs/budget.md
