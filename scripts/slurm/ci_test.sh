#!/usr/bin/env bash
# X-5 (docs/requirements.md): brings up a single-node Slurm of its own (munged, slurmctld,
# slurmd in the foreground, every file under one scratch folder, private munge socket, no
# systemd), runs a tiny reproduction once in one process and once as a job array of 4 shards
# merged by a dependent job (scripts/slurm/submit.sh), compares the two by X-3's rule
# (scripts/slurm/compare.py), and stops exactly the daemons it started. Needs root and the
# Debian packages slurmctld slurmd slurm-client munge (.ci/run installs them).
# The program: $CAUSAL_PROBE, else the debug build (built here if needed).
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$PWD
now() { echo $(($(date +%s%N) / 1000000)); } # ms
since() { local d=$(($(now) - $1)); printf '%d.%d' $((d / 1000)) $((d % 1000 / 100)); } # s since $1
t0=$(now)
flags=(--cases mass,friction --profiles default --actions 4 --iterations 2 --seeds 3)
shards=4

for tool in munged mungekey slurmctld slurmd sbatch squeue sinfo python3; do
  command -v "$tool" >/dev/null || { echo "ci_test.sh: $tool is missing (apt-get install slurmctld slurmd slurm-client munge)" >&2; exit 1; }
done
if [ -z "${CAUSAL_PROBE:-}" ]; then
  cargo build -q -p causal-probe-sim --bin causal-probe
  CAUSAL_PROBE=$repo/target/debug/causal-probe
fi
export CAUSAL_PROBE

scratch=$(mktemp -d /tmp/causal-probe-slurm.XXXXXX)
chmod 755 "$scratch" # munged refuses a socket folder whose parent is not 755
mkdir -p "$scratch"/{munge,state,spool,log,run}
chmod 755 "$scratch/munge"
pids=()
stop() {
  local rc=$? p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 100); do
      # gone, or a zombie (counts as stopped)
      [ -e "/proc/$p" ] && [ "$(awk '{print $3}' "/proc/$p/stat" 2>/dev/null)" != Z ] || break
      sleep 0.05
    done
    if [ -e "/proc/$p" ] && [ "$(awk '{print $3}' "/proc/$p/stat" 2>/dev/null)" != Z ]; then
      echo "ci_test.sh: daemon $p did not stop on SIGTERM" >&2
      rc=1
    fi
    wait "$p" 2>/dev/null || true
  done
  if [ "$rc" -ne 0 ]; then
    echo "ci_test.sh: failed; logs:" >&2
    tail -n 20 "$scratch"/log/* "$scratch"/work/logs/* 2>/dev/null >&2 || true
  fi
  [ -n "${KEEP_SCRATCH:-}" ] || rm -rf "$scratch"
  exit "$rc"
}
trap stop EXIT

# munge, on a private socket.
mungekey -c -k "$scratch/munge/munge.key"
munged -F --key-file="$scratch/munge/munge.key" --socket="$scratch/munge/munge.socket.2" \
  --pid-file="$scratch/run/munged.pid" --log-file="$scratch/log/munged.log" \
  --seed-file="$scratch/munge/munged.seed" >"$scratch/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$scratch/munge/munge.socket.2" ] && break; sleep 0.05; done
[ -S "$scratch/munge/munge.socket.2" ] || { echo "ci_test.sh: munged did not start" >&2; exit 1; }

# Slurm: one node, this machine.
node=$(slurmd -C | head -n1)
host=$(echo "$node" | sed -n 's/^NodeName=\([^ ]*\).*/\1/p')
cat > "$scratch/slurm.conf" <<CONF
ClusterName=causal-probe-ci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$scratch/munge/munge.socket.2
StateSaveLocation=$scratch/state
SlurmdSpoolDir=$scratch/spool
SlurmctldPidFile=$scratch/run/slurmctld.pid
SlurmdPidFile=$scratch/run/slurmd.pid
SlurmctldLogFile=$scratch/log/slurmctld.log
SlurmdLogFile=$scratch/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MailProg=/bin/true
ReturnToService=2
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$scratch/slurm.conf
slurmctld -D -f "$SLURM_CONF" >"$scratch/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >"$scratch/log/slurmd.out" 2>&1 &
pids+=($!)
up=$(now)
until [ "$(sinfo -h -n "$host" -o %T 2>/dev/null)" = idle ]; do
  [ $(($(now) - up)) -lt 30000 ] || { echo "ci_test.sh: the node did not become idle in 30 s" >&2; exit 1; }
  sleep 0.1
done
echo "ci_test.sh: single-node Slurm up in $(since "$up") s ($host)"

# The same reproduction in one process...
single=$(now)
"$CAUSAL_PROBE" reproduce "${flags[@]}" --out "$scratch/single" >"$scratch/log/single.out" 2>&1
echo "ci_test.sh: single process: $(since "$single") s"

# ... and as a job array of shards and a dependent merge, submitted as documented.
array=$(now)
read -r array_job merge_job < <(scripts/slurm/submit.sh "$shards" "$scratch/work" "${flags[@]}")
while [ -n "$(squeue -h -j "$array_job,$merge_job" 2>/dev/null)" ]; do
  [ $(($(now) - array)) -lt 300000 ] || { echo "ci_test.sh: the jobs did not finish in 300 s" >&2; exit 1; }
  sleep 0.2
done
echo "ci_test.sh: job array of $shards shards and the merge: $(since "$array") s"
for i in $(seq 0 $((shards - 1))); do
  grep -q "shard $i/$shards done" "$scratch/work/logs/shard-$i.out" ||
    { echo "ci_test.sh: shard $i did not finish:" >&2; cat "$scratch/work/logs/shard-$i.out" >&2; exit 1; }
done
[ -f "$scratch/work/merged/results.md" ] ||
  { echo "ci_test.sh: the merge wrote no results.md:" >&2; cat "$scratch/work/logs/merge.out" >&2 || true; exit 1; }
python3 scripts/slurm/compare.py "$scratch/work/merged" "$scratch/single"
echo "ci_test.sh: passed in $(since "$t0") s"
