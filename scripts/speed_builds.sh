#!/usr/bin/env bash
# Why two side-by-side measurements differ (docs/performance.md, "Two measurements"): two
# builds of causal-probe, each timed on its own learned actions and on the other's, and MuJoCo
# at several versions, alternating in one script, each pinned to the same core, ROUNDS times.
#   causal-probe: `bench --rollouts 32 --learned MASS FRICTION` (fast physics, full rollouts of
#   the 32 learned actions of two short learning runs, 16 environments each: 512 rollouts, one
#   thread); each build learns its actions with `run --case C --actions 10 --iterations 4
#   --seeds 16` for mass and friction (a build that cannot read the other's results.json
#   prints n/a).
#   MuJoCo: the yardstick's `bench.py bench --xml scene_pairs.xml`, one run per venv given.
# Usage: MUJOCO_ANCHOR=DIR scripts/speed_builds.sh ROUNDS OLD_BIN NEW_BIN [VENV...]
#   DIR holds bench.py and scene_pairs.xml; each VENV is a virtualenv folder inside DIR with
#   one mujoco version (`python3 -m venv DIR/.venv-4.0.0 && DIR/.venv-4.0.0/bin/pip install
#   mujoco==4.0.0 numpy`).
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=$1 old=$2 new=$3
shift 3
cpu=${CPU:-1}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for b in old new; do
  for c in mass friction; do
    "${!b}" run --case "$c" --actions 10 --iterations 4 --seeds 16 --out "$tmp/$b/$c" > /dev/null 2>&1
  done
done
rate() { sed -E 's/.*, ([0-9.]+) rollouts\/s.*/\1/'; }
for r in $(seq "$rounds"); do
  line="round $r:"
  for b in old new; do
    for a in old new; do
      got=$(taskset -c "$cpu" "${!b}" bench --rollouts 32 --learned "$tmp/$a/mass/results.json" "$tmp/$a/friction/results.json" 2>&1 | grep 'learned actions' | rate || true)
      line="$line $b build on $a actions ${got:-n/a};"
    done
  done
  for v in "$@"; do
    mj=$(cd "$MUJOCO_ANCHOR" && taskset -c "$cpu" "$v/bin/python" bench.py bench --xml scene_pairs.xml --loop-rollouts 0 --threads 1 --repeat 1 2>&1 |
      grep 'mujoco.rollout, nthread=1' | sed -E 's/.*-> ([0-9.]+) rollouts\/s.*/\1/')
    line="$line MuJoCo $("$MUJOCO_ANCHOR/$v/bin/python" -c 'import mujoco; print(mujoco.__version__)') $mj;"
  done
  echo "$line"
done
