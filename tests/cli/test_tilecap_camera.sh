#!/usr/bin/env bash
# With real cameras only (skips, exit 77, on machines without one, such as CI):
# an IEEE-1394 camera delivers frames with increasing capture times before their receive times,
# a run stopped by SIGINT frees the bus so that the next run starts at once, and a V4L2 camera
# delivers frames too.
source "$TILELOC_SRC/tests/cli/lib.sh"
set +e
tilecap --list > list.out 2> list.err
set -e
have_dc=$(grep -c '^dc1394' list.out || true)
have_v4l2=$(grep -c '^v4l2' list.out || true)
if [ "$have_dc" -eq 0 ] && [ "$have_v4l2" -eq 0 ]; then
  echo "SKIP: no camera attached (tilecap --list: $(head -c 300 list.err))"
  exit 77
fi

check_live() {  # records file, expected count
  python3 - "$@" <<'PY'
import json, sys
recs = [json.loads(l) for l in open(sys.argv[1])]
assert len(recs) == int(sys.argv[2]), len(recs)
for a, b in zip(recs, recs[1:]):
    assert b["t"] > a["t"], "capture times must increase"
    assert b["frame"] == a["frame"] + 1
for r in recs:
    assert r["t_host"] - r["t"] > -0.001, "received before captured?"
    assert r["t_host"] - r["t"] < 2.0, "latency over 2 s"
PY
}

if [ "$have_dc" -gt 0 ]; then
  expect_exit 0 tilecap -q --frames 20 --out-dir dc -o dc.jsonl
  check_live dc.jsonl 20 || fail "dc1394 records"
  # Stopped by SIGINT mid-run, then started again: the bus must not be busy.
  tilecap -q --out-dir dc2 -o dc2.jsonl &
  pid=$!
  sleep 2
  kill -INT $pid
  wait $pid || fail "dc1394 run stopped by SIGINT exited $?"
  expect_exit 0 tilecap -q --frames 5 --out-dir dc3 -o dc3.jsonl
  check_live dc3.jsonl 5 || fail "dc1394 records after a SIGINT run"
  expect_exit 0 tilecap -q --frames 5 --raw --out-dir dcraw -o dcraw.jsonl
else
  echo "note: no IEEE-1394 camera; only the V4L2 part runs"
fi
if [ "$have_v4l2" -gt 0 ]; then
  dev=$(grep '^v4l2' list.out | head -n 1 | cut -f 2)
  expect_exit 0 tilecap -q --device "$dev" --frames 10 --out-dir uvc -o uvc.jsonl
  check_live uvc.jsonl 10 || fail "v4l2 records"
fi
echo "ok"
