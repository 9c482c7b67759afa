#include <doctest/doctest.h>

#include <cmath>

// Both headers in one unit: there is one ErrorStats (io/error_stats.hpp) for both.
#include "tileloc/calib/calibration.hpp"
#include "tileloc/calib/camera.hpp"
#include "tileloc/fuse/trajectory_plot.hpp"

using namespace tileloc;

TEST_CASE("lens: one distortion for the camera and the planar model; undistort inverts it") {
  CameraIntrinsics in;
  in.k1 = -0.35;
  in.k2 = 0.09;
  in.p1 = 0.002;
  in.p2 = -0.001;
  const CameraModel cam(in, CameraMount{});
  PlanarModel pm;
  pm.k1 = in.k1;
  pm.k2 = in.k2;
  pm.p1 = in.p1;
  pm.p2 = in.p2;
  double worst = 0;
  for (double x = -0.9; x <= 0.9; x += 0.15)
    for (double y = -0.7; y <= 0.7; y += 0.14) {
      const cv::Point2d d = cam.distort({x, y}), d2 = pm.distort({x, y});
      CHECK(d.x == d2.x);
      CHECK(d.y == d2.y);
      const cv::Point2d u = cam.undistort(d), u2 = pm.undistort(d);
      worst = std::max(worst, std::hypot(u.x - x, u.y - y));
      CHECK(u.x == u2.x);
      // A warm start reaches the same answer.
      const cv::Point2d w = in.lens().undistort(d, {x + 0.01, y - 0.01});
      CHECK(std::hypot(w.x - x, w.y - y) < 1e-10);
    }
  CHECK(worst < 1e-10);
  CHECK(in.lens().radial_slope(0.0) == 1.0);
  CHECK(LensDistortion{-0.35}.radial_slope(2.0) < 0);  // past the fold of a barrel without k2
}

TEST_CASE("error stats: one summary for calibration errors and trajectory errors") {
  const ErrorStats s = error_stats({3.0, 4.0, 1.0, 2.0});
  CHECK(s.n == 4);
  CHECK(s.mean == doctest::Approx(2.5));
  CHECK(s.rms == doctest::Approx(std::sqrt(7.5)));
  CHECK(s.max == 4.0);
  CHECK(s.p95 == 4.0);
  CHECK(s.last == 2.0);
  CHECK(error_stats({}).n == 0);
  OdometryTrack truth;
  truth.push({0.0, {0, 0, 0}});
  truth.push({1.0, {1, 0, 0}});
  const TrajectoryErrors e = trajectory_errors({{0.0, {0, 0.3, 0.1}}, {1.0, {1, 0.4, -0.2}}, {2.0, {9, 9, 9}}}, truth);
  CHECK(e.position.n == 2);  // the pose past the truth's span is not compared
  CHECK(e.position.last == doctest::Approx(0.4));
  CHECK(e.heading.max == doctest::Approx(0.2));
  const Json j = error_stats_json(e);
  CHECK(j["final"].get<double>() == doctest::Approx(0.4));
  CHECK(j["theta_rms"].get<double>() == doctest::Approx(std::sqrt((0.01 + 0.04) / 2)));
}
