#!/usr/bin/env bash
# Reliability: out-of-order timestamps get their documented handling.
#  - tileplan, tilematch (priors in the records) and tilecred are per-record stages: a shuffled
#    stream comes out in the same shuffled order with the same per-record results.
#  - tilefuse (tilefuse(1), "Latency"): a late measurement within --history rewinds the filter
#    and gives the in-order result; one older than the history is dropped and counted; odometry
#    out of order is an error naming file and line (no output file), or with --skip-invalid the
#    sample is dropped, never reordered.
source "$TILELOC_SRC/tests/cli/lib.sh"
tilesim --preset loop --frames 12 --threads 2 -q -o run
cd run
python3 - <<'PY'
import json
truth = {t["frame"]: t for t in map(json.loads, open("truth.jsonl")) if t["kind"] == "frame"}
recs = []
for l in open("frames.jsonl"):
    r = json.loads(l); t = truth[r["frame"]]
    r["prior"] = {"x": t["x"] + 0.01, "y": t["y"] - 0.01, "theta": t["theta"] + 0.0087}
    recs.append(r)
open("framesp.jsonl", "w").write("".join(json.dumps(r) + "\n" for r in recs))
order = [3, 0, 11, 5, 1, 2, 10, 4, 9, 6, 8, 7]
open("shuffled.jsonl", "w").write("".join(json.dumps(recs[i]) + "\n" for i in order))
PY
# sort_by_frame FILE: the records sorted by frame id (a record's bytes unchanged).
sort_by_frame() { python3 -c "
import json, sys
L = [l for l in open(sys.argv[1]) if l.strip()]
sys.stdout.write(''.join(sorted(L, key=lambda l: json.loads(l)['frame'])))" "$1"; }
frame_ids() { jq_py "$1" '[r["frame"] for r in recs]'; }

tileplan -q --calib calib-exact.json --no-timing --save-plan p framesp.jsonl > plan.jsonl
tileplan -q --calib calib-exact.json --no-timing --save-plan p shuffled.jsonl > plan-s.jsonl
[ "$(frame_ids plan-s.jsonl)" = "$(frame_ids shuffled.jsonl)" ] || fail "tileplan reordered the records"
sort_by_frame plan-s.jsonl | cmp -s - plan.jsonl || fail "tileplan results depend on the record order"
for th in 1 2; do
  tilematch -q --no-timing --threads $th plan.jsonl > m.jsonl
  tilematch -q --no-timing --threads $th plan-s.jsonl > m-s.jsonl
  [ "$(frame_ids m-s.jsonl)" = "$(frame_ids shuffled.jsonl)" ] || fail "tilematch --threads $th reordered the records"
  sort_by_frame m-s.jsonl | cmp -s - m.jsonl || fail "tilematch --threads $th results depend on the record order"
done
[ "$(jq_py m.jsonl 'sum(r["match"]["ok"] for r in recs)')" -ge 10 ] || fail "most frames should match"
tilecred -q m.jsonl > c.jsonl
tilecred -q m-s.jsonl > c-s.jsonl
sort_by_frame c-s.jsonl | cmp -s - c.jsonl || fail "tilecred results depend on the record order"
[ "$(jq_py c.jsonl 'sum(r["cred"]["x"]["trusted"] for r in recs)')" -ge 6 ] || fail "too few trusted measurements"

# tilefuse: measurements late by one frame (0.5 s < --history 2 s) give the in-order result.
tilefuse -q --odom odom.jsonl --output-rate odom c.jsonl > f.jsonl 2> /dev/null
python3 -c "
import json
L = open('c.jsonl').read().splitlines()
for i in range(2, len(L) - 1, 3): L[i], L[i + 1] = L[i + 1], L[i]
open('late.jsonl', 'w').write('\n'.join(L) + '\n')
L = open('c.jsonl').read().splitlines()
L.append(L.pop(1))   # frame 1 (t = 0.5 s) after frame 11 (t = 5.5 s): older than the history
open('stale.jsonl', 'w').write('\n'.join(L) + '\n')"
expect_exit 0 tilefuse --odom odom.jsonl --output-rate odom late.jsonl -o f-late.jsonl
expect_err "[1-9][0-9]* rewinds"
python3 - <<'PY' || fail "late measurements within the history must give the in-order result"
import json
a = [json.loads(l) for l in open("f.jsonl")]
b = [json.loads(l) for l in open("f-late.jsonl")]
assert len(a) == len(b) > 100, (len(a), len(b))
# The poses already written when a late measurement arrives cannot change; the later ones and the
# final state must equal the in-order run to rounding.
for k in ("x", "y", "theta"):
    assert abs(a[-1][k] - b[-1][k]) < 1e-9, (k, a[-1][k], b[-1][k])
assert all(abs(x - y) < 1e-12 for x, y in zip(a[-1]["cov"], b[-1]["cov"]))
assert all(a[i]["t"] == b[i]["t"] for i in range(len(a)))
PY
expect_exit 0 tilefuse --odom odom.jsonl --output-rate odom stale.jsonl -o f-stale.jsonl
expect_err "1 too old"
[ "$(grep -c . f-stale.jsonl)" -eq "$(grep -c . f.jsonl)" ] || fail "a stale measurement must not change the output count"
# Odometry: a sample going back in time is an error at its line; no output file.
python3 -c "
L = open('odom.jsonl').read().splitlines()
L[40], L[41] = L[41], L[40]
open('odom-bad.jsonl', 'w').write('\n'.join(L) + '\n')"
expect_exit 3 tilefuse --odom odom-bad.jsonl c.jsonl -o f-bad.jsonl
expect_err "odom-bad.jsonl:42: t: odometry out of order"
[ ! -e f-bad.jsonl ] || fail "partial output after an odometry error"
expect_exit 0 tilefuse --odom odom-bad.jsonl --skip-invalid c.jsonl -o f-skip.jsonl
[ "$(grep -c . f-skip.jsonl)" -eq $(( $(grep -c . f.jsonl) - 1 )) ] || fail "exactly one sample dropped"
jq_py f-skip.jsonl 'all(recs[i]["t"] < recs[i + 1]["t"] for i in range(len(recs) - 1))' | grep -q True \
  || fail "fused poses must stay in time order"
# Tracking mode (tilematch --odom) with frames out of time order: the prior comes from the
# odometry between the last trusted pose and the frame's time, whichever way that goes; the
# frame ids stay in input order and every record gets a match object.
start=$(python3 -c "
import json
f = [r for r in map(json.loads, open('truth.jsonl')) if r['kind'] == 'frame'][0]
print('%r,%r,%r' % (f['x'], f['y'], f['theta']))")
python3 -c "
import json
L = open('frames.jsonl').read().splitlines()
L[4], L[5] = L[5], L[4]
open('frames-swap.jsonl', 'w').write('\n'.join(L) + '\n')"
expect_exit 0 tilematch --no-timing --calib calib-exact.json --odom odom.jsonl --start "$start" frames-swap.jsonl -o tr.jsonl
[ "$(frame_ids tr.jsonl)" = "$(frame_ids frames-swap.jsonl)" ] || fail "tracking reordered the records"
jq_py tr.jsonl 'sum(r["match"]["ok"] for r in recs)'
echo ok
