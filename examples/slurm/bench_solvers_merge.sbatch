#!/bin/bash
# Copies the records of suite_shards/1 … suite_shards/N into OUT (default:
# results/solver_suite) and writes the suite's report and profiles there. Submit it after the
# array:
#
#   sbatch --dependency=afterok:JOBID examples/slurm/bench_solvers_merge.sbatch [OUT]
#
#SBATCH --job-name=stride-suite-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=suite_merge.log

set -euo pipefail
out=${1:-results/solver_suite}
stride=${STRIDE:-stride}
mapfile -t dirs < <(find suite_shards -mindepth 1 -maxdepth 1 -type d | sort -t/ -k2 -n)
"$stride" bench-solvers --merge "${dirs[@]}" --out "$out"
