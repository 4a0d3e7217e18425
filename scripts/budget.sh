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
s_check=$(count slice-check 100 check_slice_once)
s_seed=$(count slice-seed 100 seed_slice_once)
s_lloyd=$(count slice-lloyd 100 lloyd_slice_once)
s_score=$(count slice-score 100 score_slice_once)
ckpt=$(count checkpoint 20 checkpoint_once)
draw=$(count draw 20 draw_once)
# The C API: the static library linked into the C flight application (text size beside an
# empty C program's, to show what the library adds) and the app's own stack measurement.
cargo rustc -q -p causal-probe-ffi --profile nostd --features panic-handler --crate-type staticlib
gcc -std=c11 -O2 -Icore/ffi/include -o target/nostd/flight_app core/ffi/examples/flight_app.c \
  -lm -x none target/nostd/libcausal_probe_ffi.a -lm -lpthread -Wl,--gc-sections
printf 'int main(void) { return 0; }\n' | gcc -O2 -x c -o target/nostd/empty_app - -Wl,--gc-sections
text_app=$(size -A target/nostd/flight_app | awk '$1 == ".text" {print $2}')
text_empty=$(size -A target/nostd/empty_app | awk '$1 == ".text" {print $2}')
rodata_app=$(size -A target/nostd/flight_app | awk '$1 == ".rodata" {print $2}')
app_out=$(target/nostd/flight_app)
c_stack=$(echo "$app_out" | awk '/stack high-water/ {print $(NF-1)}')
cross=$(scripts/cross_targets.sh --markdown)
# The firmware on the emulated Cortex-M7: its sizes and the figures of a learning run there
# (scripts/firmware.sh runs it; about 5 minutes).
fw_json=target/firmware/runs/target/target.json
[ -f "$fw_json" ] || scripts/firmware.sh
firmware=$(python3 scripts/target_table.py target/firmware/thumbv7em-none-eabihf/release/causal-probe-firmware "$fw_json")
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
  echo "## Bounded calls for a rate group"
  echo
  echo "With \`Learner::receive_trial\` and \`Learner::work\` (C: \`cp_learner_submit_trial\`, then"
  echo "\`cp_learner_work\` while the request is \`CP_REQUEST_WORK\`) an action's scoring runs in slices;"
  echo "each call of the table is one activation of a host's rate group (callgrind, x86-64, 16 series"
  echo "of 50 x 3):"
  echo
  echo "| one call | instructions (x86-64, callgrind) | at 200 MHz, 1 instruction/cycle |"
  echo "| --- | --- | --- |"
  for row in "slice: check (failed-trial scan, input check)|$s_check" "slice: k-means++ seeding of a restart|$s_seed" \
             "slice: one Lloyd iteration (the costliest clustering slice; a restart's final update is one pass less)|$s_lloyd" \
             "slice: F1 + silhouette + reward, and the learner's bookkeeping|$s_score" \
             "\`submit_draw\` of a later iteration: the CEM sampling of 60 actions from normals|$draw" "\`checkpoint\` of the whole learner (CRC-32 included)|$ckpt" \
             "one control tick (above)|$tick"; do
    awk -v name="${row%%|*}" -v ir="${row##*|}" 'BEGIN { printf "| %s | %d | %.0f us (%.1f%% of the 4.17 ms period) |\n", name, ir, ir / 200, 100 * ir / 200 / 4166.7 }'
  done
  echo
  echo "Slices per action: 1 check + per k-means restart 1 seeding, at most \`max_iterations\` (50) Lloyd"
  echo "iterations and 1 final update + 1 score: at most 4 x 52 + 2 = 210 with the default options (at"
  echo "most \`evaluator::MAX_SLICES\` = $(( 64 * 202 + 2 )) at the k-means caps); in the reference run about 18 per"
  echo "action (\`core/ffi/examples/rate_group.cpp\`: 7,200 slices for 400 actions). Per iteration: M actions"
  echo "(M x (N trials + its slices) activations). The checkpoint is the largest single call: a host whose"
  echo "budget is below it runs it in a slower task between requests (the learner does not change between"
  echo "them)."
  echo
  echo "## Through the C API (\`core/ffi\`, x86-64, gcc -O2, \`--gc-sections\`)"
  echo
  echo "| measure | value |"
  echo "| --- | --- |"
  echo "| \`.text\` of the C flight app (\`core/ffi/examples/flight_app.c\` + the library + libm) | $text_app bytes |"
  echo "| \`.text\` of an empty C program, same flags | $text_empty bytes |"
  echo "| \`.rodata\` of the C flight app (includes the blank learner, \`Learner::BLANK\`, copied into the caller's memory by \`cp_learner_init\`/\`_restore\`) | $rodata_app bytes |"
  echo "| stack high-water of the app's learning thread (two learning runs, one restore) | $c_stack bytes |"
  echo
  echo "\`cp_learner_init\` and \`cp_learner_restore\` never hold a learner on the stack: they copy the"
  echo "constant blank learner from read-only data into the caller's memory, set it up in place"
  echo "(\`Learner::reset\`) and decode a checkpoint in place (\`Learner::restore_into\`); before"
  echo "that change the same app peaked at 64,328 bytes (154,216 before restore decoded in place)."
  echo
  echo "## On rover-computer instruction sets"
  echo
  echo "The C API library built for each bare-metal target (\`scripts/cross_targets.sh\`, which also builds"
  echo "the core and the HIL link for them): sections of the library's own object, before the final"
  echo "link's \`--gc-sections\` (an upper bound of what a flight image links of it)."
  echo
  echo "$cross"
  echo
  echo "## On the Cortex-M7 (the firmware, \`mps2-an500\` under \`qemu-system-arm\`)"
  echo
  echo "The learner as bare-metal firmware (\`core/firmware\`, docs/target.md), learning over the"
  echo "board's UART against the simulated plant (4 actions x 3 iterations x 8 environments, 64"
  echo "held-out): flash and RAM of the linked image (\`size -A\`), the painted stack's high-water"
  echo "mark over the whole run, and instructions per call (SysTick under QEMU \`-icount\`, waits for"
  echo "the link excluded), at 300 MHz taken as one instruction per cycle."
  echo
  echo "$firmware"
  echo
  echo "Zero heap: \`tests/tests/no_heap.rs\` counts allocations during a whole learner run (0). The"
  echo "no_std build: the C API library \`core/ffi\` (\`.ci/run\`)."
} > docs/budget.md
cat docs/budget.md
