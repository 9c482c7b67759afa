#!/usr/bin/env bash
# From a ROS bag to a fused trajectory: the pipe run on what tilecap extracts from a bag (frames,
# odometry) gives the same fused trajectory as on the tilesim run's own files, for a mono8 bag and
# a raw Bayer one; tilefuse --bag-out writes the fused poses as nav_msgs/Odometry that
# python3-rosbag reads back: same stamps and poses, the 3x3 covariance at rows/columns 0, 1, 5.
source "$TILELOC_SRC/tests/cli/lib.sh"
source "$TILELOC_SRC/tests/cli/rosbag_lib.sh"
tilesim --preset loop --frames 100 --threads 1 -q -o mono
tilesim --preset loop --frames 100 --bayer --threads 1 -q -o bayer
start=$(start_of mono)

# fuse RUN RECORDS ODOM OUT [tilefuse options]
fuse() {
  local run=$1 recs=$2 odom=$3 out=$4; shift 4
  tilematch -q --no-timing --calib "$run/calib-exact.json" --odom "$odom" --start "$start" "$recs" | tilecred -q |
    tilefuse -q --odom "$odom" --report "$out.report.json" -o "$out" "$@"
}
same_fused() {
  python3 - "$1" "$2" <<'PY'
import json, math, sys
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
ra = json.load(open(sys.argv[1] + ".report.json"))
assert ra["counts"]["applied"] >= 90, ra["counts"]          # vision really took part
assert len(a) == len(b) > 2000, (len(a), len(b))
dp = dc = 0
for p, q in zip(a, b):
    assert abs(p["t"] - q["t"]) <= 0.5e-9 + 1e-15, (p, q)
    dp = max(dp, abs(p["x"] - q["x"]), abs(p["y"] - q["y"]), abs(math.remainder(p["theta"] - q["theta"], 2 * math.pi)))
    dc = max([dc] + [abs(u - v) / max(1e-30, abs(u)) for u, v in zip(p["cov"], q["cov"])])
print("%s vs %s: %d poses, %d measurements applied, worst pose difference %.1e, covariance %.1e (relative)"
      % (sys.argv[1], sys.argv[2], len(a), ra["counts"]["applied"], dp, dc))
assert dp < 1e-9 and dc < 1e-6, (dp, dc)
PY
}

to_bag mono mono.bag --compression lz4
expect_exit 0 tilecap --replay mono.bag --out-dir fm -o fm.jsonl --odom-out fm_odom.jsonl
fuse mono mono/frames.jsonl mono/odom.jsonl files.jsonl
fuse mono fm.jsonl fm_odom.jsonl frombag.jsonl --bag-out fused.bag --bag-topic /robot/tile_pose --bag-frame-id tiles
same_fused files.jsonl frombag.jsonl || fail "mono8 bag: fused trajectory differs from the files'"

to_bag bayer bayer.bag
expect_exit 0 tilecap --replay bayer.bag --raw --out-dir fb -o fb.jsonl --odom-out fb_odom.jsonl
fuse bayer bayer/frames.jsonl bayer/odom.jsonl bfiles.jsonl
fuse bayer fb.jsonl fb_odom.jsonl bfrombag.jsonl
same_fused bfiles.jsonl bfrombag.jsonl || fail "Bayer bag: fused trajectory differs from the files'"

"$ROSPY" - fused.bag frombag.jsonl <<'PY' || fail "tilefuse --bag-out"
import json, math, sys
import rosbag
recs = [json.loads(l) for l in open(sys.argv[2])]
msgs = list(rosbag.Bag(sys.argv[1]).read_messages())
assert len(msgs) == len(recs), (len(msgs), len(recs))
for (topic, m, t), r in zip(msgs, recs):
    assert topic == "/robot/tile_pose" and m._type == "nav_msgs/Odometry", (topic, m._type)
    assert m.header.frame_id == "tiles" and m.child_frame_id == "base_link"
    assert m.header.stamp == t and round(r["t"] * 1e9) == m.header.stamp.to_nsec(), (r["t"], m.header.stamp)
    p, q = m.pose.pose.position, m.pose.pose.orientation
    yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
    assert abs(p.x - r["x"]) < 1e-12 and abs(p.y - r["y"]) < 1e-12 and p.z == 0, (p, r)
    assert abs(math.remainder(yaw - r["theta"], 2 * math.pi)) < 1e-12 and q.x == 0 and q.y == 0
    c = m.pose.covariance
    idx = [0, 1, 5]
    for i in range(6):
        for j in range(6):
            want = r["cov"][3 * idx.index(i) + idx.index(j)] if i in idx and j in idx else 0.0
            assert c[6 * i + j] == want, (i, j, c[6 * i + j], want)
    assert m.twist.covariance[0] == -1
print("fused.bag: %d nav_msgs/Odometry messages match the fused records" % len(msgs))
PY
[ ! -e fused.bag.tmp ] || fail "temporary bag left behind"
# A failing run leaves no bag behind (the odometry file is not odometry).
expect_exit 3 tilefuse -q --odom fm.jsonl --bag-out broken.bag files.jsonl
[ ! -e broken.bag ] && [ ! -e broken.bag.tmp ] || fail "a failed tilefuse left a bag"
