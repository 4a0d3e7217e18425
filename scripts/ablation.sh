#!/usr/bin/env bash
# Ablation of the learner options beyond the paper, on held-out scores (docs/results.md).
# Usage: scripts/ablation.sh [case] [actions] [seeds]   (default: mass 10 8)
set -euo pipefail
cd "$(dirname "$0")/.."
case=${1:-mass}; actions=${2:-10}; seeds=${3:-8}
bin=target/release/causal-probe
cargo build --release -q -p causal-probe-sim
run() {
  local name=$1; shift
  echo "== $name"
  $bin run --case "$case" --actions "$actions" --seeds "$seeds" --out "out/ablation/$case-$actions-$name" \
    --keep-best false --hold-uninformative false --first-actions 0 "$@" | grep -E "^mean|rollouts in"
}
run paper
run keep-best --keep-best true
run hold --hold-uninformative true
run first-40 --first-actions 40
run all --keep-best true --hold-uninformative true --first-actions 40
