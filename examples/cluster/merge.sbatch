#!/usr/bin/env bash
# Merges the parts array.sbatch wrote into the campaign's report. saa merge refuses, naming
# them, parts that are missing, overlap or belong to another campaign.
#
#   sbatch --dependency=afterok:JOBID examples/cluster/merge.sbatch [--allow-partial]
#
# Environment: SAA (the saa binary, default saa), SAA_PARTS_DIR (default parts), SAA_OUT
# (default saa_report.json).
#SBATCH --job-name=saa-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=saa-merge-%j.out
set -euo pipefail
saa=${SAA:-saa}
dir=${SAA_PARTS_DIR:-parts}
exec "$saa" merge "$dir"/part-*.json --out "${SAA_OUT:-saa_report.json}" "$@"
