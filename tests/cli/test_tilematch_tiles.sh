#!/usr/bin/env bash
# Other tiles than 12 in: tilesim noise runs on 0.6 x 0.3 m rectangular and 0.5 m square tiles at
# random headings, priors within 12 cm and 1.5 deg, matched with the defaults and the tile flags.
# On the frames with a read noise below 8 DN no frame may be off by more than 1/2 in or 0.5 deg
# (a wrong alias of either period, a rectangular tile's 180 deg ambiguity taken for 90), and
# tilecred may trust no wrong axis on any frame.
source "$TILELOC_SRC/tests/cli/lib.sh"
check_tiles() {  # NAME TILE-FLAGS...
  local name=$1; shift
  tilesim --preset noise --frames 60 --seed 9 "$@" --threads 2 -o "$name" -q
  python3 - "$name" <<'PY'
import json, math, random, sys
run = sys.argv[1]
random.seed(11)
truth = {t["frame"]: t for t in map(json.loads, open(run + "/truth.jsonl")) if t["kind"] == "frame"}
with open(run + "/priors.jsonl", "w") as f:
    for line in open(run + "/frames.jsonl"):
        r = json.loads(line)
        t = truth[r["frame"]]
        a, d = random.uniform(0, 2 * math.pi), 0.12 * math.sqrt(random.random())
        r["prior"] = {"x": t["x"] + d * math.cos(a), "y": t["y"] + d * math.sin(a),
                      "theta": t["theta"] + math.radians(random.uniform(-1.5, 1.5))}
        f.write(json.dumps(r) + "\n")
PY
  expect_exit 0 tilematch --calib "$name/calib-exact.json" "$@" --no-timing -o "$name/match.jsonl" "$name/priors.jsonl"
  expect_exit 0 tilecred -o "$name/cred.jsonl" "$name/match.jsonl"
  python3 - "$name" <<'PY' || fail "$name: matches off"
import json, math, sys
run = sys.argv[1]
truth = {t["frame"]: t for t in map(json.loads, open(run + "/truth.jsonl")) if t["kind"] == "frame"}
easy = off = false_trusts = trusted = 0
headings = set()
for line in open(run + "/cred.jsonl"):
    r = json.loads(line)
    m, t = r["match"], truth[r["frame"]]
    headings.add(round(math.degrees(t["theta"]) / 45))
    quiet = r["sim"]["noise"]["read"] < 8
    easy += quiet
    if not m["ok"]:
        off += quiet
        continue
    e = [m["pose"]["x"] - t["x"], m["pose"]["y"] - t["y"], math.remainder(m["pose"]["theta"] - t["theta"], 2 * math.pi)]
    bad = [abs(e[0]) > 0.0127, abs(e[1]) > 0.0127, abs(e[2]) > math.radians(0.5)]
    if quiet and any(bad):
        off += 1
        print("%s frame %d: off by %.1f %.1f mm %.2f deg" % (run, r["frame"], e[0] * 1e3, e[1] * 1e3, math.degrees(e[2])))
    c = r["cred"]
    trusted += all(c[a]["trusted"] for a in ("x", "y", "theta"))
    false_trusts += any(c[a]["trusted"] and b for a, b in zip(("x", "y", "theta"), bad))
print("%s: %d frames below 8 DN, %d off or without a result; %d trusted, %d false trusts; %d heading octants" % (
    run, easy, off, trusted, false_trusts, len(headings)))
assert easy >= 30 and len(headings) >= 5, (easy, headings)
assert off == 0 and false_trusts == 0, (off, false_trusts)
assert trusted >= 40, trusted
PY
}
check_tiles rect --tile-x 0.6m --tile-y 0.3m
check_tiles square50 --tile 0.5m
