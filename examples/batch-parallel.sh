#!/usr/bin/env bash
# Batch processing of many recorded runs with GNU parallel (Debian package "parallel"): the tools
# are stateless per run, so an existing engine scales them; no home-made scheduler.
#   bash examples/batch-parallel.sh CALIB_JSON OUT_DIR RUN_DIR...
# Each RUN_DIR needs frames.jsonl, odom.jsonl and a start.txt with its start pose "x,y,theta".
# Across machines (shared file system, tools on PATH there): add e.g.
#   --sshlogin 8/robot-lab-1,8/robot-lab-2 --workdir .
# to the parallel command line (PARALLEL_OPTS="--sshlogin ..." bash examples/batch-parallel.sh ...).
# As a Slurm job array, see examples/slurm-array.sbatch.
set -euo pipefail
calib=$1 out=$2; shift 2
here=$(cd "$(dirname "$0")" && pwd)
command -v parallel >/dev/null || { echo "batch-parallel: install GNU parallel (apt-get install -y parallel)" >&2; exit 5; }
mkdir -p "$out"
# --halt now,fail=1: one failing run stops the batch with its exit status (nothing is ignored).
parallel --will-cite --halt now,fail=1 ${PARALLEL_OPTS:-} \
  bash "$here/localize-run.sh" {} "$calib" "$out/{/}" '$(cat {}/start.txt)' ::: "$@"
echo "batch-parallel: $# runs localized into $out" >&2
