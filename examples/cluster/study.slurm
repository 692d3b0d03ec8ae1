#!/bin/bash
# A zenoh-bridge latency × noise study as a Slurm job array: one shard per array task, then a
# merge; the same shape as sweep.slurm (see there for submitting by hand and resubmitting).
#
#   examples/cluster/submit.sh study 8
#
# Every run of a study is three processes talking over loopback ports. A study cycles its runs
# through 20 ports above the system file's; each task moves that base by 20 × its array index,
# so tasks that share a node never share a port (array indices up to about 2900, the ports
# above the system file's 7447 running out there).
#SBATCH --job-name=delphin2-study
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --output=out/cluster/%x-%A_%a.log
set -euo pipefail
OUT=${OUT:-out/cluster/study}
SYSTEM=${SYSTEM:-examples/closed_loop.toml}
GRID=${GRID:-"--delay 0,0.05,0.1,0.2,0.5,1.0 --jitter 0,0.05 --loss 0,0.05 --sigma 0,5e-4,1e-3 --seeds 10"}
BRIDGE=${BRIDGE:-target/release/zenoh-bridge}
SHARDS=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?submit as an array (sbatch --array=0-N), or set SHARDS}}
if [ "${MERGE:-0}" = 1 ]; then
  missing=()
  for ((i = 0; i < SHARDS; i++)); do
    [ -f "$OUT/shard-$i/shard.json" ] || missing+=("$i")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    ids=$(IFS=,; echo "${missing[*]}")
    echo "shards of $OUT not finished: $ids. Submit them again (they resume), then the merge:" >&2
    echo "  sbatch --parsable --array=$ids --export=ALL,SHARDS=$SHARDS examples/cluster/study.slurm" >&2
    echo "  sbatch --dependency=afterany:<that job id> --export=ALL,MERGE=1,SHARDS=$SHARDS examples/cluster/study.slurm" >&2
    exit 1
  fi
  "$BRIDGE" merge "$OUT"/shard-* --out "$OUT/merged"
else
  I=${SLURM_ARRAY_TASK_ID:?not an array task}
  # shellcheck disable=SC2086 # GRID is a list of flags
  "$BRIDGE" study --system "$SYSTEM" $GRID --port-offset $((20 * I)) \
    --shard "$I/$SHARDS" --resume --out "$OUT/shard-$I"
fi
