#!/usr/bin/env bash
# Slurm job array over recorded runs: one array task per run directory listed in runs.txt.
#   sbatch --array=1-$(wc -l < runs.txt) examples/slurm-array.sbatch runs.txt calib.json out/
#SBATCH --job-name=tileloc
#SBATCH --cpus-per-task=1
#SBATCH --mem=512M
#SBATCH --time=00:30:00
set -euo pipefail
list=$1 calib=$2 out=$3
run=$(sed -n "${SLURM_ARRAY_TASK_ID:?run as an array job}p" "$list")
examples=${TILELOC_EXAMPLES:-${SLURM_SUBMIT_DIR:-.}/examples}  # sbatch runs a copy of this script
bash "$examples/localize-run.sh" "$run" "$calib" "$out/$(basename "$run")" "$(cat "$run/start.txt")"
