#!/usr/bin/env bash
# The HIL link's cost, measured (docs/performance.md, "HIL link"): the same small learning run
# (mass, 4 actions x 3 iterations x 8 environments, 8 held-out, 104 trials of 600 ticks)
#   1. in one process, one thread, every rollout in full (`run --no-shortcuts`), pinned to CPU 1;
#   2. over a Unix socket, lock-stepped: the flight side pinned to CPU 1, the plant to CPU 0, then
#      both on CPU 1;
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

start_plant() { # cpu, scenario, extra flags...
  local cpu=$1 s=$2; shift 2
  taskset -c "$cpu" "$bin" plant --listen "unix:$tmp/p.sock" --scenario "$s" --once "$@" 2> "$tmp/plant.log" &
  plant_pid=$!
  until grep -q "plant: serving" "$tmp/plant.log" 2>/dev/null; do sleep 0.05; done
}
secs() { python3 -c "import sys,time; print(f'{float(sys.argv[1]):.2f}')" "$1"; }
now() { python3 -c 'import time; print(time.monotonic())'; }

t0=$(now)
RAYON_NUM_THREADS=1 taskset -c 1 "$bin" run --scenario "$tmp/small.toml" --no-shortcuts --seeds 1 --out "$tmp/run" > "$tmp/run.txt"
t1=$(now)
lockstep() { # plant's cpu: runs the flight side on cpu 1, prints its wall time
  start_plant "$1" "$tmp/small.toml" --no-shortcuts
  local a b
  a=$(now)
  taskset -c 1 "$bin" flight --link "unix:$tmp/p.sock" --scenario "$tmp/small.toml" --no-shortcuts --seeds 1 --out "$tmp/flight" > "$tmp/flight.txt" 2> "$tmp/flight.err"
  b=$(now)
  wait "$plant_pid" || true
  plant_pid=""
  python3 -c "print($b-$a)"
}
apart=$(lockstep 0)
together=$(lockstep 1)
python3 - "$tmp/flight.txt" "$(python3 -c "print($t1-$t0)")" "$apart" "$together" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
one, apart, together = map(float, sys.argv[2:5])
m = re.search(r"link: (\d+) frames out \((\d+) B\), (\d+) in \((\d+) B\)", text)
out_f, out_b, in_f, in_b = map(int, m.groups())
print(f"{in_f} round trips (one per tick, plus a few per trial for its start, presentation and draws)")
print(f"bytes per tick: {out_b / in_f:.1f} up (command + tick: {out_f / in_f:.2f} frames), {in_b / in_f:.1f} down (the state)")
print(f"in one process, one thread:              {one:6.2f} s  {one / in_f * 1e6:6.1f} us per tick")
for name, t in (("plant and flight side on two cores", apart), ("plant and flight side on one core", together)):
    print(f"lock-stepped over a Unix socket, {name}: {t:6.2f} s  {t / in_f * 1e6:6.1f} us per tick, "
          f"{in_f / t:,.0f} round trips/s, x{t / one:.2f} the wall time in one process")
PY
start_plant 0 "$tmp/rt.toml" --realtime
taskset -c 1 "$bin" flight --link "unix:$tmp/p.sock" --scenario "$tmp/rt.toml" --seeds 1 --out "$tmp/rt" > "$tmp/rt.txt" 2> "$tmp/rt.err"
wait "$plant_pid" || true
plant_pid=""
echo "real time: $(grep 'ticks paced' "$tmp/plant.log" | sed 's/^plant: real time: //')"
echo "late ticks logged by the plant: $(grep -c 'late tick' "$tmp/plant.log" || true)"
