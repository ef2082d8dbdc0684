#!/usr/bin/env bash
# The decisive study on one machine, shard by shard (what
# examples/slurm/study.sbatch does on a cluster): SEED (1 discovery, 2
# confirmation), SHARDS (default 10), FROM (first shard, default 0). Each
# shard writes scripts/results/decisive_study/seed$SEED/shard-K (resumed if
# started); commit each as it finishes, so a long run survives an
# interruption. CPU-hours: `time` of each shard in time-K.txt.
# SCRIPT=scripts/decisive_study_mujoco.rhai runs the MuJoCo conditions'
# rerun instead (into scripts/results/decisive_study_mujoco/seed$SEED).
set -euo pipefail
cd "$(dirname "$0")/../../.."
SEED=${SEED:?set SEED}
SHARDS=${SHARDS:-10}
HANDOPT=${HANDOPT:-target/release/handopt}
SCRIPT=${SCRIPT:-scripts/decisive_study.rhai}
out=scripts/results/$(basename "$SCRIPT" .rhai)/seed$SEED
mkdir -p "$out"
for ((k = ${FROM:-0}; k < SHARDS; k++)); do
    dir="$out/shard-$k"
    [ -f "$dir/report.json" ] && continue
    if [ -f "$dir/manifest.json" ]; then
        args=(run --resume "$dir")
    else
        args=(run "$SCRIPT" --seed "$SEED" --shard "$k/$SHARDS" --out "$dir")
    fi
    /usr/bin/time -f "shard $k/$SHARDS: %e s wall, %U s user, %S s system" -o "$out/time-$k.txt" \
        "$HANDOPT" "${args[@]}"
done
