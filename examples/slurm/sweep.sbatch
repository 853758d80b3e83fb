#!/bin/bash
# One shard of a `stride sweep` per array task: task K of N computes the branches b with
# b % N = K - 1 and writes its journal to shards/K. Submit from the folder that holds the
# problem file (see README.md); merge afterwards with merge.sbatch.
#
#   sbatch --array=1-4 sweep.sbatch PROBLEM.toml [N]
#
# N defaults to the array's task count; give it when resubmitting some tasks only
# (`sbatch --array=3 sweep.sbatch PROBLEM.toml 4` reruns shard 3/4).
#
#SBATCH --job-name=stride-sweep
#SBATCH --array=1-4
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=shards/%a.log

set -euo pipefail
problem=${1:?usage: sbatch --array=1-N sweep.sbatch PROBLEM.toml [N]}
n=${2:-$SLURM_ARRAY_TASK_COUNT}
stride=${STRIDE:-stride}
# Resume by default: a requeued or resubmitted task continues its journal instead of starting
# afresh (a shard folder without a journal simply starts).
"$stride" sweep "$problem" \
    --shard "${SLURM_ARRAY_TASK_ID}/${n}" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --out "shards/${SLURM_ARRAY_TASK_ID}" \
    --resume
