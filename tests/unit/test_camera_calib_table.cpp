#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include "tileloc/calib/table.hpp"
#include "tileloc/calib/camera.hpp"
#include "tileloc/core/errors.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

TEST_CASE("camera: floor -> pixel -> floor round trip under strong distortion") {
  CameraModel cam;
  int n = 0;
  for (double x = 0.6; x < 4.0; x += 0.37)
    for (double y = -1.2; y < 1.2; y += 0.31) {
      cv::Point2d uv;
      if (!cam.floor_to_pixel({x, y}, uv)) continue;
      Vec2 f;
      REQUIRE(cam.pixel_to_floor(uv, f));
      CHECK(std::abs(f.x - x) < 1e-6);
      CHECK(std::abs(f.y - y) < 1e-6);
      ++n;
    }
  CHECK(n > 40);
  // Looking ahead and down: a point straight ahead lands on the image's vertical centre line,
  // farther points higher in the image.
  cv::Point2d near, far;
  REQUIRE(cam.floor_to_pixel({1.0, 0.0}, near));
  REQUIRE(cam.floor_to_pixel({3.0, 0.0}, far));
  CHECK(near.x == doctest::Approx(319.5));
  CHECK(far.y < near.y);
  // A point to the robot's left appears left in the image.
  cv::Point2d left;
  REQUIRE(cam.floor_to_pixel({1.5, 0.5}, left));
  CHECK(left.x < 319.5);
}

TEST_CASE("calib table: exact table, save/load round trip, size check") {
  CameraModel cam;
  PlanGeometry plan;
  plan.cell = 0.01;  // a coarser table keeps the test quick
  CalibTable t = CalibTable::from_camera(cam, plan);
  REQUIRE(t.plan_to_image.rows == plan.rows());
  // The cell straight ahead at 1 m sees the centre column.
  const int c = int(plan.x_col(1.0) + 0.5), r = int(plan.y_row(0.0) + 0.5);
  cv::Vec2f uv = t.plan_to_image.at<cv::Vec2f>(r, c);
  CHECK(std::abs(uv[0] - 319.5) < 2.0);  // the cell centre is 3.4 mm off the axis
  // Far corners of the plan view are outside the image: marked invalid (NaN), not guessed.
  cv::Vec2f corner = t.plan_to_image.at<cv::Vec2f>(0, 0);
  CHECK(std::isnan(corner[0]));
  const fs::path dir = fs::temp_directory_path() / "tileloc_calib_table_test";
  fs::create_directories(dir);
  t.save(dir / "calib.json");
  CHECK(fs::exists(dir / "calib.bin"));
  const auto t0 = std::chrono::steady_clock::now();
  CalibTable u = CalibTable::load(dir / "calib.json");
  (void)t0;
  CHECK(u.image_width == 640);
  CHECK(u.plan.cols() == plan.cols());
  CHECK(cv::norm(u.image_to_floor != u.image_to_floor) == cv::norm(t.image_to_floor != t.image_to_floor));
  cv::Vec2f uv2 = u.plan_to_image.at<cv::Vec2f>(r, c);
  CHECK(uv2[0] == uv[0]);
  CHECK_THROWS_AS(u.check_image_size(320, 240, "x.pgm"), InputError);
  CHECK_NOTHROW(u.check_image_size(640, 480, "x.pgm"));
  // A truncated sidecar is a clear input error.
  fs::resize_file(dir / "calib.bin", 100);
  CHECK_THROWS_WITH_AS(CalibTable::load(dir / "calib.json"), doctest::Contains("truncated"), InputError);
  fs::remove_all(dir);
}
