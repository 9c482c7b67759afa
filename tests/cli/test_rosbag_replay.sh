#!/usr/bin/env bash
# tilecap --replay RUN.bag on bags that python3-rosbag writes from tilesim runs (100 frames of the
# loop preset, odometry at 50 Hz): raw Bayer frames in an uncompressed bag, mono8 in lz4 chunks,
# PNG CompressedImage in bz2 chunks. The frames must come out byte-identical to the run's images,
# t equal to the run's t to the nanosecond (ROS time's resolution), t_host the receive time, and
# the odometry records equal to the run's within 1e-9.
source "$TILELOC_SRC/tests/cli/lib.sh"
source "$TILELOC_SRC/tests/cli/rosbag_lib.sh"
tilesim --preset loop --frames 100 --bayer --threads 1 -q -o bayer
tilesim --preset loop --frames 100 --threads 1 -q -o mono
to_bag bayer bayer.bag --latency 0.004
to_bag mono mono.bag --compression lz4 --latency 0.004
to_bag mono png.bag --png --compression bz2 --image-topic /camera/image_raw/compressed --latency 0.004

expect_exit 0 tilecap --replay bayer.bag --list
printf '/camera/image_raw\tsensor_msgs/Image\t100\n/odom\tnav_msgs/Odometry\t%s\n' "$(grep -c . bayer/odom.jsonl)" > want.txt
cmp last.out want.txt || { cat last.out; fail "--list on a bag"; }

# check RUN RECORDS ODOM PIXEL: images byte-identical, stamps, odometry
check() {
  python3 - "$@" <<'PY'
import filecmp, json, math, os, sys
run, recs_path, odom_path, pixel = sys.argv[1:5]
want = [json.loads(l) for l in open(run + "/frames.jsonl")]
got = [json.loads(l) for l in open(recs_path)]
assert len(got) == len(want) == 100, (len(got), len(want))
for g, w in zip(got, want):
    assert g["frame"] == w["frame"], (g, w)
    assert round(g["t"] * 1e9) == round(w["t"] * 1e9), (g["t"], w["t"])
    assert abs(g["t_host"] - (w["t"] + 0.004)) < 1e-9, g
    assert g["pixel"] == pixel, g
    a = os.path.join(os.path.dirname(recs_path), g["image"])
    assert filecmp.cmp(a, os.path.join(run, w["image"]), shallow=False), "frame %d differs" % g["frame"]
if odom_path != "-":
    wo = [json.loads(l) for l in open(run + "/odom.jsonl")]
    go = [json.loads(l) for l in open(odom_path)]
    assert len(go) == len(wo) > 2000, (len(go), len(wo))
    worst = 0
    for g, w in zip(go, wo):
        assert list(g) == ["version", "t", "x", "y", "theta"], g
        assert abs(g["t"] - w["t"]) <= 0.5e-9 + 1e-15, (g, w)
        d = max(abs(g["x"] - w["x"]), abs(g["y"] - w["y"]), abs(math.remainder(g["theta"] - w["theta"], 2 * math.pi)))
        worst = max(worst, d)
    assert worst < 1e-9, worst
    print("%s: %d frames identical, %d odometry samples, worst difference %.1e" % (recs_path, len(got), len(go), worst))
PY
}
expect_exit 0 tilecap --replay bayer.bag --raw --out-dir fb -o fb.jsonl --odom-out fb_odom.jsonl
check bayer fb.jsonl fb_odom.jsonl bayer_rggb8 || fail "Bayer bag"
expect_exit 0 tilecap --replay mono.bag --out-dir fm -o fm.jsonl --odom-out fm_odom.jsonl --odom-topic /odom
check mono fm.jsonl fm_odom.jsonl gray8 || fail "mono8 bag (lz4)"
expect_exit 0 tilecap --replay png.bag --out-dir fp -o fp.jsonl
check mono fp.jsonl - gray8 || fail "PNG CompressedImage bag (bz2)"

# Records to stdout, odometry only (--frames 0), and Bayer frames converted to gray as from files.
tilecap -q --replay mono.bag --out-dir fs --image-topic /camera/image_raw > fs.jsonl
cmp <(cut -d, -f1-4 fs.jsonl | sed 's#"fs/#"#') <(cut -d, -f1-4 fm.jsonl | sed 's#"fm/#"#') || fail "stdout records differ"
expect_exit 0 tilecap --replay mono.bag --odom-out only.jsonl --frames 0
cmp only.jsonl fm_odom.jsonl || fail "--frames 0 odometry"
[ ! -e fs0 ] || fail "--frames 0 wrote frames"
expect_exit 0 tilecap --replay bayer.bag --out-dir fg -o fg.jsonl
expect_exit 0 tilecap --replay bayer/frames --sensor bayer-rggb --out-dir fg2 -o fg2.jsonl
for i in 000000 000050 000099; do cmp fg/$i.pgm fg2/$i.pgm || fail "Bayer to gray from the bag differs from files ($i)"; done
grep -q '"pixel":"gray8"' fg.jsonl || fail "converted frames should be gray8"
echo "bag replays: frames byte-identical, stamps equal to the ns, odometry within 1e-9"
