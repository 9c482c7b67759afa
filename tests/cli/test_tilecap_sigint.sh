#!/usr/bin/env bash
# SIGINT / SIGTERM mid-run stop the capture cleanly: exit 0, every record complete and pointing at
# a complete image, frame numbers consecutive, the output file renamed into place, no temporary
# files left; a closed pipe (| head) ends the capture quietly. Uses the live test-pattern source.
source "$TILELOC_SRC/tests/cli/lib.sh"

check_run() {  # records file, image dir, width, height
  python3 - "$@" <<'PY'
import json, os, sys
recs_file, img_dir, w, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
data = open(recs_file, "rb").read()
assert data.endswith(b"\n"), "stream does not end with a complete line"
recs = [json.loads(l) for l in data.decode().splitlines()]
assert len(recs) >= 3, "only %d records" % len(recs)
base = os.path.dirname(os.path.abspath(recs_file)) if recs_file != "-" else "."
for i, r in enumerate(recs):
    assert list(r.keys())[:3] == ["version", "frame", "t"], r
    assert r["frame"] == i, (r["frame"], i)
    assert r["t_host"] >= r["t"] - 1e-6
    assert r["pixel"] == "gray8"
    p = os.path.join(base, r["image"])
    img = open(p, "rb").read()
    hdr = b"P5\n%d %d\n255\n" % (w, h)
    assert img.startswith(hdr) and len(img) == len(hdr) + w * h, p + " is not a complete PGM"
left = [f for f in os.listdir(img_dir) if f.startswith(".")]
assert not left, "temporary files left: %s" % left
print(len(recs))
PY
}

wait_for_images() {  # dir, count
  for _ in $(seq 1 200); do
    [ "$(ls "$1" 2>/dev/null | wc -l)" -ge "$2" ] && return 0
    sleep 0.1
  done
  fail "no images appeared in $1"
}

# SIGINT with --output FILE.
tilecap --source test --width 64 --height 48 --fps 50 --out-dir run/frames -o run/frames.jsonl 2>int.err &
pid=$!
wait_for_images run/frames 5
kill -INT $pid
set +e; wait $pid; rc=$?; set -e
[ "$rc" -eq 0 ] || { cat int.err; fail "tilecap exited $rc after SIGINT"; }
grep -q 'stopped by SIGINT' int.err || { cat int.err; fail "no stop summary"; }
n=$(check_run run/frames.jsonl run/frames 64 48) || fail "SIGINT output is not complete"
echo "SIGINT: $n complete records"
# The records replay cleanly into the rest of the pipe.
expect_exit 0 tilecap -q --replay run/frames.jsonl -o run/again.jsonl
cmp run/frames.jsonl run/again.jsonl || fail "records written before SIGINT do not replay identically"

# SIGTERM with records on stdout.
tilecap --source test --width 32 --height 16 --fps 50 --out-dir term > term.jsonl 2>term.err &
pid=$!
wait_for_images term 5
kill -TERM $pid
set +e; wait $pid; rc=$?; set -e
[ "$rc" -eq 0 ] || { cat term.err; fail "tilecap exited $rc after SIGTERM"; }
grep -q 'stopped by SIGTERM' term.err || { cat term.err; fail "no SIGTERM summary"; }
check_run term.jsonl term 32 16 >/dev/null || fail "SIGTERM output is not complete"

# A reader that goes away: tilecap stops quietly with status 0.
set +e
tilecap --source test --width 16 --height 8 --fps 100 --out-dir piped 2>pipe.err | head -n 3 > head.out
rcs=("${PIPESTATUS[@]}")
set -e
[ "${rcs[0]}" -eq 0 ] || { cat pipe.err; fail "tilecap exited ${rcs[0]} when the reader closed the pipe"; }
[ "$(wc -l < head.out)" -eq 3 ] || fail "head got $(wc -l < head.out) lines"
grep -q 'closed the pipe' pipe.err || { cat pipe.err; fail "no note about the closed pipe"; }

# --frames and --quiet on the live source.
expect_exit 0 tilecap -q --source test --width 16 --height 8 --fps 100 --frames 4 --out-dir q -o q.jsonl
[ ! -s last.err ] || fail "--quiet printed: $(cat last.err)"
[ "$(check_run q.jsonl q 16 8)" -eq 4 ] || fail "--frames 4"
echo "ok"
