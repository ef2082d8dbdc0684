#!/usr/bin/env bash
# The merge after the array (submit.sh makes it depend on the array with
# afterok): the tables and plots of the whole comparison in OUT/merged.
#SBATCH --job-name=handopt-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${OUT:?set OUT to the output directory of the array}"
HANDOPT=${HANDOPT:-handopt}
exec "$HANDOPT" compare --merge "$OUT"/shard-* --out "$OUT/merged"
