#!/usr/bin/env bash
# --realtime paces a replay by the recorded t: 10 frames recorded at 20 Hz (0.45 s from the first
# to the last) must not arrive faster than that (a loose lower bound; arrival times are taken
# by the reader, so start-up time does not count). --speed 2 halves it.
source "$TILELOC_SRC/tests/cli/lib.sh"
mkdir -p run/frames
python3 - <<'PY'
import json
with open("run/frames.jsonl", "w") as f:
    for i in range(10):
        with open("run/frames/%06d.pgm" % i, "wb") as g:
            g.write(b"P5\n4 2\n255\n" + bytes([i] * 8))
        f.write(json.dumps({"version": 1, "frame": i, "t": 100 + 0.05 * i,
                            "image": "frames/%06d.pgm" % i, "pixel": "gray8"}, separators=(",", ":")) + "\n")
PY
span() {  # runs tilecap "$@" and prints the time between the first and the last record's arrival
  python3 - "$@" <<'PY'
import subprocess, sys, time
p = subprocess.Popen(["tilecap", "-q"] + sys.argv[1:], stdout=subprocess.PIPE)
times = []
for line in p.stdout:
    times.append(time.monotonic())
rc = p.wait()
assert rc == 0, rc
assert len(times) == 10, len(times)
print("%.3f" % (times[-1] - times[0]))
PY
}
s1=$(span --replay run/frames.jsonl --realtime)
echo "realtime span: $s1 s (recorded 0.45 s)"
python3 -c "import sys; sys.exit(0 if $s1 >= 0.40 else 1)" || fail "--realtime delivered 10 frames at 20 Hz in $s1 s (< 0.4 s)"
s2=$(span --replay run/frames.jsonl --realtime --speed 2)
echo "realtime x2 span: $s2 s (recorded 0.225 s)"
python3 -c "import sys; sys.exit(0 if $s2 >= 0.20 else 1)" || fail "--speed 2 delivered in $s2 s (< 0.2 s)"
# The records are the same as without pacing.
tilecap -q --replay run/frames.jsonl > run/fast.jsonl
tilecap -q --replay run/frames.jsonl --realtime > run/paced.jsonl
cmp run/paced.jsonl run/fast.jsonl || fail "--realtime changed the records"
# Image lists are paced by t = i / fps.
s3=$(span --replay run/frames --fps 20 --realtime)
python3 -c "import sys; sys.exit(0 if $s3 >= 0.40 else 1)" || fail "image list at 20 fps took $s3 s"
expect_exit 2 tilecap --replay run/frames.jsonl --realtime --speed 0
echo "ok"
