#!/bin/bash
# Combines the shard folders shards/1 … shards/N into OUT (default: sweep), the files an
# unsharded `stride sweep PROBLEM.toml --out OUT` writes. Submit it after the array:
#
#   sbatch --dependency=afterok:JOBID merge.sbatch [OUT]
#
#SBATCH --job-name=stride-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=merge.log

set -euo pipefail
out=${1:-sweep}
stride=${STRIDE:-stride}
# Every shards/K folder, in numeric order; the merge itself checks that all N are there.
mapfile -t dirs < <(find shards -mindepth 1 -maxdepth 1 -type d | sort -t/ -k2 -n)
"$stride" merge "${dirs[@]}" --out "$out"
