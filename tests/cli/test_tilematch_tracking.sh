#!/usr/bin/env bash
# Tracking mode on a short tilesim loop (frames without priors): priors from odometry composed
# onto the last trusted pose; the matched poses against truth.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset loop --frames 6 --threads 1 -o run -q
start=$(python3 -c "
import json
t = [json.loads(l) for l in open('run/truth.jsonl')]
f = [r for r in t if r['kind'] == 'frame'][0]
print('%.6f,%.6f,%.8frad' % (f['x'] + 0.02, f['y'] - 0.02, f['theta'] + 0.005))")
expect_exit 0 tilematch --calib run/calib-exact.json --odom run/odom.jsonl --start "$start" -v -o out.jsonl run/frames.jsonl
expect_err 'trusted'
python3 - <<'PY' || fail "tracking poses are off"
import json, math
recs = [json.loads(l) for l in open("out.jsonl")]
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
assert len(recs) == 6
ok = 0
errs = []
for r in recs:
    m = r["match"]
    t = truth[r["frame"]]
    # the prior stays within a few cm of the truth thanks to odometry + re-anchoring
    assert abs(m["prior"]["x"] - t["x"]) < 0.05 and abs(m["prior"]["y"] - t["y"]) < 0.05, m["prior"]
    if not m["ok"]:
        continue
    ok += 1
    ex, ey = m["pose"]["x"] - t["x"], m["pose"]["y"] - t["y"]
    et = math.degrees(math.remainder(m["pose"]["theta"] - t["theta"], 2 * math.pi))
    print("frame %d: %.2f %.2f mm %.3f deg" % (r["frame"], ex * 1e3, ey * 1e3, et))
    # The hallway (walls, streaks) biases the heading by up to ~0.5 deg in the first frames
    # (measured); every frame must stay within 1/2 in and 0.7 deg, the RMS within 8 mm and 0.4 deg.
    assert abs(ex) < 0.0127 and abs(ey) < 0.0127 and abs(et) < 0.7, (ex, ey, et)
    errs.append((ex, ey, et))
assert ok >= 5, ok
rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v))
print("rms %.2f %.2f mm %.3f deg" % (rms([e[0] for e in errs]) * 1e3, rms([e[1] for e in errs]) * 1e3, rms([e[2] for e in errs])))
assert rms([e[0] for e in errs]) < 0.008 and rms([e[1] for e in errs]) < 0.008 and rms([e[2] for e in errs]) < 0.4
PY
# Odometry that does not cover the frames: exit 3 naming the time.
head -3 run/odom.jsonl > short.jsonl
expect_exit 3 tilematch --calib run/calib-exact.json --odom short.jsonl --start 0,0,0 run/frames.jsonl
expect_err 'outside the odometry span'
