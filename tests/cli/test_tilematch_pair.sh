#!/usr/bin/env bash
# The edge-pair line model of the refinement (the default) against the single-line model, on
# the first 16 frames of the loop preset at 2 frames/s, priors = the true poses. Along a grout
# line, stretches often show only one of its two edges; one line through the points leans to
# whichever edge shows, the pair model fits both edges and their separation. Measured when
# written: heading error RMS 0.227 -> 0.116 deg, position 5.0 -> 3.1 mm.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset loop --frames 16 --rate 2 --threads 1 -o run -q
with_truth_priors run run/pri.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --line-model single --no-timing -o single.jsonl run/pri.jsonl
expect_exit 0 tilematch --photometric off --calib run/calib-exact.json --no-timing -o pair.jsonl run/pri.jsonl
cat > errors.py <<'PY'
import json, math, sys
truth = {t["frame"]: t for t in map(json.loads, open("run/truth.jsonl")) if t["kind"] == "frame"}
h, p, sep = [], [], []
for rec in map(json.loads, open(sys.argv[1])):
    m = rec["match"]
    if not m["ok"]:
        continue
    t, q = truth[rec["frame"]], m["pose"]
    h.append(math.degrees(math.remainder(q["theta"] - t["theta"], 2 * math.pi)))
    p.append(1000 * math.hypot(q["x"] - t["x"], q["y"] - t["y"]))
    sep += [m["refine"].get("edge_offset_x", 0), m["refine"].get("edge_offset_y", 0)]
assert len(h) >= 14, len(h)
rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v))
print("%.4f %.3f %.4f %.4f" % (rms(h), rms(p), min(sep), max(sep)))
PY
read -r h1 p1 _ _ < <(python3 errors.py single.jsonl) || fail "single: bad records"
read -r h2 p2 smin smax < <(python3 errors.py pair.jsonl) || fail "pair: bad records"
echo "heading RMS: single $h1 deg, pair $h2 deg; position RMS: single $p1 mm, pair $p2 mm; edge half-separation $smin..$smax m"
python3 -c "import sys; h1, p1, h2, p2 = map(float, sys.argv[1:]); sys.exit(0 if h2 < 0.15 and h2 < 0.7 * h1 and p2 < p1 else 1)" "$h1" "$p1" "$h2" "$p2" \
  || fail "the edge-pair model is not better than one line (heading $h1 -> $h2 deg, position $p1 -> $p2 mm)"
# The single-line model reports no edge separation; the pair model's lies within the band.
python3 -c "import sys; a, b = map(float, sys.argv[1:]); sys.exit(0 if 0.003 < a and b < 0.02 else 1)" "$smin" "$smax" \
  || fail "edge half-separation out of range: $smin..$smax m"
if grep -q edge_offset single.jsonl; then fail "the single-line model reports an edge separation"; fi
