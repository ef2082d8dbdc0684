#!/usr/bin/env bash
# One shard of a Latin-hypercube (or grid, sweep) study per array task:
# the decisive study (scripts/decisive_study.rhai) is a day of CPU on one
# core and splits into as many tasks as it has designs. Submit, e.g.:
#
#   sbatch --array=0-9 --export=ALL,SCRIPT=scripts/decisive_study.rhai,SEED=1,OUT=runs/discovery \
#          examples/slurm/study.sbatch
#   sbatch --dependency=afterok:JOB --export=ALL,OUT=runs/discovery examples/slurm/study_merge.sbatch
#
# Environment: SCRIPT, SEED (1 the discovery sample, 2 the confirmation),
# OUT (a shared directory; shard K writes OUT/shard-K; a task that finds its
# shard started resumes it), HANDOPT (default `handopt` on PATH), THREADS
# (default: the task's CPUs). MuJoCo's conditions need HANDOPT_MUJOCO_PYTHON
# (or target/mujoco-venv beside the binary) on the nodes.
#SBATCH --job-name=handopt-study
#SBATCH --cpus-per-task=2
set -euo pipefail
: "${SCRIPT:?set SCRIPT to the study script}"
: "${SEED:?set SEED (1 discovery, 2 confirmation)}"
: "${OUT:?set OUT to a shared output directory}"
: "${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-N)}"
COUNT=${SLURM_ARRAY_TASK_COUNT:?run as a job array (sbatch --array=0-N)}
HANDOPT=${HANDOPT:-handopt}
THREADS=${THREADS:-${SLURM_CPUS_PER_TASK:-1}}
dir="$OUT/shard-$SLURM_ARRAY_TASK_ID"
if [ -f "$dir/manifest.json" ]; then
    exec "$HANDOPT" run --resume "$dir" --threads "$THREADS"
fi
exec "$HANDOPT" run "$SCRIPT" --seed "$SEED" --threads "$THREADS" \
    --shard "$SLURM_ARRAY_TASK_ID/$COUNT" --out "$dir"
