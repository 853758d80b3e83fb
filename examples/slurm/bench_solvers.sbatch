#!/bin/bash
# One shard of `stride bench-solvers` per array task: task K of N runs the (problem, solver)
# records i with i % N = K - 1 into suite_shards/K (resumable: finished records are kept).
# Submit from the repository root (the IPOPT peer lives in benches/peers; set it up once with
# `bash benches/peers/five_link_ipopt/setup.sh` on a node with the package registry), then merge
# with bench_solvers_merge.sbatch.
#
#   sbatch --array=1-8 examples/slurm/bench_solvers.sbatch [N] [extra bench-solvers options]
#
#SBATCH --job-name=stride-suite
#SBATCH --array=1-8
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=suite_shards/%a.log

set -euo pipefail
n=${1:-$SLURM_ARRAY_TASK_COUNT}
shift || true
stride=${STRIDE:-stride}
"$stride" bench-solvers \
    --shard "${SLURM_ARRAY_TASK_ID}/${n}" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --out "suite_shards/${SLURM_ARRAY_TASK_ID}" \
    "$@"
