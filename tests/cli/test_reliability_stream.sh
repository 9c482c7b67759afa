#!/usr/bin/env bash
# Reliability: a stream of a million records through two pipe stages (tilecred | tilefuse) loses
# nothing, keeps the order and runs in flat memory; an empty stream gives an empty output (or the
# documented error) from every stage. Under the sanitizers (.ci/sanitize.sh sets TILELOC_SANITIZED)
# the stream is 100,000 records and memory is not compared (the sanitizers' own bookkeeping grows).
# TILELOC_STREAM_RECORDS overrides the size.
source "$TILELOC_SRC/tests/cli/lib.sh"
if [ -n "${TILELOC_STREAM_RECORDS:-}" ]; then n=$TILELOC_STREAM_RECORDS
elif [ "${TILELOC_SANITIZED:-0}" = 1 ]; then n=100000
else n=1000000; fi

# n "no result" frame records at 100 Hz (what tilematch writes for frames without a match) and
# odometry at 10 Hz covering them.
gen() {
  awk -v n="$1" 'BEGIN { for (i = 0; i < n; i++)
    printf "{\"version\":1,\"frame\":%d,\"t\":%.3f,\"image\":\"frames/%06d.pgm\",\"match\":{\"ok\":false,\"reason\":\"no edges\"}}\n", i, 0.005 + i * 0.01, i }' > "$2"
  awk -v n="$1" 'BEGIN { for (i = 0; i <= n / 10 + 1; i++)
    printf "{\"version\":1,\"t\":%.1f,\"x\":%.4f,\"y\":0,\"theta\":0}\n", i * 0.1, i * 0.01 }' > "$3"
}
# run_pipe N: frames-N.jsonl | tilecred | tilefuse --output-rate frames; peak RSS of each in rss-N.
run_pipe() {
  local k=$1
  gen "$k" "frames-$k.jsonl" "odom-$k.jsonl"
  set +e
  if [ -x /usr/bin/time ]; then
    /usr/bin/time -f "%M" -o "rss-cred-$k" tilecred -q "frames-$k.jsonl" -o "cred-$k.jsonl"
    c1=$?
    /usr/bin/time -f "%M" -o "rss-fuse-$k" tilefuse -q --odom "odom-$k.jsonl" --start 0,0,0 --output-rate frames \
      "cred-$k.jsonl" > "fused-$k.jsonl"
    c2=$?
  else
    tilecred -q "frames-$k.jsonl" -o "cred-$k.jsonl"; c1=$?
    tilefuse -q --odom "odom-$k.jsonl" --start 0,0,0 --output-rate frames "cred-$k.jsonl" > "fused-$k.jsonl"; c2=$?
  fi
  set -e
  [ "$c1" -eq 0 ] && [ "$c2" -eq 0 ] || fail "stream of $k: tilecred exit $c1, tilefuse exit $c2"
}

small=$(( n / 10 ))
run_pipe "$small"
run_pipe "$n"
# Every record came through tilecred, in order, with its frame id and a cred object.
awk -v n="$n" 'BEGIN { bad = 0 } {
    if (index($0, "{\"version\":1,\"frame\":" (NR - 1) ",") != 1) { bad = NR; exit }
    if (index($0, "\"cred\":{\"x\":{\"rms\":null,\"mse\":null,\"contrast\":null,\"polarity\":null,\"rival\":null,\"rival_window\":null,\"depth_balance\":null,\"depth\":null,\"trusted\":false,\"variance\":null,\"innovation\":null}") == 0) { bad = NR; exit }
  } END { if (bad || NR != n) { print "bad line " bad " of " NR; exit 1 } }' "cred-$n.jsonl" \
  || fail "tilecred lost, reordered or changed records of the $n-record stream"
# One fused pose per frame, at the frame's time, times strictly increasing.
awk -v n="$n" 'BEGIN { bad = 0 } {
    if (!match($0, /"t":[-0-9.e+]+/)) { bad = NR; exit }
    t = substr($0, RSTART + 4, RLENGTH - 4) + 0
    want = 0.005 + (NR - 1) * 0.01
    if (t - want > 1e-6 || want - t > 1e-6) { bad = NR; exit }
  } END { if (bad || NR != n) { print "bad line " bad " of " NR; exit 1 } }' "fused-$n.jsonl" \
  || fail "tilefuse lost or reordered poses of the $n-record stream"
# Dead reckoning along x at 0.1 m/s: the last pose is exact.
last=$(tail -n 1 "fused-$n.jsonl")
python3 -c "import json,sys; r=json.loads(sys.argv[1]); t=r['t']; assert abs(r['x']-0.1*t)<1e-6 and r['y']==0, r" "$last" \
  || fail "last fused pose"
# Flat memory: ten times the records, (almost) the same peak RSS.
if [ "${TILELOC_SANITIZED:-0}" != 1 ] && [ -s "rss-cred-$n" ]; then
  for s in cred fuse; do
    a=$(tail -n 1 "rss-$s-$small"); b=$(tail -n 1 "rss-$s-$n")
    echo "$s peak RSS: $a KiB at $small records, $b KiB at $n"
    [ "$b" -le $(( a + 4096 )) ] || fail "tile$s memory grows with the stream: $a KiB -> $b KiB"
  done
fi
rm -f frames-*.jsonl cred-*.jsonl fused-*.jsonl

# Empty streams: no records in, no records out, exit 0 (stdin and a file); tilefuse without
# odometry has nothing to fuse and writes nothing.
: > empty.jsonl
printf '\n  \n\r\n' > blank.jsonl
tilesim --preset static --frames 1 --threads 1 -q -o run
gen 3 nores0.jsonl odom3.jsonl
tilecred -q nores0.jsonl -o nores.jsonl
for in in empty.jsonl blank.jsonl; do
  for cmd in "tileplan --calib run/calib-exact.json" "tilematch" "tilematch --calib run/calib-exact.json" "tilecred"; do
    expect_exit 0 $cmd "$in"
    [ ! -s last.out ] || fail "$cmd on $in wrote records"
    expect_exit 0 $cmd < "$in"
    [ ! -s last.out ] || fail "$cmd on stdin ($in) wrote records"
    expect_exit 0 $cmd -o out.jsonl "$in"
    [ -e out.jsonl ] && [ ! -s out.jsonl ] || fail "$cmd -o on $in: expected an empty output file"
    rm -f out.jsonl
  done
  expect_exit 0 tilefuse --odom "$in" --start 0,0,0 "$in"
  [ ! -s last.out ] || fail "tilefuse on empty streams wrote records"
  expect_exit 0 tilefuse --odom run/odom.jsonl --start 0,0,0 "$in"
  [ "$(wc -l < last.out)" -eq "$(grep -c . run/odom.jsonl)" ] || fail "tilefuse: odometry alone, one pose per sample"
  expect_exit 0 tilefuse --odom "$in" --start 0,0,0 nores.jsonl
  [ ! -s last.out ] || fail "tilefuse without odometry wrote records"
  expect_exit 3 tilecalib build --picks "$in" --out cal.json
  [ ! -e cal.json ] || fail "tilecalib build on no picks left a calibration"
done
echo ok
