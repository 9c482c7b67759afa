#!/usr/bin/env bash
# tilematch's error handling: usage errors, missing priors and plan images, mismatched images,
# empty edge maps (a documented no-result record), priors out of range, --skip-invalid.
source "$TILELOC_SRC/tests/cli/lib.sh"
python3 - <<'PY'
import json
# A plan-view edge image with no edges (default geometry: 1000 x 900 cells).
with open("empty.pgm", "wb") as f:
    f.write(b"P5\n1000 900\n255\n" + bytes(1000 * 900))
with open("small.pgm", "wb") as f:
    f.write(b"P5\n10 10\n255\n" + bytes(100))
geo = {"x_min": 0.4572, "x_max": 3.5052, "y_min": -1.3716, "y_max": 1.3716, "cell": 0.003048}
prior = {"x": 1.0, "y": 2.0, "theta": 0.1}
def rec(i, **kw):
    r = {"version": 1, "frame": i, "t": 0.1 * i}
    r.update(kw)
    return json.dumps(r)
open("empty.jsonl", "w").write(rec(0, prior=prior, plan={"image": "empty.pgm", "geometry": geo}) + "\n")
open("noprior.jsonl", "w").write(rec(0, plan={"image": "empty.pgm", "geometry": geo}) + "\n"
                                 + rec(1, prior=prior, plan={"image": "empty.pgm", "geometry": geo}) + "\n")
open("noimage.jsonl", "w").write(rec(0, prior=prior, image="frames/x.pgm") + "\n")
open("missing.jsonl", "w").write(rec(0, prior=prior, plan={"image": "nothere.pgm", "geometry": geo}) + "\n")
open("small.jsonl", "w").write(rec(0, prior=prior, plan={"image": "small.pgm", "geometry": geo}) + "\n")
open("badprior.jsonl", "w").write(rec(0, prior={"x": 1.0, "y": "a", "theta": 0}, plan={"image": "empty.pgm", "geometry": geo}) + "\n")
PY

# An empty edge map is a record with ok false, not an error.
expect_exit 0 tilematch -o out.jsonl empty.jsonl
[ "$(jq_py out.jsonl 'recs[0]["match"]["ok"]')" = False ] || fail "empty edge map not ok:false"
[ "$(jq_py out.jsonl 'recs[0]["match"]["reason"]')" = "no edge points" ] || fail "reason"
[ "$(jq_py out.jsonl '"pose" in recs[0]["match"]')" = False ] || fail "pose given without a result"

# Missing prior without tracking mode: exit 3 naming file, line and field; --skip-invalid drops it.
expect_exit 3 tilematch noprior.jsonl
expect_err 'noprior.jsonl:1: prior: missing'
expect_exit 0 tilematch --skip-invalid -o skipped.jsonl noprior.jsonl
expect_err 'skipped 1 invalid record'
[ "$(wc -l < skipped.jsonl)" -eq 1 ] || fail "--skip-invalid kept the wrong records"

expect_exit 3 tilematch badprior.jsonl
expect_err 'badprior.jsonl:1: prior.y'
expect_exit 3 tilematch noimage.jsonl
expect_err 'noimage.jsonl:1: plan.image: missing .*--calib'
expect_exit 3 tilematch missing.jsonl
expect_err 'nothere.pgm'
expect_exit 3 tilematch small.jsonl
expect_err 'small.jsonl:1: plan.image: .*10x10'

# Usage errors.
expect_exit 2 tilematch --odom odom.jsonl empty.jsonl
expect_err 'go together'
expect_exit 2 tilematch --alpha 2 empty.jsonl
expect_err 'alpha'
expect_exit 2 tilematch --window 50deg empty.jsonl
expect_exit 2 tilematch --low 5 empty.jsonl
expect_err 'need --calib'
# Missing calibration file.
set +e
tilematch --calib nothere.json noimage.jsonl > /dev/null 2> last.err
rc=$?
set -e
[ "$rc" -eq 3 ] || [ "$rc" -eq 4 ] || fail "missing calibration exited $rc"
expect_err 'nothere.json'
