#!/usr/bin/env bash
# tilematch on a tiny tilesim run with priors: both input paths (in-process --calib and tileplan's
# saved plan-view images), the pose errors against truth.jsonl, threads, determinism, overlays.
source "$TILELOC_SRC/tests/cli/lib.sh"
# The noise preset's sensor noise grows over the run: with 12 frames the first three are nearly clean.
tilesim --preset noise --frames 12 --threads 1 -o full -q
mkdir run
cp -r full/frames full/calib-exact.json full/calib-exact.bin full/truth.jsonl run/
head -3 full/frames.jsonl > run/frames.jsonl

expect_exit 0 tilematch --calib run/calib-exact.json --no-timing -o fast.jsonl run/frames.jsonl
cat > check.py <<'PY'
import json, math, sys
recs = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
assert len(recs) == 3, len(recs)
for r in recs:
    m = r["match"]
    assert m["ok"], m
    t = truth[r["frame"]]
    ex, ey = m["pose"]["x"] - t["x"], m["pose"]["y"] - t["y"]
    et = math.degrees(math.remainder(m["pose"]["theta"] - t["theta"], 2 * math.pi))
    print("frame %d: %.2f %.2f mm %.3f deg" % (r["frame"], ex * 1e3, ey * 1e3, et))
    # Nearly clean frames: measured 0-3.3 mm and < 0.1 deg; assert well inside 1/2 in and 0.25 deg.
    assert abs(ex) < 0.008 and abs(ey) < 0.008 and abs(et) < 0.25, (ex, ey, et)
    assert 0 <= m["grid"]["offset_x"] < 0.3048 and 0 <= m["grid"]["offset_y"] < 0.3048
    for k in ("theta", "x", "y"):
        cf = m["conf"][k]
        assert cf["step"] > 0 and len(cf["values"]) > 10
    assert len(m["conf"]["x"]["values"]) == 100 and abs(m["conf"]["x"]["period"] - 0.3048) < 1e-12
    assert len(m["conf"]["theta"]["values"]) == 41 and m["conf"]["theta"]["period"] == 0
    assert "time_ms" not in m
    assert r["version"] == 1 and list(r)[0] == "version" and "plan" in r and list(r)[-1] == "match"
PY
python3 check.py fast.jsonl || fail "in-process matches are off"

# Threads: same bytes.
expect_exit 0 tilematch --calib run/calib-exact.json --no-timing --threads 2 -o fast2.jsonl run/frames.jsonl
cmp fast.jsonl fast2.jsonl || fail "--threads 2 output differs"

# tileplan --save-plan then tilematch on the plan-view images: the same grid within a couple of mm.
expect_exit 0 tileplan --calib run/calib-exact.json --save-plan run/plan -o planned.jsonl run/frames.jsonl
# tileplan keeps paths relative to the frames' directory: read with --root there.
expect_exit 0 tilematch --root run --no-timing --overlay pics -o slow.jsonl planned.jsonl
python3 check.py slow.jsonl || fail "matches from plan-view images are off"
[ -s pics/match-000000.png ] && [ -s pics/modspace-000002.png ] || fail "overlay pictures missing"
expect_exit 0 tilematch --root run -o timed.jsonl planned.jsonl
python3 - <<'PY' || fail "time_ms missing"
import json
m = json.loads(open("timed.jsonl").readline())["match"]
assert m["time_ms"]["total"] > 0 and m["time_ms"]["hough"] > 0
PY
