#!/usr/bin/env bash
# One shard of a saa campaign per task of a Slurm job array; merge.sbatch combines them.
#
#   jobid=$(sbatch --parsable examples/cluster/array.sbatch CONFIG [saa campaign options ...])
#   sbatch --dependency=afterok:$jobid examples/cluster/merge.sbatch
#
# The array's indices must be 0 … N-1 (--array=0-15 gives 16 shards). Task I runs shard I/N and
# writes parts/part-I.json; its journal makes a requeued or resubmitted task continue where it
# stopped. Without Slurm, loop over the indices (run_array_locally.sh does).
# Environment: SAA (the saa binary, default saa), SAA_PARTS_DIR (default parts), SAA_RECORDS
# (when set, task I also writes its records to parts/part-I.jsonl, which merge.sbatch merges).
#SBATCH --job-name=saa-shard
#SBATCH --array=0-15
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=saa-shard-%a.out
set -euo pipefail
saa=${SAA:-saa}
config=${1:?usage: array.sbatch CONFIG [saa campaign options ...]}
shift
dir=${SAA_PARTS_DIR:-parts}
i=${SLURM_ARRAY_TASK_ID:?run under sbatch --array=0-N, or set SLURM_ARRAY_TASK_ID}
n=${SLURM_ARRAY_TASK_COUNT:?run under sbatch --array=0-N, or set SLURM_ARRAY_TASK_COUNT}
mkdir -p "$dir"
journal="$dir/part-$i.journal"
resume=()
if [ -s "$journal" ]; then resume=(--resume); fi
records=()
if [ -n "${SAA_RECORDS:-}" ]; then records=(--records "$dir/part-$i.jsonl"); fi
exec "$saa" campaign "$config" --shard "$i/$n" --threads "${SLURM_CPUS_PER_TASK:-$(nproc)}" \
  --journal "$journal" "${resume[@]}" --out "$dir/part-$i.json" "${records[@]}" "$@"
