#!/usr/bin/env bash
# Submit a sharded comparison: N array tasks, then the merge.
#
#   examples/slurm/submit.sh SCRIPT OUT [N]      (SEEDS, BUDGET, HANDOPT from the environment)
#
# Prints the two job ids. The tables land in OUT/merged.
set -euo pipefail
SCRIPT=${1:?usage: submit.sh SCRIPT OUT [N]}
OUT=${2:?usage: submit.sh SCRIPT OUT [N]}
N=${3:-4}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT/logs"
export SCRIPT OUT
array=$(sbatch --parsable --array=0-$((N - 1)) --export=ALL \
    --output="$OUT/logs/shard-%a.out" "$HERE/compare.sbatch")
merge=$(sbatch --parsable --dependency=afterok:"$array" --export=ALL \
    --output="$OUT/logs/merge.out" "$HERE/merge.sbatch")
echo "array $array merge $merge"
