#!/usr/bin/env bash
# The strong-edge guard on a hallway: five loop frames driving between walls (whose feet and
# baseboards are strong lines at 0.5 deg to the grid), priors = the true poses. Without the guard
# the shoulders of the wall lines pull the heading (measured 0.39 deg RMS); with it 0.19 deg.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset loop --frames 8 --threads 1 -o run -q
with_truth_priors run run/hall.jsonl 3
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --guard 0 --no-timing -o off.jsonl run/hall.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --no-timing -o on.jsonl run/hall.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --guard 1.5 --guard-radius 3 --no-timing -o on2.jsonl run/hall.jsonl
cmp on.jsonl on2.jsonl || fail "the defaults are not --guard 1.5 --guard-radius 3"
cat > rms.py <<'PY'
import json, math, sys
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
e = []
for line in open(sys.argv[1]):
    r = json.loads(line)
    assert r["match"]["ok"], r["match"]
    t = truth[r["frame"]]
    e.append(math.degrees(math.remainder(r["match"]["pose"]["theta"] - t["theta"], 2 * math.pi)))
assert len(e) == 5, len(e)
print("%.4f" % math.sqrt(sum(x * x for x in e) / len(e)))
PY
off=$(python3 rms.py off.jsonl) || fail "guard off: bad records"
on=$(python3 rms.py on.jsonl) || fail "guard on: bad records"
echo "heading error RMS: guard off $off deg, on $on deg"
python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); sys.exit(0 if b < 0.25 and a > 1.5 * b else 1)" "$off" "$on" \
  || fail "the guard does not remove the wall bias (off $off, on $on deg)"
# The guard needs --calib like every edge option.
expect_exit 2 tilematch --guard 2 run/hall.jsonl
expect_err 'need --calib'
