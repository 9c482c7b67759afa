#include <doctest/doctest.h>

#include <cmath>
#include <random>

#include "tileloc/calib/detect.hpp"
#include "tileloc/calib/camera.hpp"

using namespace tileloc;

namespace {
CameraModel true_camera() {
  CameraIntrinsics in;
  in.fx = in.fy = 419.0;
  in.cx = 321.0;
  in.cy = 238.0;
  in.k1 = -0.285;
  in.k2 = 0.072;
  CameraMount m;
  m.x = 0.01;
  m.z = 0.99;
  m.pitch = deg2rad(36.6);
  m.yaw = deg2rad(-0.6);
  m.roll = deg2rad(0.4);
  return CameraModel(in, m);
}

// Floor reflectance: tiles 0.5, grout lines 5 mm wide 0.35, 1 cm tape squares 0.06 on the corners.
double floor_value(Vec2 f) {
  const double P = 12 * kInch;
  const double dx = std::abs(f.x - P * std::round(f.x / P)), dy = std::abs(f.y - P * std::round(f.y / P));
  if (dx < 0.005 && dy < 0.005) return 0.06;
  if (dx < 0.0025 || dy < 0.0025) return 0.35;
  return 0.5;
}

// Renders windows of +-12 px around every visible corner (3x3 supersampling); elsewhere plain tile.
cv::Mat render(const CameraModel& cam, const std::vector<Vec2>& corners, double noise, unsigned seed) {
  cv::Mat img(480, 640, CV_8U, cv::Scalar(128));
  cv::Mat done(480, 640, CV_8U, cv::Scalar(0));
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, noise);
  for (const Vec2& c : corners) {
    cv::Point2d uv;
    if (!cam.floor_to_pixel(c, uv)) continue;
    for (int v = int(uv.y) - 12; v <= int(uv.y) + 12; ++v)
      for (int u = int(uv.x) - 12; u <= int(uv.x) + 12; ++u) {
        if (u < 0 || v < 0 || u >= 640 || v >= 480 || done.at<uchar>(v, u)) continue;
        double s = 0;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) {
            Vec2 f;
            if (cam.pixel_to_floor({u + (a - 1) / 3.0, v + (b - 1) / 3.0}, f)) s += floor_value(f);
          }
        img.at<uchar>(v, u) = cv::saturate_cast<uchar>(255.0 * s / 9.0);
        done.at<uchar>(v, u) = 1;
      }
  }
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) img.at<uchar>(v, u) = cv::saturate_cast<uchar>(img.at<uchar>(v, u) + nd(rng));
  return img;
}
}  // namespace

TEST_CASE("calib detect: finds the tape squares on a rendered snapshot to a small fraction of a pixel") {
  const CameraModel cam = true_camera();
  TileGrid grid;
  const auto nominal = grid_corners(grid, 0.3, 3.7, -1.8, 1.8);
  const cv::Mat img = render(cam, nominal, 3.0, 5);
  Predictor pred;
  pred.camera = CameraModel();  // the nominal (thesis) camera: several px off the true one
  DetectOptions opt;
  // Grown from the corners nearest the camera.
  const auto pts = detect_points(img, nominal, DetectSeed{pred, {{0.9144, 0.0}, {0.9144, 0.3048}, {1.2192, 0.0}}}, grid, opt).points;
  int found = 0, visible = 0;
  double ss = 0, worst = 0;
  for (const DetectedPoint& d : pts) {
    cv::Point2d t;
    if (!cam.floor_to_pixel(d.floor, t, -12.0)) continue;
    ++visible;
    if (!d.found) {
      MESSAGE("missed (" << d.floor.x << ", " << d.floor.y << ") at " << t.x << ", " << t.y << ": " << d.reason);
      continue;
    }
    ++found;
    const double e = std::hypot(d.uv.x - t.x, d.uv.y - t.y);
    ss += e * e;
    worst = std::max(worst, e);
  }
  const double rms = std::sqrt(ss / std::max(1, found));
  MESSAGE("detect: " << found << " of " << visible << " found, rms " << rms << " px, max " << worst << " px");
  // The farthest squares (3 m and more, ~1 px, 10 DN) drop below the contrast limit.
  CHECK(found >= visible - 8);
  CHECK(found > 60);
  CHECK(rms < 0.35);
  CHECK(worst < 1.0);
}

TEST_CASE("calib detect: a predictor from four hand picks, and no false detections on a blank image") {
  const CameraModel cam = true_camera();
  TileGrid grid;
  const auto nominal = grid_corners(grid, 0.6, 2.5, -0.9, 0.9);
  const cv::Mat img = render(cam, nominal, 2.0, 9);
  std::vector<Pick> init;
  for (Vec2 f : {Vec2{0.9144, -0.3048}, Vec2{0.9144, 0.3048}, Vec2{1.8288, -0.6096}, Vec2{1.8288, 0.6096}}) {
    cv::Point2d uv;
    REQUIRE(cam.floor_to_pixel(f, uv));
    init.push_back({"s.pgm", std::round(uv.x), std::round(uv.y), f.x, f.y, {}});  // whole-pixel hand picks
  }
  const Predictor pred = predictor_from_picks(init, 640, 480);
  std::vector<Vec2> anchors;
  for (const Pick& p : init) anchors.push_back({p.x, p.y});
  const auto pts = detect_points(img, nominal, DetectSeed{pred, anchors}, grid, DetectOptions{}).points;
  int good = 0, bad = 0;
  for (const DetectedPoint& d : pts) {
    if (!d.found) continue;
    cv::Point2d t;
    REQUIRE(cam.floor_to_pixel(d.floor, t));
    const double e = std::hypot(d.uv.x - t.x, d.uv.y - t.y);
    good += e < 0.5;
    bad += e >= 1.0;
  }
  // A homography from four whole-pixel picks ignores the lens, but the points grow outward from
  // them with the model refitted as they come: none latches onto a neighbouring feature.
  CHECK(good >= 30);
  CHECK(bad == 0);
  cv::Mat blank(480, 640, CV_8U, cv::Scalar(128));
  cv::randn(blank, 128, 3);
  const auto none = detect_points(blank, nominal, DetectSeed{pred, anchors}, grid, DetectOptions{}).points;
  for (const DetectedPoint& d : none) CHECK_FALSE(d.found);
}
