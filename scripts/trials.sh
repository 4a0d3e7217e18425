#!/usr/bin/env bash
# Trials to solution (docs/results.md): held-out R of the default profile's learner against the
# trials one learning run uses, at the default budget cut after 1-20 iterations and at budgets of
# about 1,000 trials. Each run goes to out/trials/<case>-<actions>-e<envs>f<first>i<iterations>/,
# which `scripts/results.py collect out/trials` reads; a folder with a results.json is skipped.
# Usage: scripts/trials.sh [case] [seeds]   (default: mass 16)
# Every budget runs with --face-pushes, into <case>-<actions>-e<envs>f<first>i<iterations>-face/;
# NOFACE=1 runs them with --no-face-pushes instead, into the folders without -face.
# BIN=path uses an already built program instead of building target/release/causal-probe.
set -euo pipefail
cd "$(dirname "$0")/.."
case=${1:-mass}; seeds=${2:-16}
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p causal-probe-sim
  BIN=target/release/causal-probe
fi
# run ENVIRONMENTS ACTIONS FIRST_ACTIONS ITERATIONS
run() {
  local face=--face-pushes suffix=-face
  [ -n "${NOFACE:-}" ] && face=--no-face-pushes suffix=
  local out="out/trials/$case-$2-e$1f$3i$4$suffix"
  [ -f "$out/results.json" ] && return
  echo "== $out"
  "$BIN" run --case "$case" --seeds "$seeds" --envs "$1" --actions "$2" --first-actions "$3" \
    --iterations "$4" "$face" --out "$out" | grep -E "^mean|rollouts in"
}
for it in 1 2 3 5 8 12 20; do run 16 10 40 "$it"; done
run 16 10 10 6
run 8 10 20 10
for it in 3 5 8 14; do run 8 6 24 "$it"; done
run 12 8 16 9
run 16 6 18 8
