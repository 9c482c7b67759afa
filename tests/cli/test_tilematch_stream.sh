#!/usr/bin/env bash
# tilematch streams (tileloc(7): one flush per record): a record leaves as soon as it and those
# before it are matched, on one thread and on a pool, without waiting for the input to end or for
# a batch to fill. The input holds back its second record for a few seconds; the first record's
# output must be there while it waits.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset noise --frames 3 --threads 1 -o run -q
for threads in 1 2; do
  rm -f out.jsonl
  ( head -1 run/frames.jsonl; sleep 6; tail -n +2 run/frames.jsonl ) |
    tilematch --calib run/calib-exact.json --root run --no-timing --threads "$threads" > out.jsonl &
  pid=$!
  # matching one frame takes well under a second; allow for a loaded machine
  for _ in $(seq 1 40); do
    [ -s out.jsonl ] && break
    sleep 0.1
  done
  lines=$(wc -l < out.jsonl)
  [ "$lines" -eq 1 ] || fail "--threads $threads: $lines records out while the input held back its second (expected 1)"
  wait "$pid" || fail "--threads $threads: tilematch failed"
  [ "$(wc -l < out.jsonl)" -eq 3 ] || fail "--threads $threads: expected 3 records at the end"
done
# the two runs' records are the same, in input order
tilematch --calib run/calib-exact.json --root run --no-timing --threads 1 run/frames.jsonl > one.jsonl
tilematch --calib run/calib-exact.json --root run --no-timing --threads 2 run/frames.jsonl > two.jsonl
cmp one.jsonl two.jsonl || fail "--threads 2 output differs from --threads 1"
cmp one.jsonl out.jsonl || fail "the held-back stream's output differs from the file's"
echo "ok"
