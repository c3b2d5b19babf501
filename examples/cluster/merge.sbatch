#!/usr/bin/env bash
# Merges the parts array.sbatch wrote into the campaign's report. saa merge refuses, naming
# them, parts that are missing, overlap or belong to another campaign.
#
#   sbatch --dependency=afterok:JOBID examples/cluster/merge.sbatch [--allow-partial]
#
# Environment: SAA (the saa binary, default saa), SAA_PARTS_DIR (default parts), SAA_OUT
# (default saa_report.json), SAA_RECORDS (when set, the parts' records, parts/part-I.jsonl, are
# merged into this file too).
#SBATCH --job-name=saa-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=saa-merge-%j.out
set -euo pipefail
saa=${SAA:-saa}
dir=${SAA_PARTS_DIR:-parts}
records=()
if [ -n "${SAA_RECORDS:-}" ]; then records=(--records "$SAA_RECORDS"); fi
exec "$saa" merge "$dir"/part-*.json --out "${SAA_OUT:-saa_report.json}" "${records[@]}" "$@"
