#!/bin/bash
# The job array on one machine: runs N shards of a sweep as background processes, waits for
# them, and merges them into OUT.
#
#   examples/slurm/local.sh PROBLEM.toml [N] [OUT]
#
# Shard folders go to OUT.shards/1 … OUT.shards/N. A failed shard is named; run it again with
# the same command plus --resume (printed), then merge by running this script again (finished
# shards resume with nothing to compute).

set -euo pipefail
problem=${1:?usage: local.sh PROBLEM.toml [N] [OUT]}
n=${2:-2}
out=${3:-sweep}
stride=${STRIDE:-stride}
shards="$out.shards"
threads=$(( $(nproc) / n ))
(( threads >= 1 )) || threads=1
pids=()
for k in $(seq 1 "$n"); do
    mkdir -p "$shards/$k"
    "$stride" sweep "$problem" --shard "$k/$n" --threads "$threads" \
        --out "$shards/$k" --resume > "$shards/$k.log" 2>&1 &
    pids+=("$!")
done
failed=0
for k in $(seq 1 "$n"); do
    if ! wait "${pids[$((k - 1))]}"; then
        echo "shard $k/$n failed (see $shards/$k.log); rerun: $stride sweep $problem --shard $k/$n --out $shards/$k --resume" >&2
        failed=1
    fi
done
(( failed == 0 )) || exit 1
dirs=()
for k in $(seq 1 "$n"); do dirs+=("$shards/$k"); done
"$stride" merge "${dirs[@]}" --out "$out"
