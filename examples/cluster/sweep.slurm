#!/bin/bash
# A cosim sweep as a Slurm job array: one shard per task, then one merge.
#   sbatch --array=0-15 examples/cluster/sweep.slurm            # the shards
#   sbatch --dependency=afterok:<array job id> --export=MERGE=1 examples/cluster/sweep.slurm
# Every task must see the same repository build and a shared output directory. A task that
# was killed (preemption, time limit) continues where it stopped: resubmit it, --resume skips
# the runs its journal already holds.
#SBATCH --job-name=delphin2-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=out/cluster/slurm-%A_%a.log
set -euo pipefail
SHARDS=16
OUT=out/cluster
GRID="--feedback difference,polynomial,kalman --sigma 0:1e-3:1e-4 --seeds 100 --delay-steps 0,2,5,10,15 --compensate"
if [ "${MERGE:-0}" = 1 ]; then
  target/release/cosim merge "$OUT"/shard-* --out "$OUT/merged"
else
  I=${SLURM_ARRAY_TASK_ID}
  target/release/cosim sweep $GRID --shard "$I/$SHARDS" --resume --out "$OUT/shard-$I"
fi
