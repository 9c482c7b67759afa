#!/usr/bin/env bash
# tileplan's strong-edge guard flags: on by default (= --guard 1.5 --guard-radius 3), --guard 0
# keeps the shoulder bands of the hallway's wall lines (more edge points), a wider radius drops
# more, and out-of-range values are usage errors.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset loop --frames 5 --threads 1 -o run -q
expect_exit 0 tileplan --calib run/calib-exact.json --no-timing -o on.jsonl run/frames.jsonl
expect_exit 0 tileplan --calib run/calib-exact.json --guard 1.5 --guard-radius 3 --no-timing -o on2.jsonl run/frames.jsonl
cmp on.jsonl on2.jsonl || fail "the defaults are not --guard 1.5 --guard-radius 3"
expect_exit 0 tileplan --calib run/calib-exact.json --guard 0 --no-timing -o off.jsonl run/frames.jsonl
expect_exit 0 tileplan --calib run/calib-exact.json --guard-radius 8 --no-timing -o wide.jsonl run/frames.jsonl
python3 - <<'PY' || fail "guard edge counts"
import json
def edges(f):
    return [json.loads(l)["plan"]["edges"] for l in open(f)]
off, on, wide = edges("off.jsonl"), edges("on.jsonl"), edges("wide.jsonl")
print("edge points: guard off", off, "on", on, "radius 8", wide)
assert len(on) == 5
# every frame of the hallway sees walls: the guard removes points, a wider guard more
assert all(a > b for a, b in zip(off, on)), (off, on)
assert all(b >= c for b, c in zip(on, wide)) and sum(wide) < sum(on), (on, wide)
# but it keeps the bulk of the floor's edges
assert sum(on) > 0.5 * sum(off), (on, off)
PY
expect_exit 2 tileplan --calib run/calib-exact.json --guard-radius 99 run/frames.jsonl
expect_exit 2 tileplan --calib run/calib-exact.json --guard -1 run/frames.jsonl
