#!/usr/bin/env bash
# Reliability: the same input and options give byte-identical output, run after run and single-
# vs multi-threaded, for every tool of the pipeline (tilesim, tileplan, tilematch, tilecred,
# tilefuse; tilecalib build too). tileplan and tilematch write measured times (time_ms) unless
# --no-timing: with it the bytes are identical; without it everything but time_ms is.
source "$TILELOC_SRC/tests/cli/lib.sh"
same() { cmp -s "$1" "$2" || fail "$3: $1 and $2 differ"; }
# same_but_timing A B WHAT: identical after deleting every time_ms object.
same_but_timing() {
  python3 - "$1" "$2" <<'PY' || fail "$3: $1 and $2 differ in more than time_ms"
import json, sys
def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items() if k != "time_ms"}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o
a, b = ([strip(json.loads(l)) for l in open(p) if l.strip()] for p in sys.argv[1:3])
assert len(a) == len(b) and a, (len(a), len(b))
for i, (x, y) in enumerate(zip(a, b)):
    assert json.dumps(x) == json.dumps(y), "record %d" % i
PY
}

# tilesim: one thread and two give the same run (records, images, calibration).
tilesim --preset loop --frames 6 --threads 1 -q -o a
tilesim --preset loop --frames 6 --threads 2 -q -o b
for f in $(cd a && find . -type f ! -name run.json | sort); do
  same "a/$f" "b/$f" "tilesim --threads 1 vs 2"
done
[ "$(cd a && find . -type f | sort)" = "$(cd b && find . -type f | sort)" ] || fail "tilesim: different files"
[ "$(ls a/frames | wc -l)" -eq 6 ] || fail "tilesim: 6 frames expected"
# run.json is compared too, except for fields that describe the run itself (threads, timing).
python3 - <<'PY' || fail "tilesim: run.json differs beyond threads/timing"
import json
a, b = json.load(open("a/run.json")), json.load(open("b/run.json"))
def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items() if k not in ("threads", "time_ms", "seconds", "elapsed")}
    return o
diff = sorted(k for k in set(a) | set(b) if strip(a.get(k)) != strip(b.get(k)))
print("run.json keys differing between --threads 1 and 2:", diff or "none")
assert not diff, diff
PY

cd a
# The loop preset has no priors (it is a tracking run): give each frame one from the truth, a
# centimetre and half a degree off, for the prior-driven (multi-threaded) path.
python3 - <<'PY'
import json
truth = {t["frame"]: t for t in map(json.loads, open("truth.jsonl")) if t["kind"] == "frame"}
with open("framesp.jsonl", "w") as out:
    for l in open("frames.jsonl"):
        r = json.loads(l); t = truth[r["frame"]]
        r["prior"] = {"x": t["x"] + 0.01, "y": t["y"] - 0.01, "theta": t["theta"] + 0.0087}
        out.write(json.dumps(r) + "\n")
PY
# tileplan: twice, byte-identical with --no-timing (plan images too); without it all but time_ms.
tileplan -q --calib calib-exact.json --no-timing --save-plan p1 framesp.jsonl > plan1.jsonl
tileplan -q --calib calib-exact.json --no-timing --save-plan p2 framesp.jsonl > plan2.jsonl
sed 's#"p2/#"p1/#g' plan2.jsonl > plan2n.jsonl
same plan1.jsonl plan2n.jsonl "tileplan reruns"
for f in $(ls p1); do same "p1/$f" "p2/$f" "tileplan plan images"; done
tileplan -q --calib calib-exact.json frames.jsonl > plan1t.jsonl
tileplan -q --calib calib-exact.json frames.jsonl > plan2t.jsonl
jq_py plan1t.jsonl 'all("time_ms" in r["plan"] for r in recs)' | grep -q True || fail "tileplan writes time_ms by default"
same_but_timing plan1t.jsonl plan2t.jsonl "tileplan reruns with timing"

# tilematch: threads 1, 2 and 2 again, on tileplan's records and in-process through --calib.
tilematch -q --no-timing --threads 1 plan1.jsonl > m1.jsonl
tilematch -q --no-timing --threads 2 plan1.jsonl > m2.jsonl
tilematch -q --no-timing --threads 2 plan1.jsonl > m3.jsonl
same m1.jsonl m2.jsonl "tilematch --threads 1 vs 2"
same m2.jsonl m3.jsonl "tilematch reruns"
[ "$(jq_py m1.jsonl 'sum(r["match"]["ok"] for r in recs)')" -ge 5 ] || fail "tilematch: most frames should match"
tilematch -q --no-timing --threads 1 --calib calib-exact.json framesp.jsonl > mc1.jsonl
tilematch -q --no-timing --threads 2 --calib calib-exact.json framesp.jsonl > mc2.jsonl
same mc1.jsonl mc2.jsonl "tilematch --calib --threads 1 vs 2"
tilematch -q --threads 2 plan1.jsonl > m1t.jsonl
same_but_timing m1.jsonl m1t.jsonl "tilematch with and without --no-timing"
# Tracking mode (sequential by design): reruns.
start=$(python3 -c "
import json
t = [json.loads(l) for l in open('truth.jsonl')]; f = [r for r in t if r['kind'] == 'frame'][0]
print('%r,%r,%r' % (f['x'], f['y'], f['theta']))")
tilematch -q --no-timing --calib calib-exact.json --odom odom.jsonl --start "$start" frames.jsonl > tr1.jsonl
tilematch -q --no-timing --calib calib-exact.json --odom odom.jsonl --start "$start" frames.jsonl > tr2.jsonl
same tr1.jsonl tr2.jsonl "tilematch tracking reruns"

# tilecred and tilefuse: reruns (single-threaded tools), records and reports.
tilecred -q m1.jsonl > c1.jsonl
tilecred -q m1.jsonl > c2.jsonl
same c1.jsonl c2.jsonl "tilecred reruns"
tilecred -q mc2.jsonl > cc.jsonl
tilefuse -q --odom odom.jsonl --report r1.json c1.jsonl > f1.jsonl
tilefuse -q --odom odom.jsonl --report r2.json c1.jsonl > f2.jsonl
same f1.jsonl f2.jsonl "tilefuse reruns"
same r1.json r2.json "tilefuse --report reruns"
[ "$(grep -c . f1.jsonl)" -ge 50 ] || fail "tilefuse: expected a pose per odometry sample"
tilefuse -q --odom odom.jsonl --output-rate frames cc.jsonl > ff1.jsonl
tilefuse -q --odom - --output-rate frames cc.jsonl < odom.jsonl > ff2.jsonl
same ff1.jsonl ff2.jsonl "tilefuse odometry from a file vs stdin"
cd ..

# tilecalib build: reruns give the same table and report.
tilesim --preset calib --snapshots 2 --threads 1 -q -o cal
tilecalib build --picks cal/picks.jsonl --out cal1.json --report rep1.json -q
tilecalib build --picks cal/picks.jsonl --out cal2.json --report rep2.json -q
same cal1.bin cal2.bin "tilecalib build reruns (table)"
sed 's/cal2\.bin/cal1.bin/' cal2.json > cal2n.json
same cal1.json cal2n.json "tilecalib build reruns (metadata)"
# The reports name their own output; with --no-timing nothing else differs.
tilecalib build --picks cal/picks.jsonl --out cal1.json --report rep1.json --no-timing -q
tilecalib build --picks cal/picks.jsonl --out cal2.json --report rep2.json --no-timing -q
sed 's/cal2\.json/cal1.json/' rep2.json > rep2n.json
same rep1.json rep2n.json "tilecalib build --no-timing reruns (report)"
grep -q build_ms rep1.json && fail "tilecalib build --no-timing: the report has build_ms"
tilecalib build --picks cal/picks.jsonl --out cal3.json --report rep3.json -q
grep -q build_ms rep3.json || fail "tilecalib build: the report lacks build_ms"
echo ok
