#!/usr/bin/env bash
# After study.sbatch's array: its shards merged into OUT/merged (the same
# files as an unsharded run; the study's `finish` runs there).
#SBATCH --job-name=handopt-study-merge
#SBATCH --cpus-per-task=2
set -euo pipefail
: "${OUT:?set OUT to the output directory of the array}"
HANDOPT=${HANDOPT:-handopt}
exec "$HANDOPT" run --merge "$OUT"/shard-* --out "$OUT/merged"
