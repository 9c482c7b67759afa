#!/usr/bin/env bash
# Reliability: a full disk or an unwritable output is reported (exit 4) and leaves no truncated
# file under the final name (the old file stays, no temporary is left); -o to a device or a FIFO
# writes in place and keeps the node. The full disk is a file-size limit (ulimit -f, SIGXFSZ
# ignored) so that it needs no special file system; /dev/full when it exists.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset static --frames 3 --threads 1 -q -o st
cd st
tileplan -q --calib calib-exact.json --no-timing --save-plan plans frames.jsonl > planned.jsonl
tilematch -q --no-timing planned.jsonl > matched.jsonl
[ "$(wc -c < planned.jsonl)" -gt 1536 ] || fail "need more than 1 KiB of records per tool for the size limit"
tilecred -q matched.jsonl > credited.jsonl

# full TOOL ARGS...: with a 1 KiB file-size limit, -o out.jsonl fails with exit 4, naming the
# file in the message; out.jsonl keeps its old content and no temporary is left in the directory.
full() {
  echo old > out.jsonl; : > last.err
  local before
  before=$(ls -A | sort)
  set +e
  ( ulimit -f 1; trap '' XFSZ; exec "$@" -o out.jsonl ) > /dev/null 2> last.err
  local got=$?
  set -e
  [ "$got" -eq 4 ] || { cat last.err >&2; fail "$1 under a full disk exited $got, expected 4"; }
  grep -Eq "out.jsonl: write failed" last.err || { cat last.err >&2; fail "$1: the write error does not name out.jsonl"; }
  [ "$(cat out.jsonl)" = old ] || fail "$1: out.jsonl was replaced by a truncated file"
  [ "$(ls -A | sort)" = "$before" ] || fail "$1: left files behind: $(ls -A)"
}
full tilematch -q --no-timing planned.jsonl
full tilematch -q --no-timing --calib calib-exact.json frames.jsonl
full tileplan -q --calib calib-exact.json --no-timing frames.jsonl
full tilecred -q matched.jsonl
full tilefuse -q --odom odom.jsonl --start 3.21,2.13,11deg credited.jsonl

# An output in a directory that does not exist, or whose directory is a file: exit 4, nothing made.
for o in nodir/out.jsonl matched.jsonl/out.jsonl; do
  expect_exit 4 tilecred -q matched.jsonl -o "$o"
  expect_err "out.jsonl"
done
[ ! -e nodir ] || fail "a directory was created"
# The output name is a directory: the rename fails, the directory stays as it was.
mkdir outdir
expect_exit 4 tilecred -q matched.jsonl -o outdir
[ -d outdir ] && [ -z "$(ls -A outdir)" ] || fail "outdir changed"
[ -z "$(ls -A | grep '\.tmp')" ] || fail "temporary left behind: $(ls -A | grep '\.tmp')"

# /dev/full: every write fails with ENOSPC, reported as exit 4; the device stays a device.
if [ -c /dev/full ] && [ -w /dev/full ]; then
  for cmd in "tilecred -q matched.jsonl" "tilematch -q --no-timing planned.jsonl" \
    "tilefuse -q --odom odom.jsonl --start 3.21,2.13,11deg credited.jsonl"; do
    expect_exit 4 $cmd -o /dev/full
    expect_err "/dev/full: write failed"
    expect_exit 4 sh -c "exec $cmd > /dev/full"
    expect_err "standard output: write failed"
  done
  # Documents and listings printed instead of records fail the same way (tilecred learn's report
  # without --report, tilesim's preset list and scene).
  for cmd in "tilecred learn -q --truth truth.jsonl -o learned.json matched.jsonl" "tilesim --list-presets" \
    "tilesim --preset static --print-scene"; do
    expect_exit 4 sh -c "exec $cmd > /dev/full"
    expect_err "standard output: write failed \\(closed pipe or full disk\\?\\)"
  done
  [ -c /dev/full ] || fail "/dev/full is no longer a device"
fi
# -o /dev/null and -o FIFO: written in place.
expect_exit 0 tilecred -q matched.jsonl -o /dev/null
[ -c /dev/null ] || fail "/dev/null is no longer a device"
mkfifo fifo
cat fifo > from-fifo.jsonl &
reader=$!
expect_exit 0 tilecred -q matched.jsonl -o fifo
wait $reader
[ -p fifo ] || fail "the FIFO was replaced"
cmp -s from-fifo.jsonl credited.jsonl || fail "records through the FIFO differ"
echo ok
