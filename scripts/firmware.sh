#!/usr/bin/env bash
# The flight firmware on an emulated Cortex-M7 (.ci/run; docs/target.md): builds core/firmware
# for thumbv7em-none-eabihf (the link is the no-panic proof), checks its flash and RAM against
# core/firmware/limits.txt, then runs the learner on the board under qemu-system-arm against the
# simulated plant over the emulated UART and requires the results of `causal-probe run` with the
# same flags, bit for bit: once clean, once with link faults injected at the plant (the counts
# the firmware reports must match the plant's, and the plant's recording holds them), once in
# real time (SysTick paces the ticks), once with a learner stopped on faults, once with the
# host killed mid-run and resumed (target --resume), once with the board reset mid-run (it
# resumes from its checkpoint in storage). Needs qemu-system-arm, the Rust target and binutils' size.
# --build-only stops after the limits; --markdown prints docs/budget.md's target table too.
set -euo pipefail
cd "$(dirname "$0")/.."
t=thumbv7em-none-eabihf
elf=target/firmware/$t/release/causal-probe-firmware
start=$(date +%s)

echo "-- the firmware's lock file agrees with the workspace's on every shared package"
python3 scripts/lock_agree.py Cargo.lock core/firmware/Cargo.lock

echo "-- build for $t (links only if no panic path survives)"
# From its folder, so that its .cargo/config.toml applies (target-cpu=cortex-m7).
if ! (cd core/firmware && cargo build -q --release --locked --target $t --target-dir ../../target/firmware); then
  echo "the firmware does not build, or a panic path is linked (undefined causal_probe_firmware_panic_path_is_linked)" >&2
  exit 1
fi
read -r flash ram < <(size -A "$elf" | awk '
  $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" {f += $2}
  $1 == ".data" {f += $2; r += $2}
  $1 == ".bss" || $1 == ".uninit" {r += $2}
  END {print f + 0, r + 0}')
limit() { awk -v k="$1" '$1 == k {print $2}' core/firmware/limits.txt; }
echo "flash $flash bytes (limit $(limit flash)), RAM $ram bytes static (limit $(limit ram))"
[ "$flash" -le "$(limit flash)" ] || { echo "flash $flash exceeds the limit in core/firmware/limits.txt" >&2; exit 1; }
[ "$ram" -le "$(limit ram)" ] || { echo "RAM $ram exceeds the limit in core/firmware/limits.txt" >&2; exit 1; }
[ "${1:-}" = "--build-only" ] && exit 0

cargo build -q -p causal-probe-sim
bin=target/debug/causal-probe
out=target/firmware/runs
rm -rf "$out"
same() { python3 scripts/same_results.py --except-kinds "$1" "$2"; }

echo "-- a learning run on the board (its first actions the face pushes it builds itself) equals run, bit for bit"
small=(--actions 4 --iterations 3 --envs 8 --first-actions 0 --rescore 0 --heldout 64 --face-pushes)
"$bin" run "${small[@]}" --seeds 1 --out "$out/run" >/dev/null
timeout 1800 "$bin" target "${small[@]}" --out "$out/target" --timeout-s 1500 2>"$out/target.log" | tail -n 4
same "$out/run" "$out/target"
python3 - "$out/target/target.json" "$(limit stack)" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["seeds"][0]
stack, limit = s["stack_bytes"], int(sys.argv[2])
print(f"stack high-water {stack} of {s['stack_size']} bytes (limit {limit})")
sys.exit(0 if stack <= limit else f"the stack's high-water mark {stack} exceeds the limit {limit} in core/firmware/limits.txt")
PY

tiny=(--actions 2 --iterations 2 --envs 4 --first-actions 0 --rescore 0 --heldout 8)
"$bin" run "${tiny[@]}" --seeds 1 --out "$out/run-tiny" >/dev/null
echo "-- link faults at the plant: the run completes with the same results; the counts agree"
timeout 900 "$bin" target "${tiny[@]}" --out "$out/faults" --timeout-s 800 \
  --reply-timeout-ms 200 \
  --link-fault drop_reply=0.0005 --link-fault corrupt_reply=0.0005 --link-fault seed=7 \
  --record "$out/faults-link.mcap" 2>"$out/faults.log" | tail -n 1
python3 scripts/same_results.py --except-kinds --except-faults "$out/run-tiny" "$out/faults"
python3 - "$out/faults/target.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["seeds"][0]
fw, inj = s["firmware_link"], s["plant_injected"]
print(f"plant injected {inj['dropped_replies']} dropped and {inj['corrupted_replies']} corrupted replies; "
      f"the firmware counted {fw['timeouts']} timeouts and {fw['corrupt']} corrupt frames")
ok = inj["dropped_replies"] + inj["corrupted_replies"] > 0 and fw["timeouts"] == inj["dropped_replies"] and fw["corrupt"] == inj["corrupted_replies"]
sys.exit(0 if ok else "the firmware's fault counts do not match the plant's injections")
PY
echo "-- the plant's flight recorder (target --record) holds every frame and fault it counted"
python3 - "$out/faults/target.json" "$out/faults-link.mcap" <<'PY'
import json, sys
sys.path.insert(0, "scripts")
import mcap_read
s = json.load(open(sys.argv[1]))["seeds"][0]
pl, inj = s["plant_link"], s["plant_injected"]
got = {"frames_in": 0, "frames_out": 0, "bytes_in": 0, "bytes_out": 0, "resyncs": 0}
faults, last = 0, 0
for topic, _, t, m in mcap_read.read(sys.argv[2]):
    assert t >= last, "time order"
    last = t
    if topic == "/link/frames":
        d = "in" if m["dir"] == "in" else "out"
        got["frames_" + d] += 1
        got["bytes_" + d] += m["bytes"]
    elif topic == "/link/log":
        got["resyncs"] += m[1].startswith("handshake")
        faults += m[1].startswith("injected:") and "(reply " in m[1]
want = {k: pl[k] for k in got}
print(f"recorded {got['frames_in']} frames in, {got['frames_out']} out, {got['resyncs']} handshakes, {faults} reply faults")
injected = inj["dropped_replies"] + inj["corrupted_replies"] + inj["delayed_replies"]
ok = got == want and faults == injected
sys.exit(0 if ok else f"the recording {got}, {faults} faults differs from the plant's counts {want}, {injected} faults")
PY

echo "-- real time on the board: SysTick paces every tick; the same results, every period on time"
timeout 900 "$bin" target "${tiny[@]}" --realtime --out "$out/realtime" --timeout-s 800 2>"$out/realtime.log" | tail -n 1
same "$out/run-tiny" "$out/realtime"
python3 - "$out/realtime" <<'PY'
import json, sys
doc = json.load(open(f"{sys.argv[1]}/target.json"))
period_ms = 1000 / json.load(open(f"{sys.argv[1]}/results.json"))["scenario"]["trial"]["rate_hz"]
s = doc["seeds"][0]
p, late = s["control_period"], s["late_periods"]
print(f"{p['count']} periods paced by SysTick: mean {p['mean_ms']:.5f} ms, longest {p['max_ms']:.5f} ms, {late} began late")
ok = doc["realtime"] and p["count"] > 0 and late == 0 and abs(p["max_ms"] - period_ms) < 0.01
sys.exit(0 if ok else f"a control period on the board was late or off the {period_ms:.3f} ms period")
PY

echo "-- a learner stopped on faults (a weak arm cannot follow its commands): target reports the stop as run does"
# Uniform actions only: the weak arm can follow the slow face pushes, not the fast random moves.
weak="$out/weak"
mkdir -p "$weak"
sed 's/effort="460"/effort="40"/; s/effort="240"/effort="20"/' assets/arm.urdf >"$weak/arm.urdf"
sed 's#^urdf = .*#urdf = "arm.urdf"#' assets/scenarios/mass.toml >"$weak/weak.toml"
printf '\n[response]\nmax_consecutive_failures = 3\ntrial_retries = 0\n' >>"$weak/weak.toml"
stopped() { # the exit status of a run whose seed stopped early is 3
  local rc=0
  "$@" >"$weak/out.txt" 2>>"$weak/log.txt" || rc=$?
  [ "$rc" -eq 3 ] || { cat "$weak/out.txt"; echo "exit status $rc, not 3 (a seed stopped on faults): $*"; exit 1; }
}
stopped "$bin" run --scenario "$weak/weak.toml" "${tiny[@]}" --no-face-pushes --seeds 1 --out "$weak/run"
stopped timeout 300 "$bin" target --scenario "$weak/weak.toml" "${tiny[@]}" --no-face-pushes --out "$weak/target" --timeout-s 240
grep "stopped on faults" "$weak/out.txt"
python3 scripts/same_results.py --except-kinds --except-failure-text "$weak/run" "$weak/target"

echo "-- the host killed mid-run: target --resume continues the seed from its board's checkpoint"
setsid "$bin" target "${tiny[@]}" --out "$out/killed" --timeout-s 800 --checkpoint-every 16 >/dev/null 2>"$out/killed-1.log" &
victim=$!
# Killed (the emulator and the plant with it) once the board kept its first checkpoint.
for _ in $(seq 3000); do [ -e "$out/killed/sessions/seed-0/nvm.bin" ] && break; sleep 0.1; done
kill -KILL -- "-$victim" 2>/dev/null || true
wait "$victim" 2>/dev/null || true
[ ! -e "$out/killed/results.json" ] || { echo "the run finished before it was killed"; exit 1; }
timeout 900 "$bin" target "${tiny[@]}" --out "$out/killed" --resume --timeout-s 800 --checkpoint-every 16 2>"$out/killed.log" | tail -n 1
same "$out/run-tiny" "$out/killed"
python3 - "$out/killed/target.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["seeds"][0]
print(f"killed after some requests; target --resume resumed after request {s['resumed_after_requests']}")
sys.exit(0 if s["resumed_after_requests"] > 0 else "target --resume did not resume from the board's checkpoint")
PY

echo "-- a board reset mid-run: the firmware resumes from its checkpoint, the same results"
# Reset once the board kept its first checkpoint, whatever this machine's speed.
timeout 900 "$bin" target "${tiny[@]}" --out "$out/reset" --timeout-s 800 --reset-after-checkpoint --checkpoint-every 16 2>"$out/reset.log" | tail -n 1
same "$out/run-tiny" "$out/reset"
python3 - "$out/reset/target.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["seeds"][0]
print(f"{s['resets']} reset; the firmware resumed after request {s['resumed_after_requests']}")
sys.exit(0 if s["resets"] == 1 and s["resumed_after_requests"] > 0 else "the reset did not resume from a checkpoint")
PY
echo "firmware: $(( $(date +%s) - start )) s"
