#!/usr/bin/env bash
# One shard of a causal-probe reproduction per task of a Slurm job array (X-5): task I of an
# array of N runs `causal-probe reproduce --shard I/N` into WORKDIR/shards/I, with --resume so
# that a task run again (requeued, or the array resubmitted) keeps the seeds it had finished.
# Submit with scripts/slurm/submit.sh, or by hand:
#   sbatch --array=0-7 scripts/slurm/shard.sbatch WORKDIR --seeds 16
# The program: $CAUSAL_PROBE, else `causal-probe` on the PATH.
#SBATCH --job-name=causal-probe-shard
#SBATCH --cpus-per-task=1
set -euo pipefail
work=${1:?usage: sbatch --array=0-(N-1) shard.sbatch WORKDIR [reproduce flags...]}
shift
: "${SLURM_ARRAY_TASK_ID:?not a task of a job array: submit with sbatch --array=0-(N-1)}"
: "${SLURM_ARRAY_TASK_COUNT:?not a task of a job array: submit with sbatch --array=0-(N-1)}"
i=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
n=$SLURM_ARRAY_TASK_COUNT
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "${CAUSAL_PROBE:-causal-probe}" reproduce --shard "$i/$n" --out "$work/shards/$i" --resume "$@"
