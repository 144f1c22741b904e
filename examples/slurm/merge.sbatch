#!/usr/bin/env bash
# The merge step of sweep_array.sbatch: every $OUT/shard-* into $OUT/merged (episodes.csv,
# rows.csv, summary.json, sweep.png, as one `quadnav sweep` writes them). Fails, naming the
# shard, when one is missing, incomplete or from another definition or binary.
#SBATCH --job-name=quadnav-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=quadnav-merge-%j.log
set -euo pipefail
: "${OUT:?set OUT to the output folder of the sweep}"
QUADNAV=${QUADNAV:-quadnav}
"$QUADNAV" sweep-merge "$OUT"/shard-* --out "$OUT/merged" --force
