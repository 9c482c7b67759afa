#!/usr/bin/env bash
# The edge polarity on camera frames: tilematch --calib measures it per line family, mends a fit
# that sits one edge off its grout lines (seed-1 noise frame 19: 17 mm off in x without the
# polarity), and tilecred orients it to the floor's grout and tests it.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset noise --frames 20 --threads 1 -o run -q
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --no-timing -o pol.jsonl run/frames.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --no-polarity --no-timing -o nopol.jsonl run/frames.jsonl
cat > check.py <<'PY'
import json, math, sys
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
def rows(p):
    out = {}
    for line in open(p):
        r = json.loads(line)
        m = r["match"]
        assert m["ok"], (p, r["frame"])
        t = truth[r["frame"]]
        out[r["frame"]] = (abs(m["pose"]["x"] - t["x"]) * 1e3, abs(m["pose"]["y"] - t["y"]) * 1e3, m["refine"])
    return out
pol, nopol = rows("pol.jsonl"), rows("nopol.jsonl")
assert len(pol) == len(nopol) == 20
for f, (ex, ey, ref) in pol.items():
    assert -1 <= ref["polarity_x"] <= 1 and -1 <= ref["polarity_y"] <= 1, (f, ref)
    # dark grout: every family's fitted edges show it once the fit is mended
    assert ref["polarity_x"] > 0.3 and ref["polarity_y"] > 0.3, (f, ref["polarity_x"], ref["polarity_y"])
    assert "polarity_x" not in nopol[f][2], f
ex, ey, _ = pol[19]
ex0 = nopol[19][0]
print("frame 19: x error %.1f mm with the polarity, %.1f mm without" % (ex, ex0))
assert ex < 6 and ex0 > 12.7, (ex, ex0)
worst = max(max(v[0], v[1]) for v in pol.values())
worst0 = max(max(v[0], v[1]) for v in nopol.values())
print("worst position error: %.1f mm with, %.1f mm without" % (worst, worst0))
assert worst < 12.7
PY
python3 check.py || fail "the polarity did not mend the one-edge-off fit, or is out of range"

# The pipe: tileplan --save-plan writes a gradient image beside each plan-view image, and
# tilematch reads it, so the plan-view path has the polarity (and mends frame 19) too.
expect_exit 0 tileplan --calib run/calib-exact.json --save-plan run/plan --no-timing -o planned.jsonl run/frames.jsonl
[ -f run/plan/grad-000019.pgm ] || fail "tileplan --save-plan wrote no gradient image"
expect_exit 0 tilematch --root run --no-timing -o pipe.jsonl planned.jsonl
expect_exit 0 tilematch --root run --no-polarity --no-timing -o pipe0.jsonl planned.jsonl
expect_exit 0 tileplan --calib run/calib-exact.json --save-plan run/plan0 --no-polarity --no-timing -o planned0.jsonl \
  run/frames.jsonl
[ -e run/plan0/grad-000019.pgm ] && fail "tileplan --no-polarity wrote a gradient image"
python3 - <<'PY' || fail "the plan-view path lost the polarity"
import json
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
fast = {json.loads(l)["frame"]: json.loads(l)["match"] for l in open("pol.jsonl")}
for name, want in (("pipe.jsonl", True), ("pipe0.jsonl", False)):
    for line in open(name):
        r = json.loads(line)
        m = r["match"]
        assert ("polarity_x" in m["refine"]) == want, (name, r["frame"])
        if want:  # as from the camera frames, to the cells' rounding
            for k in ("polarity_x", "polarity_y"):
                assert abs(m["refine"][k] - fast[r["frame"]]["refine"][k]) < 0.1, (r["frame"], k)
        if r["frame"] == 19:
            ex = abs(m["pose"]["x"] - truth[19]["x"]) * 1e3
            print("%s frame 19: x error %.1f mm" % (name, ex))
            assert (ex < 6) == want, ex
for line in open("planned0.jsonl"):
    assert "gradient_image" not in json.loads(line)["plan"]
PY

# tilecred reports the oriented polarity; on this floor of dark grout "light" turns it negative,
# and a bound on it then untrusts every x
expect_exit 0 tilecred -q -o cred.jsonl pol.jsonl
python3 -c '
import json
for line in open("cred.jsonl"):
    c = json.loads(line)["cred"]
    assert c["x"]["polarity"] > 0.3 and c["theta"]["polarity"] >= c["x"]["polarity"], c
' || fail "tilecred did not report the polarities"
expect_exit 0 tilecred -q --grout light --x-polarity-min 0 -o light.jsonl pol.jsonl
python3 -c '
import json
for line in open("light.jsonl"):
    c = json.loads(line)["cred"]
    assert c["x"]["polarity"] < -0.3 and not c["x"]["trusted"], c
' || fail "--grout light did not flip the polarity, or --x-polarity-min did not untrust x"
expect_exit 0 tilecred -q --x-polarity-min 0.99 -o strict.jsonl nopol.jsonl
python3 -c '
import json
n = 0
for line in open("strict.jsonl"):
    c = json.loads(line)["cred"]
    assert c["x"]["polarity"] is None, c
    n += c["x"]["trusted"]
assert n > 10, n
' || fail "matches without polarities were tested on it"
expect_exit 2 tilecred --grout grey pol.jsonl
expect_err 'grout'
expect_exit 2 tilecred --x-polarity-min 1.5 pol.jsonl
expect_err 'polarity-min'
