#!/usr/bin/env bash
# Rollouts per core, side by side with MuJoCo (docs/performance.md, "Against MuJoCo"): the
# rapier bench and MuJoCo's C-level rollouts of the same scene, alternating, each pinned to
# the same core, ROUNDS times; ratios within a round (the machine is shared and noisy).
#   causal-probe: `bench --rollouts 64`, with `--physics accurate` (rapier's 4 solver iterations) and `--physics fast` (the default) (random actions, about 25% touch the cube) and the
#   same bench's `--learned` figures: full rollouts of learned actions (they touch the cube), in
#   16 environments each, one thread, one by one on the mass case; and the same actions run as
#   the learner runs them, in batches of 16 on their own case with the exact shortcuts
#   (untouched rollouts, branching at the first touch), one thread. Give MuJoCo's version beside every ratio (4.1 runs this
#   scene x1.22 faster than 4.0, 4.2 x1.35-1.42: docs/performance.md).
#   MuJoCo: the yardstick's `bench.py bench --xml scene_pairs.xml` (Newton, elliptic cones,
#   1/240 s, closed-form IK, controls precomputed, `mujoco.rollout`, one thread).
# Usage: MUJOCO_ANCHOR=DIR scripts/speed_side_by_side.sh [ROUNDS] [path/to/causal-probe]
#   DIR holds bench.py, scene_pairs.xml and a venv .venv with mujoco and numpy (its README says
#   how to make one); without MUJOCO_ANCHOR, or without its venv, the MuJoCo half is skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-3}
bin=${2:-target/release/causal-probe}
cpu=${CPU:-1}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mj=""
if [ -n "${MUJOCO_ANCHOR:-}" ] && [ -x "$MUJOCO_ANCHOR/.venv/bin/python" ]; then
  mj=$MUJOCO_ANCHOR
else
  echo "MuJoCo half skipped (set MUJOCO_ANCHOR to the yardstick's folder, with its .venv)"
fi
# Learned actions to time: two short learning runs (mass and friction, 10 actions x 4
# iterations, 16 seeds each: 32 actions, 512 rollouts; 2 seeds, 32 rollouts, moved the rate by
# 30% from one learning run to the next).
for c in mass friction; do
  "$bin" run --case "$c" --actions 10 --iterations 4 --seeds 16 --out "$tmp/learned/$c" > /dev/null 2>&1
done
rate() { sed -E 's/.*, ([0-9.]+) rollouts\/s.*/\1/'; }
ratio() { python3 -c "print(f'x{$1 / $2:.2f}')"; }
declare -A random_rate learned_rate batched_rate
for r in $(seq "$rounds"); do
  line="round $r:"
  for physics in accurate fast; do
    ours=$(RAYON_NUM_THREADS=1 taskset -c "$cpu" "$bin" bench --physics "$physics" --rollouts 64 --learned "$tmp/learned/mass/results.json" "$tmp/learned/friction/results.json")
    random=$(grep 'single thread' <<<"$ours" | awk '{print $3}')
    learned=$(grep 'learned actions' <<<"$ours" | rate)
    batched=$(grep 'learned, batched' <<<"$ours" | sed -E 's/.*batched: +([0-9.]+) rollouts\/s.*/\1/')
    random_rate[$physics]=$random; learned_rate[$physics]=$learned; batched_rate[$physics]=$batched
    line="$line causal-probe --physics $physics $random rollouts/s per core (random actions), $learned (learned actions, touching), $batched (learned, batched with the shortcuts);"
  done
  if [ -n "$mj" ]; then
    theirs=$(cd "$mj" && taskset -c "$cpu" .venv/bin/python bench.py bench --xml scene_pairs.xml --loop-rollouts 0 --threads 1 --repeat 1 2>&1 | grep 'mujoco.rollout, nthread=1')
    mjrate=$(sed -E 's/.*-> ([0-9.]+) rollouts\/s.*/\1/' <<<"$theirs")
    line="$line MuJoCo $mjrate. MuJoCo / causal-probe, learned: $(ratio "$mjrate" "${learned_rate[accurate]}") accurate, $(ratio "$mjrate" "${learned_rate[fast]}") fast; learned, batched: $(ratio "$mjrate" "${batched_rate[accurate]}"), $(ratio "$mjrate" "${batched_rate[fast]}"); random: $(ratio "$mjrate" "${random_rate[accurate]}"), $(ratio "$mjrate" "${random_rate[fast]}")"
  fi
  echo "$line"
done
