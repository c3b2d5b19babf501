#!/usr/bin/env bash
# One saa campaign over MPI ranks (Slurm): one rank per node, each flying with all its cores.
# Rank 0 hands out blocks to whichever rank asks next, journals them and writes the report.
#
#   sbatch examples/cluster/mpi.sbatch CONFIG [saa campaign options ...]
#
# The journal makes the job resumable: resubmitting it (or Slurm requeueing it after a node
# failure) continues where it stopped, on any number of nodes. Without Slurm it runs as it is:
#   SAA_RANKS=2 bash examples/cluster/mpi.sbatch CONFIG
# Environment: SAA (the saa binary, default saa), SAA_OUT (report, default saa_report.json),
# SAA_JOURNAL (default: the report's name with .journal), SAA_RANKS (without Slurm, default 2),
# SAA_MPIRUN_ARGS (more mpirun options, e.g. --oversubscribe).
#SBATCH --job-name=saa-campaign
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=32
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=saa-campaign-%j.out
set -euo pipefail
saa=${SAA:-saa}
config=${1:?usage: mpi.sbatch CONFIG [saa campaign options ...]}
shift
out=${SAA_OUT:-saa_report.json}
journal=${SAA_JOURNAL:-${out%.json}.journal}
ranks=${SLURM_NTASKS:-${SAA_RANKS:-2}}
threads=${SLURM_CPUS_PER_TASK:-1}
export OMP_NUM_THREADS=$threads
resume=()
if [ -s "$journal" ]; then resume=(--resume); fi
# --bind-to none: each rank runs $threads OpenMP threads, which a one-core binding would crowd.
# shellcheck disable=SC2086
exec mpirun -n "$ranks" --bind-to none ${SAA_MPIRUN_ARGS:-} "$saa" campaign "$config" --threads "$threads" \
  --journal "$journal" "${resume[@]}" --out "$out" "$@"
