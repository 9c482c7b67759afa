#!/usr/bin/env python3
"""Writes a tilesim run as a ROS bag the way a robot's recorder (rosbag record) would: the frames
as sensor_msgs/Image (or CompressedImage) and the odometry as nav_msgs/Odometry, each stamped with
its record's t (rounded to the nearest nanosecond) and received `--latency` later.
Used by tests/cli/test_rosbag_*.sh and bench/; needs python3-rosbag, -sensor-msgs, -nav-msgs."""
import argparse, json, math, os, struct, zlib

import rosbag
import rospy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CompressedImage, Image


def stamp(t):
    ns = round(t * 1e9)
    return rospy.Time(ns // 1000000000, ns % 1000000000)


def read_pgm(path):
    data = open(path, "rb").read()
    fields, pos = [], 0
    while len(fields) < 4:  # P5, width, height, maxval (no comments in the suite's files)
        while data[pos:pos + 1].isspace():
            pos += 1
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    assert fields[0] == b"P5" and fields[3] == b"255", path
    w, h = int(fields[1]), int(fields[2])
    return w, h, data[pos + 1:pos + 1 + w * h]


def png_gray(w, h, pixels):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    raw = b"".join(b"\0" + pixels[r * w:(r + 1) * w] for r in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("bag")
    ap.add_argument("--image-topic", default="/camera/image_raw")
    ap.add_argument("--odom-topic", default="/odom")
    ap.add_argument("--encoding", help="override the encoding written (default from the record's pixel)")
    ap.add_argument("--png", action="store_true", help="sensor_msgs/CompressedImage, PNG")
    ap.add_argument("--compression", default="none", choices=["none", "bz2", "lz4"])
    ap.add_argument("--latency", type=float, default=0.004, help="receive time - stamp, s")
    ap.add_argument("--repeat", type=int, default=1, help="write the frames N times over (a larger bag)")
    ap.add_argument("--no-odom", action="store_true")
    a = ap.parse_args()
    frames = [json.loads(l) for l in open(os.path.join(a.run, "frames.jsonl")) if l.strip()]
    odom = [] if a.no_odom else [json.loads(l) for l in open(os.path.join(a.run, "odom.jsonl")) if l.strip()]
    span = frames[-1]["t"] - frames[0]["t"] + (frames[1]["t"] - frames[0]["t"] if len(frames) > 1 else 1)
    msgs = []
    for k in range(a.repeat):
        for r in frames:
            msgs.append((r["t"] + k * span, 0, r))
    for r in odom:
        msgs.append((r["t"], 1, r))
    msgs.sort(key=lambda m: (m[0] + a.latency, m[1]))
    seq = [0, 0]
    with rosbag.Bag(a.bag, "w", compression=a.compression) as bag:
        for t, kind, r in msgs:
            if kind == 0:
                w, h, pix = read_pgm(os.path.join(a.run, r["image"]))
                enc = a.encoding or ("bayer_rggb8" if r.get("pixel") == "bayer_rggb8" else "mono8")
                if a.png:
                    m = CompressedImage(format="%s; png compressed %s" % (enc, enc), data=png_gray(w, h, pix))
                else:
                    m = Image(height=h, width=w, encoding=enc, is_bigendian=0, step=w, data=pix)
                topic = a.image_topic
            else:
                m = Odometry(child_frame_id="base_link")
                m.pose.pose.position.x, m.pose.pose.position.y = r["x"], r["y"]
                m.pose.pose.orientation.z = math.sin(r["theta"] / 2)
                m.pose.pose.orientation.w = math.cos(r["theta"] / 2)
                topic = a.odom_topic
            m.header.seq, m.header.stamp, m.header.frame_id = seq[kind], stamp(t), ("camera" if kind == 0 else "odom")
            seq[kind] += 1
            bag.write(topic, m, stamp(t + a.latency))


if __name__ == "__main__":
    main()
