#!/usr/bin/env bash
# One shard of `handopt compare` per array task. Submit with submit.sh, or:
#
#   sbatch --array=0-3 --export=ALL,SCRIPT=scripts/compare_objectives.rhai,OUT=runs/cmp \
#          examples/slurm/compare.sbatch
#
# Environment: SCRIPT (the comparison script), OUT (a shared directory; shard
# K writes OUT/shard-K), SEEDS (default 1,2,3), BUDGET (default: the
# script's), HANDOPT (the binary, default `handopt` on PATH), THREADS (default:
# the task's CPUs).
#SBATCH --job-name=handopt-compare
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${SCRIPT:?set SCRIPT to the comparison script}"
: "${OUT:?set OUT to a shared output directory}"
: "${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-N)}"
HANDOPT=${HANDOPT:-handopt}
SEEDS=${SEEDS:-1,2,3}
THREADS=${THREADS:-${SLURM_CPUS_PER_TASK:-1}}
# Slurm sets SLURM_ARRAY_TASK_COUNT for arrays; the shards are 0..COUNT-1.
COUNT=${SLURM_ARRAY_TASK_COUNT:?run as a job array (sbatch --array=0-N)}
args=(compare "$SCRIPT" --seeds "$SEEDS" --threads "$THREADS"
      --shard "$SLURM_ARRAY_TASK_ID/$COUNT" --out "$OUT/shard-$SLURM_ARRAY_TASK_ID")
if [ -n "${BUDGET:-}" ]; then args+=(--budget "$BUDGET"); fi
exec "$HANDOPT" "${args[@]}"
