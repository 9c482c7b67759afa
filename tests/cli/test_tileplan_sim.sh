# tileplan on a tiny tilesim run: plan object, pass-through, saved images, grid lines at their
# true robot-frame positions, byte-identical reruns.
source "$TILELOC_SRC/tests/cli/lib.sh"

tilesim --preset static --frames 2 --out run --threads 1 -q
expect_exit 0 tileplan --calib run/calib-exact.json --save-plan run/plan --preview run/prev --no-timing run/frames.jsonl
cp last.out run/plan.jsonl
[ "$(wc -l < run/plan.jsonl)" -eq 2 ] || fail "expected 2 records"
# pass-through: every input field unchanged and in order, "plan" appended last
python3 - run/frames.jsonl run/plan.jsonl <<'PY' || fail "pass-through"
import json, sys
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
for x, y in zip(a, b):
    assert list(y.keys()) == list(x.keys()) + ["plan"], (list(x.keys()), list(y.keys()))
    for k in x: assert x[k] == y[k], k
    p = y["plan"]
    assert p["detector"] == "sobel" and p["threshold"] == "auto", p
    assert 0 < p["low"] < p["high"], p
    assert p["edges"] > 2000, p
    assert p["image"] == "plan/plan-%06d.pgm" % y["frame"], p["image"]
    assert p["preview"] == "prev/preview-%06d.png" % y["frame"], p["preview"]
    assert "time_ms" not in p
    g = p["geometry"]
    assert abs(g["cell"] - 0.003048) < 1e-9 and abs(g["x_min"] - 0.4572) < 1e-9, g
PY
[ -s run/plan/plan-000000.pgm ] && [ -s run/prev/preview-000001.png ] || fail "images not written"
# The saved plan-view edges of frame 0, moved to the world with the true pose, pile up on the
# grid lines: the folded offsets of the edge cells show a clear excess within 1 cm of a line.
python3 - run/plan/plan-000000.pgm run/truth.jsonl run/plan.jsonl <<'PY' || fail "edges not on the true grid lines"
import json, math, sys
data = open(sys.argv[1], "rb").read()
# binary PGM: P5 W H MAX then bytes
parts = data.split(maxsplit=4)
assert parts[0] == b"P5"
w, h = int(parts[1]), int(parts[2]); px = parts[4]
assert len(px) == w * h
truth = [json.loads(l) for l in open(sys.argv[2])]
T = [t for t in truth if t["kind"] == "frame" and t["frame"] == 0][0]
g = json.loads(open(sys.argv[3]).readline())["plan"]["geometry"]
assert w == round((g["x_max"] - g["x_min"]) / g["cell"]) and h == round((g["y_max"] - g["y_min"]) / g["cell"])
P = 0.3048; c, s = math.cos(T["theta"]), math.sin(T["theta"])
n = near = 0
for r in range(h):
    row = px[r * w:(r + 1) * w]
    y = g["y_max"] - (r + 0.5) * g["cell"]
    for col in range(w):
        if row[col] == 0: continue
        x = g["x_min"] + (col + 0.5) * g["cell"]
        wx, wy = T["x"] + c * x - s * y, T["y"] + s * x + c * y
        dx = abs((wx + P / 2) % P - P / 2); dy = abs((wy + P / 2) % P - P / 2)
        n += 1
        near += min(dx, dy) < 0.01
uniform = 1 - (1 - 2 * 0.01 / P) ** 2
lift = near / n / uniform
print("edge cells", n, "near", near, "lift %.2f" % lift)
assert n > 2000 and lift > 1.3, lift
PY
# byte-identical rerun (images too)
cp run/plan/plan-000001.pgm first.pgm
expect_exit 0 tileplan --calib run/calib-exact.json --save-plan run/plan --preview run/prev --no-timing run/frames.jsonl
cmp -s last.out run/plan.jsonl || fail "rerun differs"
cmp -s first.pgm run/plan/plan-000001.pgm || fail "plan image differs on rerun"
# stdin with --root: same images found, saved paths relative to the root
expect_exit 0 tileplan --calib run/calib-exact.json --save-plan run/plan --preview run/prev --no-timing --root run -o out.jsonl < run/frames.jsonl
cmp -s out.jsonl run/plan.jsonl || fail "stdin + --root differs from the file input"
