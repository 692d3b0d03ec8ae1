#!/bin/bash
# Submits a sharded sweep or study and its merge to Slurm, from the repository's top folder:
#   examples/cluster/submit.sh sweep|study N     (N array tasks; extra sbatch flags may follow)
# Makes the log folder first (Slurm opens the log before the script runs), submits the array,
# then the merge with afterany (it checks every shard and names any to submit again), and prints
# both job ids. GRID, OUT, SYSTEM and the binaries' paths pass through the environment.
set -euo pipefail
kind=${1:?usage: submit.sh sweep|study N [sbatch flags]}
shards=${2:?usage: submit.sh sweep|study N [sbatch flags]}
shift 2
case "$kind" in sweep | study) ;; *) echo "usage: submit.sh sweep|study N" >&2; exit 2 ;; esac
script=examples/cluster/$kind.slurm
mkdir -p out/cluster
array=$(sbatch --parsable --array=0-$((shards - 1)) "$@" "$script")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterany:"$array" --export=ALL,MERGE=1,SHARDS="$shards" \
  --output=out/cluster/%x-%j-merge.log "$@" "$script")
echo "shards: job $array (out/cluster/delphin2-$kind-${array}_*.log); merge: job ${merge%%;*}"
