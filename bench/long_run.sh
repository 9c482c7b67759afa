#!/usr/bin/env bash
# bench/long_run.sh: a long recorded run through the whole pipe, live, stage to stage:
#
#   tilecap --replay --loop | tilematch --calib (priors, 2 threads) | tilecred | tilefuse --odom
#
# checks that no record is dropped or reordered (frame ids after each stage: 0, 1, ..., N-1 in
# order; one fused pose per frame, at the frame's time) and measures every stage's peak RSS, at
# 1,000 and 20,000 frames (flat memory: the two must agree). Too long for the unit tests (20,000
# frames take a few CPU minutes); bench/run.sh measures tilematch's RSS alone.
#
# Environment:
#   LONG_BIN=DIR       the tools (default <src>/build-bench/bin, else <src>/build/bin)
#   LONG_FRAMES="N.."  frame counts (default "1000 20000")
#   LONG_THREADS=N     tilematch threads (default 2)
#   LONG_SCRATCH=DIR   scratch directory (default a fresh mktemp dir, removed at the end)
#   LONG_OUT=FILE      also write the results table (markdown) to FILE
# Exit status 1 when a record was dropped or reordered or memory grew by more than 10 %.
set -euo pipefail
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BIN=${LONG_BIN:-}
if [[ -z $BIN ]]; then
  if [[ -x $SRC/build-bench/bin/tilematch ]]; then BIN=$SRC/build-bench/bin; else BIN=$SRC/build/bin; fi
fi
FRAMES=(${LONG_FRAMES:-1000 20000})
THREADS=${LONG_THREADS:-2}
export PATH=$BIN:$PATH
export TILELOC_SHARE=$SRC/share/tileloc
log() { printf 'bench/long_run.sh: %s\n' "$*" >&2; }
for t in tilesim tilecap tilematch tilecred tilefuse; do
  [[ -x $BIN/$t ]] || { log "missing $BIN/$t (build first: cmake --build build-bench)"; exit 1; }
done
[[ -x /usr/bin/time ]] || { log "needs /usr/bin/time (Debian package time)"; exit 1; }
if [[ -n ${LONG_SCRATCH:-} ]]; then S=$LONG_SCRATCH; mkdir -p "$S"; else
  S=$(mktemp -d "${TMPDIR:-/tmp}/tileloc-long.XXXXXX"); trap 'rm -rf "$S"' EXIT; fi
log "scratch: $S, tools: $BIN"

# A recorded static run with priors (20 frames at 1 Hz); replayed in a loop it becomes any length.
tilesim --preset static --frames 20 --threads "$THREADS" -q -o "$S/run"
read -r X Y TH < <(python3 -c "
import json
f = [r for r in map(json.loads, open('$S/run/truth.jsonl')) if r['kind'] == 'frame'][0]
print(f['x'], f['y'], f['theta'])")
# ids NAME: passes records through, writing each record's frame id to ids-NAME (one a line).
ids() { awk -v f="$1" '{ if (match($0, /"frame":[0-9]+/)) print substr($0, RSTART + 8, RLENGTH - 8) > f; else print "none" > f; print; fflush() }'; }
# check_ids FILE N: exactly 0..N-1 in order.
check_ids() { awk -v n="$2" '$1 != NR - 1 { print "record " NR ": frame " $1 " (expected " NR - 1 ")"; bad = 1; exit } END { if (!bad && NR != n) { print NR " records, expected " n; bad = 1 } exit bad }' "$1"; }
rss() { sed -n 's/^\([0-9]*\)$/\1/p' "$1" | tail -n 1; }

status=0
declare -A R
for n in "${FRAMES[@]}"; do
  d=$S/n$n
  mkdir -p "$d"
  # Odometry of the standing robot at 50 Hz over the whole replay (frames at 1 Hz from t = 0).
  awk -v n="$n" -v x="$X" -v y="$Y" -v th="$TH" 'BEGIN { for (i = 0; i <= 50 * n + 50; i++)
    printf "{\"version\":1,\"t\":%.2f,\"x\":%s,\"y\":%s,\"theta\":%s}\n", i * 0.02, x, y, th }' > "$d/odom.jsonl"
  log "$n frames through tilecap | tilematch | tilecred | tilefuse"
  t0=$(date +%s.%N)
  set +e
  /usr/bin/time -f %M -o "$d/rss-tilecap" tilecap -q --replay "$S/run/frames.jsonl" --loop --frames "$n" \
    | ids "$d/ids-cap" \
    | /usr/bin/time -f %M -o "$d/rss-tilematch" tilematch -q --calib "$S/run/calib-exact.json" --threads "$THREADS" --no-timing \
    | ids "$d/ids-match" \
    | /usr/bin/time -f %M -o "$d/rss-tilecred" tilecred -q \
    | ids "$d/ids-cred" \
    | /usr/bin/time -f %M -o "$d/rss-tilefuse" tilefuse -q --odom "$d/odom.jsonl" --start "$X,$Y,$TH" --output-rate frames \
    > "$d/fused.jsonl"
  codes=("${PIPESTATUS[@]}")
  set -e
  t1=$(date +%s.%N)
  for c in "${codes[@]}"; do [[ $c == 0 ]] || { log "a stage failed: exit codes ${codes[*]}"; status=1; }; done
  ok=yes
  for s in cap match cred; do
    if ! msg=$(check_ids "$d/ids-$s" "$n"); then log "after tile$s: $msg"; ok=no; status=1; fi
  done
  # One fused pose per frame, at the frame's time (frame i at t = i s), in order.
  if ! msg=$(awk -v n="$n" '{ if (!match($0, /"t":[-0-9.e+]+/)) { print "line " NR ": no t"; bad = 1; exit }
      t = substr($0, RSTART + 4, RLENGTH - 4) + 0; if (t != NR - 1) { print "line " NR ": t = " t; bad = 1; exit } }
      END { if (!bad && NR != n) { print NR " poses, expected " n; bad = 1 } exit bad }' "$d/fused.jsonl"); then
    log "after tilefuse: $msg"; ok=no; status=1
  fi
  R[$n]="$(rss "$d/rss-tilecap") $(rss "$d/rss-tilematch") $(rss "$d/rss-tilecred") $(rss "$d/rss-tilefuse") $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }') $ok"
  log "$n frames: RSS KiB cap/match/cred/fuse and wall s, order ok: ${R[$n]}"
done

{
  echo "| frames | tilecap | tilematch | tilecred | tilefuse | wall (s) | no drop, no reorder |"
  echo "|---:|---:|---:|---:|---:|---:|:---:|"
  for n in "${FRAMES[@]}"; do
    read -r a b c e w ok <<<"${R[$n]}"
    awk -v n="$n" -v a="$a" -v b="$b" -v c="$c" -v e="$e" -v w="$w" -v ok="$ok" \
      'BEGIN { printf "| %s | %.1f MB | %.1f MB | %.1f MB | %.1f MB | %s | %s |\n", n, a / 1024, b / 1024, c / 1024, e / 1024, w, ok }' 
  done
  echo
  echo "Peak RSS per stage (/usr/bin/time), tilematch --threads $THREADS --no-timing on a 20-frame static tilesim run replayed in a loop; frame ids checked after tilecap, tilematch and tilecred, fused pose times after tilefuse."
} > "$S/table.md"
cat "$S/table.md"
[[ -n ${LONG_OUT:-} ]] && cp "$S/table.md" "$LONG_OUT"
# Flat memory: the longest run within 10 % (+ 2 MB) of the shortest, per stage.
first=${FRAMES[0]}; last=${FRAMES[${#FRAMES[@]}-1]}
if [[ $first != "$last" ]]; then
  read -r -a A <<<"${R[$first]}"; read -r -a B <<<"${R[$last]}"
  for i in 0 1 2 3; do
    if (( B[i] > A[i] + A[i] / 10 + 2048 )); then log "memory grows: stage $i ${A[i]} KiB at $first frames, ${B[i]} KiB at $last"; status=1; fi
  done
fi
exit $status
