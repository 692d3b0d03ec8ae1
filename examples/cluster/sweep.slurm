#!/bin/bash
# A cosim sweep as a Slurm job array: one shard per array task, then a merge.
#
#   examples/cluster/submit.sh sweep 16        # makes the log folder, submits both, prints the ids
#
# or by hand, from the repository's top folder (the log folder must exist before sbatch):
#
#   mkdir -p out/cluster
#   sbatch --parsable --array=0-15 examples/cluster/sweep.slurm
#   sbatch --dependency=afterany:<array job id> --export=ALL,MERGE=1,SHARDS=16 examples/cluster/sweep.slurm
#
# The shard count is the array's (SLURM_ARRAY_TASK_COUNT); a task submitted again alone
# (after a failure) needs SHARDS set, as the merge's message says. The merge runs after the
# array whatever its tasks did (afterany) and checks that every shard finished; if one did not,
# it exits non-zero naming the tasks to submit again (they resume from their journals).
# Every task must see the same repository build and a shared output folder; set GRID and OUT to
# sweep another grid or write elsewhere (--export=ALL keeps the submitter's environment).
#SBATCH --job-name=delphin2-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=out/cluster/%x-%A_%a.log
set -euo pipefail
OUT=${OUT:-out/cluster/sweep}
GRID=${GRID:-"--feedback difference,polynomial,kalman --sigma 0:1e-3:1e-4 --seeds 100 --delay-steps 0,2,5,10,15 --compensation both"}
COSIM=${COSIM:-target/release/cosim}
SHARDS=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?submit as an array (sbatch --array=0-N), or set SHARDS}}
if [ "${MERGE:-0}" = 1 ]; then
  missing=()
  for ((i = 0; i < SHARDS; i++)); do
    [ -f "$OUT/shard-$i/shard.json" ] || missing+=("$i")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    ids=$(IFS=,; echo "${missing[*]}")
    echo "shards of $OUT not finished: $ids. Submit them again (they resume), then the merge:" >&2
    echo "  sbatch --parsable --array=$ids --export=ALL,SHARDS=$SHARDS examples/cluster/sweep.slurm" >&2
    echo "  sbatch --dependency=afterany:<that job id> --export=ALL,MERGE=1,SHARDS=$SHARDS examples/cluster/sweep.slurm" >&2
    exit 1
  fi
  "$COSIM" merge "$OUT"/shard-* --out "$OUT/merged"
else
  I=${SLURM_ARRAY_TASK_ID:?not an array task}
  # shellcheck disable=SC2086 # GRID is a list of flags
  "$COSIM" sweep $GRID --shard "$I/$SHARDS" --resume --out "$OUT/shard-$I"
fi
