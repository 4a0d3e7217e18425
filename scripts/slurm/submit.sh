#!/usr/bin/env bash
# A whole causal-probe reproduction on a Slurm cluster, one line (X-5):
#   scripts/slurm/submit.sh N WORKDIR [reproduce flags...]
# submits a job array of N shards (scripts/slurm/shard.sbatch, shard I into WORKDIR/shards/I)
# and a merge job (scripts/slurm/merge.sbatch, into WORKDIR/merged) that runs when every shard
# has succeeded, and is cancelled if one fails. Logs: WORKDIR/logs. Prints "ARRAY_JOB MERGE_JOB".
# The program: $CAUSAL_PROBE (an absolute path the nodes can run), else `causal-probe` on the
# PATH; extra sbatch options for both jobs: $CP_SBATCH_ARGS (e.g. "--partition=long -c 4").
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
n=${1:?usage: submit.sh N WORKDIR [reproduce flags...]}
work=${2:?usage: submit.sh N WORKDIR [reproduce flags...]}
shift 2
case $n in '' | *[!0-9]* | 0) echo "submit.sh: N = '$n' is not a shard count (1 or more)" >&2; exit 1 ;; esac
mkdir -p "$work/logs"
work=$(cd "$work" && pwd)
# shellcheck disable=SC2086 # CP_SBATCH_ARGS is a list of options
array=$(sbatch --parsable ${CP_SBATCH_ARGS:-} --array="0-$((n - 1))" --output="$work/logs/shard-%a.out" \
  "$here/shard.sbatch" "$work" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${CP_SBATCH_ARGS:-} --dependency="afterok:$array" --kill-on-invalid-dep=yes \
  --output="$work/logs/merge.out" "$here/merge.sbatch" "$work")
merge=${merge%%;*}
echo "submit.sh: shards: job array $array (0-$((n - 1))); merge: job $merge, after all succeed; into $work/merged" >&2
echo "$array $merge"
