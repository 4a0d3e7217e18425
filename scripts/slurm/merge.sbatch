#!/usr/bin/env bash
# The merge after a job array of shard.sbatch (X-5): every WORKDIR/shards/I folder assembled
# into WORKDIR/merged, the files one `causal-probe reproduce` with the same flags writes
# (docs/results-format.md, "Shards and their merge"). Submitted by scripts/slurm/submit.sh to
# run after the array succeeds; by hand:
#   sbatch --dependency=afterok:ARRAY_JOB --kill-on-invalid-dep=yes scripts/slurm/merge.sbatch WORKDIR
#SBATCH --job-name=causal-probe-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
work=${1:?usage: sbatch merge.sbatch WORKDIR}
exec "${CAUSAL_PROBE:-causal-probe}" reproduce --merge "$work"/shards/* --out "$work/merged"
