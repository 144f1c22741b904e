#!/usr/bin/env bash
# One shard of a big quadnav sweep per Slurm array task; merge with merge.sbatch afterwards.
#
#   export SCENARIO=$PWD/scenarios/corridor.toml SEEDS=10000 OUT=$PWD/runs/corridor-10k
#   export VARY="controller.prediction.model=oracle,constant_velocity"   # optional, space separated
#   jid=$(sbatch --parsable --array=0-7 examples/slurm/sweep_array.sbatch)
#   sbatch --dependency=afterok:$jid examples/slurm/merge.sbatch
#
# Every task runs `quadnav sweep … --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT` into
# $OUT/shard-<id>: which episodes a shard holds depends only on the sweep definition and K, so a
# failed or killed task is rerun alone (`sbatch --array=<id> …`) and the merge then succeeds.
# All tasks must use the same quadnav binary ($QUADNAV, default `quadnav` on PATH): the merge
# refuses shards of different binaries.
#SBATCH --job-name=quadnav-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=quadnav-sweep-%A_%a.log
set -euo pipefail
: "${SCENARIO:?set SCENARIO to the scenario file}"
: "${SEEDS:?set SEEDS to the episodes per parameter combination}"
: "${OUT:?set OUT to the output folder}"
: "${SLURM_ARRAY_TASK_ID:?submit with sbatch --array=0-(K-1)}"
: "${SLURM_ARRAY_TASK_COUNT:?submit with sbatch --array=0-(K-1)}"
QUADNAV=${QUADNAV:-quadnav}
args=()
for v in ${VARY:-}; do
    args+=(--vary "$v")
done
"$QUADNAV" sweep "$SCENARIO" --seeds "$SEEDS" "${args[@]}" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" --force --quiet
