#!/usr/bin/env bash
# The HIL link's cost, measured (docs/performance.md, "HIL link"): the same small learning run
# (mass, 4 actions x 3 iterations x 8 environments, 8 held-out, 104 trials of 600 ticks)
#   1. in one process, one thread, every rollout in full (`run --no-shortcuts`), pinned to CPU 1;
#   2. over a Unix socket, lock-stepped: the plant pinned to CPU 0, the flight side to CPU 1;
# then, in real time at 240 Hz, a run of 6 trials: the plant's rate and worst lateness.
# Usage: scripts/hil_cost.sh [path/to/causal-probe]   (build it with cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/causal-probe}
tmp=$(mktemp -d)
plant_pid=""
trap '[ -n "$plant_pid" ] && kill "$plant_pid" 2>/dev/null; rm -rf "$tmp"' EXIT
urdf=$(realpath assets/arm.urdf)
learning() { printf '[world]\nurdf = "%s"\n[sensor]\nnoise_sigma = 0.002\n[learning]\n%s\n' "$urdf" "$1"; }
learning $'actions = 4\nfirst_actions = 4\niterations = 3\nenvironments = 8\nheldout_environments = 8' > "$tmp/small.toml"
learning $'actions = 2\nfirst_actions = 2\niterations = 1\nenvironments = 2\nheldout_environments = 2\n[monitor]\nmax_period_ratio = 10.0' > "$tmp/rt.toml"

start_plant() { # scenario, extra flags...
  local s=$1; shift
  taskset -c 0 "$bin" plant --listen "unix:$tmp/p.sock" --scenario "$s" --once "$@" 2> "$tmp/plant.log" &
  plant_pid=$!
  until grep -q "plant: serving" "$tmp/plant.log" 2>/dev/null; do sleep 0.05; done
}
secs() { python3 -c "import sys,time; print(f'{float(sys.argv[1]):.2f}')" "$1"; }
now() { python3 -c 'import time; print(time.monotonic())'; }

t0=$(now)
RAYON_NUM_THREADS=1 taskset -c 1 "$bin" run --scenario "$tmp/small.toml" --no-shortcuts --seeds 1 --out "$tmp/run" > "$tmp/run.txt"
t1=$(now)
start_plant "$tmp/small.toml" --no-shortcuts
t2=$(now)
taskset -c 1 "$bin" flight --link "unix:$tmp/p.sock" --scenario "$tmp/small.toml" --no-shortcuts --seeds 1 --out "$tmp/flight" > "$tmp/flight.txt"
t3=$(now)
wait "$plant_pid" || true
plant_pid=""
python3 - "$tmp/flight.txt" "$(python3 -c "print($t1-$t0)")" "$(python3 -c "print($t3-$t2)")" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
one, hil = float(sys.argv[2]), float(sys.argv[3])
m = re.search(r"link: (\d+) frames out \((\d+) B\), (\d+) in \((\d+) B\)", text)
out_f, out_b, in_f, in_b = map(int, m.groups())
ticks = in_f  # one reply per tick, plus a few per trial for start, presentation and draws
print(f"lock-stepped over a Unix socket: {in_f} round trips in {hil:.2f} s = {in_f / hil:,.0f} round trips/s "
      f"({hil / in_f * 1e6:.1f} µs per tick, plant and flight side on their own cores)")
print(f"bytes per tick: {out_b / ticks:.1f} up (command + tick, {out_f / ticks:.2f} frames), {in_b / ticks:.1f} down (the state)")
print(f"the same run in one process, one thread: {one:.2f} s ({one / in_f * 1e6:.1f} µs per tick); "
      f"over the link: x{hil / one:.2f} the wall time")
PY
start_plant "$tmp/rt.toml" --realtime
taskset -c 1 "$bin" flight --link "unix:$tmp/p.sock" --scenario "$tmp/rt.toml" --seeds 1 --out "$tmp/rt" > "$tmp/rt.txt"
wait "$plant_pid" || true
plant_pid=""
echo "real time: $(grep 'ticks paced' "$tmp/plant.log" | sed 's/^plant: real time: //')"
echo "late ticks logged by the plant: $(grep -c 'late tick' "$tmp/plant.log" || true)"
