// ROS bag support parts that need no bag: image messages to frames, ROS time, topic choice.
#include <doctest/doctest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tileloc/capture/bag_replay.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/bayer.hpp"
#include "tileloc/io/ros_bag.hpp"

using namespace tileloc;

namespace {
// A w x h test image of `ch` channels with padded rows (step > w * ch), as an Image message.
BagImage message(const std::string& enc, int w, int h, int ch, int pad) {
  BagImage m;
  m.encoding = enc;
  m.width = w;
  m.height = h;
  m.step = w * ch + pad;
  m.data.assign(std::size_t(m.step) * h, 0xEE);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w * ch; ++c) m.data[std::size_t(r) * m.step + c] = std::uint8_t((7 * r + 3 * c) % 251);
  return m;
}
cv::Mat view(BagImage& m, int type) { return cv::Mat(int(m.height), int(m.width), type, m.data.data(), m.step); }
}  // namespace

TEST_CASE("bag images: mono8 and bayer_rggb8 keep their bytes, padded rows dropped") {
  for (const std::string enc : {"mono8", "8UC1", "bayer_rggb8"}) {
    BagImage m = message(enc, 8, 6, 1, 3);
    cv::Mat img;
    PixelFormat pix;
    decode_bag_image(m, SensorKind::automatic, "b.bag", img, pix);
    REQUIRE(img.size() == cv::Size(8, 6));
    CHECK(cv::countNonZero(img != view(m, CV_8UC1)) == 0);
    CHECK(pix == (enc == "bayer_rggb8" ? PixelFormat::bayer_rggb8 : PixelFormat::gray8));
  }
  BagImage m = message("mono8", 8, 6, 1, 0);
  cv::Mat img;
  PixelFormat pix;
  decode_bag_image(m, SensorKind::bayer_rggb, "b.bag", img, pix);  // a colour camera sending mono8
  CHECK(pix == PixelFormat::bayer_rggb8);
}

TEST_CASE("bag images: colour and other Bayer patterns become gray") {
  BagImage rgb = message("rgb8", 5, 4, 3, 1), bgr = message("bgr8", 5, 4, 3, 1);
  cv::Mat g1, g2, want;
  PixelFormat pix;
  decode_bag_image(rgb, SensorKind::automatic, "b.bag", g1, pix);
  CHECK(pix == PixelFormat::gray8);
  cv::cvtColor(view(rgb, CV_8UC3), want, cv::COLOR_RGB2GRAY);
  CHECK(cv::countNonZero(g1 != want) == 0);
  decode_bag_image(bgr, SensorKind::automatic, "b.bag", g2, pix);
  CHECK(cv::countNonZero(g2 != g1) > 0);  // same bytes, other channel order, other gray
  BagImage bg = message("bayer_bggr8", 8, 6, 1, 0);
  cv::Mat g3;
  decode_bag_image(bg, SensorKind::automatic, "b.bag", g3, pix);
  CHECK(pix == PixelFormat::gray8);
  CHECK(cv::countNonZero(g3 != bayer_rggb_to_gray(view(bg, CV_8UC1), BayerMethod::direct)) == 0);
}

TEST_CASE("bag images: compressed PNG is lossless, errors name the message") {
  BagImage raw = message("mono8", 9, 7, 1, 0);
  std::vector<std::uint8_t> png;
  REQUIRE(cv::imencode(".png", view(raw, CV_8UC1).clone(), png));
  BagImage c;
  c.compressed = true;
  c.encoding = "bayer_rggb8; png compressed bayer_rggb8";
  c.data = png;
  cv::Mat img;
  PixelFormat pix;
  decode_bag_image(c, SensorKind::automatic, "b.bag", img, pix);
  CHECK(cv::countNonZero(img != view(raw, CV_8UC1)) == 0);
  CHECK(pix == PixelFormat::bayer_rggb8);
  c.data.assign(10, 0);
  CHECK_THROWS_WITH_AS(decode_bag_image(c, SensorKind::automatic, "b.bag: topic /c: message 4", img, pix),
                       doctest::Contains("b.bag: topic /c: message 4: compressed image"), InputError);
  BagImage short_data = message("mono8", 8, 6, 1, 0);
  short_data.data.resize(40);
  CHECK_THROWS_AS(decode_bag_image(short_data, SensorKind::automatic, "b.bag", img, pix), InputError);
  BagImage m16 = message("mono16", 8, 6, 2, 0);
  CHECK_THROWS_WITH_AS(decode_bag_image(m16, SensorKind::automatic, "b.bag", img, pix),
                       doctest::Contains("encoding \"mono16\" is not supported"), InputError);
}

TEST_CASE("ROS time: nearest nanosecond, unsigned") {
  const RosStamp s = to_ros_stamp(1.0 + 2.0 / 30, "x");
  CHECK(s.sec == 1);
  CHECK(s.nsec == 66666667);  // rounded, not truncated (66666666.67)
  CHECK(std::abs(from_ros_stamp(s.sec, s.nsec) - (1.0 + 2.0 / 30)) <= 0.5e-9);
  CHECK(to_ros_stamp(2.9999999999, "x").sec == 3);
  CHECK(to_ros_stamp(2.9999999999, "x").nsec == 0);
  CHECK_THROWS_AS(to_ros_stamp(-0.1, "x"), InputError);
}

TEST_CASE("bag topics: the only one of a type, or the one named") {
  const std::vector<BagTopic> t = {{"/cam", "sensor_msgs/Image", 3}, {"/odom", "nav_msgs/Odometry", 9}};
  const std::vector<std::string> img = {"sensor_msgs/Image", "sensor_msgs/CompressedImage"};
  CHECK(choose_bag_topic("b.bag", t, img, "", "--image-topic") == "/cam");
  CHECK(choose_bag_topic("b.bag", t, {"nav_msgs/Odometry"}, "/odom", "--odom-topic") == "/odom");
  CHECK_THROWS_AS(choose_bag_topic("b.bag", t, img, "/odom", "--image-topic"), UsageError);
  CHECK_THROWS_AS(choose_bag_topic("b.bag", t, img, "/none", "--image-topic"), UsageError);
  CHECK_THROWS_AS(choose_bag_topic("b.bag", {t[1]}, img, "", "--image-topic"), InputError);
  const std::vector<BagTopic> two = {t[0], {"/cam2", "sensor_msgs/CompressedImage", 1}};
  CHECK_THROWS_AS(choose_bag_topic("b.bag", two, img, "", "--image-topic"), UsageError);
  CHECK(is_bag_path("run.BAG"));
  CHECK(!is_bag_path("run.jsonl"));
}
