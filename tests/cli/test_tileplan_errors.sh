# tileplan's documented errors: wrong image size, unreadable image, Bayer flag on a colour
# image (exit 3, file:line: field), --skip-invalid, missing --calib (exit 2), missing calib (4).
source "$TILELOC_SRC/tests/cli/lib.sh"

tilesim --preset static --frames 1 --out run --threads 1 -q
img=$(python3 -c "import json; print(json.loads(open('run/frames.jsonl').readline())['image'])")
# a 320x240 gray image, a colour PPM, a corrupt file
python3 - <<'PY'
open("run/small.pgm", "wb").write(b"P5 320 240 255\n" + bytes(320 * 240))
open("run/colour.ppm", "wb").write(b"P6 640 480 255\n" + bytes(640 * 480 * 3))
open("run/junk.pgm", "wb").write(b"P5 garbage")
PY
good=$(head -1 run/frames.jsonl)
mk() { python3 -c "import json,sys; r=json.loads(sys.argv[1]); r.update(json.loads(sys.argv[2])); print(json.dumps(r))" "$good" "$1"; }

{ echo "$good"; mk '{"image":"small.pgm"}'; } > run/size.jsonl
expect_exit 3 tileplan --calib run/calib-exact.json run/size.jsonl
expect_err '^tileplan: run/size.jsonl:2: image: .*small.pgm is 320x240 but .*calib-exact.json is for 640x480'
[ "$(wc -l < last.out)" -eq 1 ] || fail "the good record before the error must have been written"

mk '{"image":"junk.pgm"}' > run/junk.jsonl
expect_exit 3 tileplan --calib run/calib-exact.json run/junk.jsonl
expect_err 'run/junk.jsonl:1: image: .*junk.pgm: unreadable or corrupt image'

mk '{"image":"missing.pgm"}' > run/missing.jsonl
expect_exit 3 tileplan --calib run/calib-exact.json run/missing.jsonl
expect_err 'run/missing.jsonl:1: image: .*missing.pgm: image not found'

mk '{"image":"colour.ppm","pixel":"bayer_rggb8"}' > run/bayer.jsonl
expect_exit 3 tileplan --calib run/calib-exact.json run/bayer.jsonl
expect_err 'run/bayer.jsonl:1: pixel: "bayer_rggb8" but .*colour.ppm has 3 channels'

mk '{"pixel":"rgb8"}' > run/pixel.jsonl
expect_exit 3 tileplan --calib run/calib-exact.json run/pixel.jsonl
expect_err 'run/pixel.jsonl:1: pixel: unknown pixel format'

# direction filter needs prior.theta
python3 -c "import json,sys; r=json.loads(sys.argv[1]); r.pop('prior',None); print(json.dumps(r))" "$good" > run/noprior.jsonl
expect_exit 3 tileplan --calib run/calib-exact.json --direction-filter 10deg run/noprior.jsonl
expect_err 'run/noprior.jsonl:1: prior.theta: missing'

# --skip-invalid drops the bad records with a count
cat run/size.jsonl run/junk.jsonl run/bayer.jsonl > run/mixed.jsonl
echo "$good" >> run/mixed.jsonl
expect_exit 0 tileplan --calib run/calib-exact.json --skip-invalid run/mixed.jsonl
[ "$(wc -l < last.out)" -eq 2 ] || fail "expected the 2 good records"
expect_err 'skipped 3 invalid record'

# a Bayer frame of the right size works and says so
tilesim --preset static --frames 1 --out bay --bayer --threads 1 -q
expect_exit 0 tileplan --calib bay/calib-exact.json --bayer demosaic bay/frames.jsonl
python3 -c "import json; p=json.loads(open('last.out').readline())['plan']; assert p['pixel']=='bayer_rggb8' and p['bayer']=='demosaic' and p['edges']>1000, p" || fail "bayer frame"

# a mask of the wrong size is a bad input; a full mask removes every edge
expect_exit 3 tileplan --calib run/calib-exact.json --mask run/small.pgm run/frames.jsonl
expect_err 'small.pgm: mask is 320x240'
python3 -c "open('run/full.pgm','wb').write(b'P5 640 480 255\n' + bytes([255]) * (640*480))"
expect_exit 0 tileplan --calib run/calib-exact.json --mask run/full.pgm run/frames.jsonl
python3 -c "import json; p=json.loads(open('last.out').readline())['plan']; assert p['edges']==0 and p['masked'], p" || fail "full mask"

expect_exit 2 tileplan run/frames.jsonl
expect_exit 2 tileplan --calib run/calib-exact.json --detector prewitt run/frames.jsonl
expect_exit 4 tileplan --calib run/none.json run/frames.jsonl
