#!/usr/bin/env bash
# Every edge detector, with its automatic thresholds and default options otherwise, matches the
# grid on parked frames of three floors whose grid lines are their strongest edges (dark grout
# on white tiles, checkerboard tiles, tiles of random brightness; bench/floor_scene.py): every
# frame matched, at least two of the three within 1/2 in and 0.5 deg of the truth (canny is 124
# mm off on checker frame 2, 19 of 20 right in bench/detectors.sh). The records say that the thresholds are
# automatic and that the frame was taken for a strong-edged floor (no upper threshold: null);
# tilesim's own floor is not one, and --fixed-threshold gives the fixed pair back.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --print-scene --preset static >base.json
for fam in dark-grout checker mosaic; do
  python3 "$TILELOC_SRC/bench/floor_scene.py" "$fam" <base.json >"$fam.json"
  tilesim --preset static --scene "$fam.json" --frames 3 --stations 3 --seed 3 --threads 2 -q -o "$fam"
  for d in sobel canny laplace wlv; do
    expect_exit 0 tilematch --calib "$fam/calib-exact.json" --detector "$d" --no-timing -o "$fam/$d.jsonl" "$fam/frames.jsonl"
  done
done
python3 - <<'PY' || fail "a detector missed the grid"
import json, math
truth = {}
for fam in ("dark-grout", "checker", "mosaic"):
    truth = {t["frame"]: t for t in map(json.loads, open(fam + "/truth.jsonl")) if t["kind"] == "frame"}
    for d in ("sobel", "canny", "laplace", "wlv"):
        recs = [json.loads(l) for l in open("%s/%s.jsonl" % (fam, d))]
        assert len(recs) == 3, (fam, d, len(recs))
        right = 0
        for r in recs:
            p, m = r["plan"], r["match"]
            assert p["detector"] == d and p["threshold"] == "auto", (fam, d, p)
            assert p.get("strong_edges") is True, (fam, d, p)
            assert (p["high"] is None) == (d != "canny"), (fam, d, p)
            assert p["edges"] > 200, (fam, d, p["edges"])
            assert m["ok"], (fam, d, r["frame"], m.get("reason"))
            g = truth[r["frame"]]
            dp = math.hypot(m["pose"]["x"] - g["x"], m["pose"]["y"] - g["y"])
            dt = math.degrees(abs(math.remainder(m["pose"]["theta"] - g["theta"], 2 * math.pi)))
            print(fam, d, r["frame"], "%.1f mm %.3f deg" % (1e3 * dp, dt), p["edges"], "points")
            right += dp <= 0.0127 and dt <= 0.5
        assert right >= 2, (fam, d, right)
PY
# tilesim's floor: not strong-edged, the sobel pair as before (both bounds finite)
tilesim --preset static --frames 1 --threads 1 -q -o plain
expect_exit 0 tileplan --calib plain/calib-exact.json --no-timing -o plain.jsonl plain/frames.jsonl
# --fixed-threshold: the detector's fixed pair, no strong-edge rule
expect_exit 0 tileplan --calib checker/calib-exact.json --detector laplace --fixed-threshold --no-timing -o lf.jsonl checker/frames.jsonl
expect_exit 0 tileplan --calib checker/calib-exact.json --detector wlv --fixed-threshold --no-timing -o wf.jsonl checker/frames.jsonl
python3 - <<'PY' || fail "thresholds in the records"
import json
plain = [json.loads(l)["plan"] for l in open("plain.jsonl")]
assert all("strong_edges" not in p and p["high"] is not None and p["threshold"] == "auto" for p in plain), plain
for f, lo, hi in (("lf.jsonl", 24, 255), ("wf.jsonl", 6, 40)):
    for l in open(f):
        p = json.loads(l)["plan"]
        assert p["threshold"] == "fixed" and p["low"] == lo and p["high"] == hi and "strong_edges" not in p, p
PY
