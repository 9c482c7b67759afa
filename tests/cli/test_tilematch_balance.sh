#!/usr/bin/env bash
# The side balance of the refinement on eight frames of the static preset (priors = the true
# poses). Vignetting and the range-dependent footprint make one edge of the grout lines pass
# more points than the other; the plain fit then puts the robot about 2 mm behind its true
# position (forward error, robot frame); the balanced offsets remove most of it. (The default
# edge-pair model does not need the balance; this is the single-line model.)
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset static --frames 8 --threads 1 -o run -q
with_truth_priors run run/still.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --line-model single --no-side-balance --no-timing -o plain.jsonl run/still.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --line-model single --no-timing -o balanced.jsonl run/still.jsonl
cat > forward.py <<'PY'
import json, math, sys
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
e = []
for line in open(sys.argv[1]):
    r = json.loads(line)
    if not r["match"]["ok"]:
        continue
    t, p = truth[r["frame"]], r["match"]["pose"]
    e.append(1000 * ((p["x"] - t["x"]) * math.cos(t["theta"]) + (p["y"] - t["y"]) * math.sin(t["theta"])))
assert len(e) >= 6, len(e)
print("%.3f" % (sum(e) / len(e)))
PY
plain=$(python3 forward.py plain.jsonl) || fail "plain: bad records"
balanced=$(python3 forward.py balanced.jsonl) || fail "balanced: bad records"
echo "mean forward error: plain $plain mm, balanced $balanced mm"
python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); sys.exit(0 if a < -1.2 and abs(b) < 1.0 else 1)" "$plain" "$balanced" \
  || fail "the side balance does not remove the forward bias (plain $plain, balanced $balanced mm)"
