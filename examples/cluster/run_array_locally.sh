#!/usr/bin/env bash
# The job-array recipe without Slurm: runs array.sbatch for each index in turn, as Slurm would
# run the tasks, then merge.sbatch.   Usage: run_array_locally.sh N CONFIG [campaign options]
set -euo pipefail
here=$(dirname "$0")
n=${1:?usage: run_array_locally.sh N CONFIG [saa campaign options ...]}
shift
for ((i = 0; i < n; i++)); do
  SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_TASK_COUNT=$n bash "$here/array.sbatch" "$@"
done
bash "$here/merge.sbatch"
