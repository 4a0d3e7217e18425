#!/usr/bin/env bash
# Ablation of the learner options beyond the paper, on held-out scores (docs/results.md).
# Usage: scripts/ablation.sh [case] [actions] [seeds]   (default: mass 10 8)
# BIN=path uses an already built program instead of building target/release/causal-probe.
set -euo pipefail
cd "$(dirname "$0")/.."
case=${1:-mass}; actions=${2:-10}; seeds=${3:-8}
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p causal-probe-sim
  BIN=target/release/causal-probe
fi
# Every run starts from the paper's method (1 mm sensor) and switches options on.
run() {
  local name=$1; shift
  echo "== $name"
  local kb=--no-keep-best hu=--no-hold-uninformative
  [ "${KB:-false}" = true ] && kb=--keep-best
  [ "${HU:-false}" = true ] && hu=--hold-uninformative
  "$BIN" run --case "$case" --actions "$actions" --seeds "$seeds" --out "out/ablation/$case-$actions-$name" \
    "$kb" "$hu" --first-actions "${FA:-0}" --rescore "${RS:-0}" | grep -E "^mean|rollouts in"
}
[ "${SKIP_PAPER:-0}" = 1 ] || run paper
KB=true run keep-best
HU=true run hold
FA=40 run first-40
RS=2 run rescore-2
KB=true HU=true FA=40 run all
KB=true HU=true FA=40 RS=2 run all-rescore-2
