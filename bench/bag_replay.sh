#!/usr/bin/env bash
# bench/bag_replay.sh: the pipe from a ROS bag against the pipe from the run's own PGM files.
#
#   files: tilecap --replay RUN/frames.jsonl | tilematch | tilecred | tilefuse --odom RUN/odom.jsonl
#   bag:   tilecap --replay RUN.bag --out-dir --odom-out; tilematch | tilecred | tilefuse
#
# Whole-process CPU (user + sys of every process, /usr/bin/time around bash -c) as the median of
# interleaved runs, tilecap alone (a bag's frames to PGM files against copying the PGM files),
# and tilecap's peak RSS on a bag of the same frames repeated (BAG_REPEAT times larger): flat
# memory means the two RSS agree. The bag is written by tests/cli/run_to_bag.py (python3-rosbag).
#
# Environment:
#   BAG_BIN=DIR      the tools (default <src>/build/bin)
#   BAG_FRAMES=N     frames of the tilesim loop run, at 10 Hz (default 1000)
#   BAG_RUNS=N       interleaved runs per measurement (default 5)
#   BAG_REPEAT=N     the larger bag holds the frames N times over (default 40)
#   BAG_SCRATCH=DIR  scratch directory (default a fresh mktemp dir, removed at the end)
#   BAG_OUT=FILE     also write the results (markdown) to FILE
set -euo pipefail
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BIN=${BAG_BIN:-$SRC/build/bin}
FRAMES=${BAG_FRAMES:-1000}
RUNS=${BAG_RUNS:-5}
REPEAT=${BAG_REPEAT:-40}
export PATH=$BIN:$PATH
log() { printf 'bench/bag_replay.sh: %s\n' "$*" >&2; }
PY=""
for p in python3 /usr/bin/python3; do
  if "$p" -c 'import rosbag, sensor_msgs.msg, nav_msgs.msg' 2>/dev/null; then PY=$p; break; fi
done
[[ -n $PY ]] || { log "needs python3-rosbag, python3-sensor-msgs, python3-nav-msgs"; exit 1; }
[[ -x /usr/bin/time ]] || { log "needs /usr/bin/time (Debian package time)"; exit 1; }
if [[ -n ${BAG_SCRATCH:-} ]]; then S=$BAG_SCRATCH; mkdir -p "$S"; else
  S=$(mktemp -d "${TMPDIR:-/tmp}/tileloc-bag.XXXXXX"); trap 'rm -rf "$S"' EXIT; fi
cd "$S"
log "scratch: $S, tools: $BIN"
[[ -f run/frames.jsonl ]] || tilesim --preset loop --frames "$FRAMES" --rate 10 --threads 2 -q -o run
"$PY" "$SRC/tests/cli/run_to_bag.py" run run.bag
start=$(python3 -c "
import json
f = [r for r in map(json.loads, open('run/truth.jsonl')) if r['kind'] == 'frame'][0]
print('%r,%r,%r' % (f['x'], f['y'], f['theta']))")
rest="tilematch -q --no-timing --calib run/calib-exact.json --start $start"
declare -A cmd=(
  [pipe_files]="tilecap -q --replay run/frames.jsonl | $rest --odom run/odom.jsonl | tilecred -q | tilefuse -q --odom run/odom.jsonl > f1.jsonl"
  [pipe_bag]="rm -rf b; tilecap -q --replay run.bag --out-dir b -o b.jsonl --odom-out bo.jsonl && $rest --odom bo.jsonl b.jsonl | tilecred -q | tilefuse -q --odom bo.jsonl > f2.jsonl"
  [tilecap_pgm_copy]="rm -rf c; tilecap -q --replay run/frames.jsonl --out-dir c -o c.jsonl"
  [tilecap_bag_to_pgm]="rm -rf d; tilecap -q --replay run.bag --out-dir d -o d.jsonl"
)
order=(pipe_files pipe_bag tilecap_pgm_copy tilecap_bag_to_pgm)
for ((i = 0; i < RUNS; i++)); do
  for k in "${order[@]}"; do /usr/bin/time -f "$k %U %S" -a -o times.txt bash -c "${cmd[$k]}"; done
done
median() { awk -v k="$1" '$1 == k {print $2 + $3}' times.txt | sort -g | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}'; }
"$PY" "$SRC/tests/cli/run_to_bag.py" run big.bag --repeat "$REPEAT"
rss() { rm -rf r; /usr/bin/time -f "%M" -o rss.txt tilecap -q --replay "$1" --out-dir r -o r.jsonl; rm -rf r; echo $(( $(cat rss.txt) / 1024 )); }
rss_small=$(rss run.bag)
rss_big=$(rss big.bag)
n=$(grep -c . run/frames.jsonl)
{
  echo "| measurement | median CPU (s) |"
  echo "|---|---:|"
  for k in "${order[@]}"; do echo "| $k | $(median "$k") |"; done
  echo
  echo "$n frames ($(du -m run.bag | cut -f1) MB bag), $RUNS interleaved runs each."
  echo "tilecap peak RSS: $rss_small MB on that bag, $rss_big MB on one $REPEAT times larger ($(du -m big.bag | cut -f1) MB, $((n * REPEAT)) frames)."
} | tee "${BAG_OUT:-/dev/null}"
