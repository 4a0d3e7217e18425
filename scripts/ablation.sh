#!/usr/bin/env bash
# Ablation of the learner options beyond the paper, on held-out scores (docs/results.md): each
# option alone on the paper's method and removed from the default profile, the default sensor
# (0.5 mm noise, 1 mm rounding) and 256 held-out objects throughout.
# Usage: scripts/ablation.sh [case] [actions] [seeds] [variant ...]   (default: mass 10 16, all)
# BIN=path uses an already built program instead of building target/release/causal-probe.
# Re-running resumes: the seeds a variant's folder already holds are kept (--resume).
set -euo pipefail
cd "$(dirname "$0")/.."
case=${1:-mass}; actions=${2:-10}; seeds=${3:-16}; shift $(( $# < 3 ? $# : 3 ))
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p causal-probe-sim
  BIN=target/release/causal-probe
fi
# The paper's method: every option beyond it off (the scenario file's sensor kept).
PAPER=(--no-keep-best --no-hold-uninformative --first-actions 0 --rescore 0 --stiff --no-face-pushes)
declare -A FLAGS=(
  [paper]="${PAPER[*]}"
  [keep-best]="--keep-best --no-hold-uninformative --first-actions 0 --rescore 0 --stiff --no-face-pushes"
  [hold]="--no-keep-best --hold-uninformative --first-actions 0 --rescore 0 --stiff --no-face-pushes"
  [first-40]="--no-keep-best --no-hold-uninformative --first-actions 40 --rescore 0 --stiff --no-face-pushes"
  [lead]="--no-keep-best --no-hold-uninformative --first-actions 0 --rescore 0 --search-lead --no-face-pushes"
  [rescore-2]="--no-keep-best --no-hold-uninformative --first-actions 0 --rescore 2 --stiff --no-face-pushes"
  [face]="--no-keep-best --no-hold-uninformative --first-actions 0 --rescore 0 --stiff --face-pushes"
  [default]=""
  [no-keep-best]="--no-keep-best"
  [no-hold]="--no-hold-uninformative"
  [no-first-40]="--first-actions 0"
  [no-lead]="--stiff"
  [no-face]="--no-face-pushes"
  [default-rescore-2]="--rescore 2"
)
ORDER=(paper keep-best hold first-40 lead rescore-2 face default no-keep-best no-hold no-first-40 no-lead no-face)
[ $# -gt 0 ] && ORDER=("$@")
for name in "${ORDER[@]}"; do
  [ -n "${FLAGS[$name]+x}" ] || { echo "scripts/ablation.sh: no variant '$name' (${!FLAGS[*]})" >&2; exit 2; }
  echo "== $case $actions $name"
  # shellcheck disable=SC2086  # the flags are words
  "$BIN" run --case "$case" --actions "$actions" --seeds "$seeds" --resume \
    --out "out/ablation/$case-$actions-$name" ${FLAGS[$name]} | grep -E "^mean|rollouts in"
done
