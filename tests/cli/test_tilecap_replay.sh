#!/usr/bin/env bash
# Replay reproduces a recorded run's frame records exactly (a tilesim run when tilesim is built,
# else a tiny run made here), copies images byte for byte, loops, replays image lists, and reports
# bad records (exit 3; --skip-invalid drops them with a count).
source "$TILELOC_SRC/tests/cli/lib.sh"

# A hand-made run: 4 small PGMs and records with extra fields that must survive.
mkdir -p hand/frames
python3 - <<'PY'
import json
recs = []
for i in range(4):
    w, h = 16, 8
    px = bytes(((r * 7 + c * 3 + 40 * i) % 256) for r in range(h) for c in range(w))
    with open("hand/frames/%06d.pgm" % i, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (w, h) + px)
    recs.append({"version": 1, "frame": i, "t": 0.05 * i, "image": "frames/%06d.pgm" % i,
                 "pixel": "gray8", "prior": {"x": 1.0, "y": 0.5, "theta": 0.25},
                 "sim": {"preset": "hand", "noise": {"read": 1.5}}})
with open("hand/frames.jsonl", "w") as f:
    for r in recs:
        f.write(json.dumps(r, separators=(",", ":")) + "\n")
PY
runs="hand"
if command -v tilesim >/dev/null; then
  tilesim --preset straight --frames 3 --threads 1 --no-calib-exact -q -o sim
  runs="hand sim"
else
  echo "note: tilesim not built; replaying the hand-made run only"
fi

for run in $runs; do
  n=$(wc -l < $run/frames.jsonl)
  # Records next to the original: byte-identical.
  expect_exit 0 tilecap -q --replay $run/frames.jsonl -o $run/replayed.jsonl
  cmp $run/frames.jsonl $run/replayed.jsonl || fail "$run: replay changed the records"
  # To stdout from inside the run directory: identical too.
  (cd $run && tilecap -q --replay frames.jsonl > stdout.jsonl)
  cmp $run/frames.jsonl $run/stdout.jsonl || fail "$run: replay to stdout changed the records"
  # Copied into another run directory: same records but "image", same image bytes.
  expect_exit 0 tilecap -q --replay $run/frames.jsonl --out-dir copy_$run/img -o copy_$run/frames.jsonl
  [ "$(jq_py copy_$run/frames.jsonl 'len(recs)')" -eq "$n" ] || fail "$run: copy count"
  python3 - "$run" <<'PY' || fail "$run: copied records differ"
import json, sys, filecmp, os
run = sys.argv[1]
a = [json.loads(l) for l in open(run + "/frames.jsonl")]
b = [json.loads(l) for l in open("copy_%s/frames.jsonl" % run)]
assert len(a) == len(b)
for x, y in zip(a, b):
    assert list(x.keys()) == list(y.keys()), (x.keys(), y.keys())
    for k in x:
        if k != "image":
            assert x[k] == y[k], k
    assert y["image"] == "img/%06d.pgm" % x["frame"], y["image"]
    assert filecmp.cmp(os.path.join(run, x["image"]), os.path.join("copy_" + run, y["image"]), shallow=False)
PY
done

# From stdin, image paths resolve against --root.
(cd hand && tilecap -q --replay - --root . < frames.jsonl > stdin.jsonl)
cmp hand/frames.jsonl hand/stdin.jsonl || fail "replay from stdin changed the records"

# --loop with --frames: frame and t continue.
expect_exit 0 tilecap -q --replay hand/frames.jsonl --loop --frames 10 -o hand/loop.jsonl
[ "$(jq_py hand/loop.jsonl '[r["frame"] for r in recs]')" = "[0, 1, 2, 3, 4, 5, 6, 7, 8, 9]" ] || fail "loop frames"
[ "$(jq_py hand/loop.jsonl 'round(recs[9]["t"], 6)')" = "0.45" ] || fail "loop t: $(jq_py hand/loop.jsonl 'recs[9]["t"]')"
[ "$(jq_py hand/loop.jsonl 'recs[9]["image"]')" = "frames/000001.pgm" ] || fail "loop image"

# --duration on the recorded clock: frames with t < 0.1 s after the first.
expect_exit 0 tilecap -q --replay hand/frames.jsonl --duration 0.1s -o dur.jsonl
[ "$(jq_py dur.jsonl 'len(recs)')" -eq 2 ] || fail "--duration"

# Image directory and glob: referenced in place, t = i / fps; converted as Bayer when asked.
expect_exit 0 tilecap -q --replay hand/frames --fps 10 -o list.jsonl
[ "$(jq_py list.jsonl '[r["image"] for r in recs][3]')" = "hand/frames/000003.pgm" ] || fail "image list path"
[ "$(jq_py list.jsonl 'round(recs[3]["t"], 6)')" = "0.3" ] || fail "image list t"
expect_exit 0 tilecap -q --replay 'hand/frames/00000[12].pgm' --sensor bayer-rggb --out-dir conv -o conv.jsonl
[ "$(jq_py conv.jsonl '[r["pixel"] for r in recs]')" = "['gray8', 'gray8']" ] || fail "bayer conversion pixel"
cmp -s conv/000000.pgm hand/frames/000001.pgm && fail "bayer conversion did not change the image"
expect_exit 0 tilecap -q --replay 'hand/frames/00000[12].pgm' --sensor bayer-rggb --raw --out-dir raw -o raw.jsonl
[ "$(jq_py raw.jsonl 'recs[0]["pixel"]')" = "bayer_rggb8" ] || fail "--raw pixel"
cmp raw/000000.pgm hand/frames/000001.pgm || fail "--raw must copy the mosaic unchanged"
expect_exit 2 tilecap -q --replay 'hand/frames/*.pgm' --sensor bayer-rggb
expect_err 'needs --out-dir'

# Bad input: a record without t (line 2) is exit 3 naming file, line and field ...
{ head -n 1 hand/frames.jsonl; echo '{"version":1,"frame":1,"image":"frames/000001.pgm"}'; tail -n 2 hand/frames.jsonl; } > hand/bad.jsonl
expect_exit 3 tilecap -q --replay hand/bad.jsonl -o bad_out.jsonl
expect_err 'bad.jsonl:2: t: missing'
[ ! -e bad_out.jsonl ] || [ "$(wc -l < bad_out.jsonl)" -eq 1 ] || fail "bad input output"
# ... and with --skip-invalid the good records all come through, with a count.
expect_exit 0 tilecap --replay hand/bad.jsonl --skip-invalid -o skip.jsonl
[ "$(jq_py skip.jsonl 'len(recs)')" -eq 3 ] || fail "--skip-invalid count"
expect_err 'skipped 1 invalid'
mkdir -p empty
expect_exit 3 tilecap -q --replay empty
expect_err 'no image files'
expect_exit 3 tilecap -q --replay 'hand/*.png'
expect_exit 4 tilecap -q --replay does_not_exist/
expect_exit 4 tilecap -q --replay missing.jsonl
echo "ok"
