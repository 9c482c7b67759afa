#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "tileloc/calib/calibration.hpp"
#include "tileloc/calib/camera.hpp"
#include "tileloc/core/errors.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

namespace {
// The thesis camera with small mounting errors (what a real robot has).
CameraModel mounted_camera() {
  CameraIntrinsics in;
  in.fx = 421.0;
  in.fy = 421.0;
  in.cx = 322.0;
  in.cy = 236.5;
  in.k1 = -0.27;
  in.k2 = 0.065;
  CameraMount m;
  m.x = 0.02;
  m.y = -0.01;
  m.z = 0.985;
  m.pitch = deg2rad(36.8);
  m.yaw = deg2rad(0.7);
  m.roll = deg2rad(-0.5);
  return CameraModel(in, m);
}

// Picks of every visible tile corner in the default plan area, n snapshots, Gaussian pick noise.
// jitter: s.d. of the robot's re-alignment per snapshot (position m, heading rad).
std::vector<Pick> synth_picks(const CameraModel& cam, int snapshots, double noise_px, unsigned seed,
                              double margin_px = 3.0, double jitter_m = 0.0, double jitter_rad = 0.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, noise_px), n01(0.0, 1.0);
  std::vector<Pick> out;
  const PlanGeometry plan;
  for (int s = 0; s < snapshots; ++s) {
    const Pose2 robot{jitter_m * n01(rng), jitter_m * n01(rng), jitter_rad * n01(rng)};
    const Pose2 inv = robot.inverse();
    for (int i = 0; i <= 12; ++i)
      for (int j = -5; j <= 5; ++j) {
        const double x = i * 12 * kInch, y = j * 12 * kInch;
        if (x < plan.x_min - 1e-9 || x > plan.x_max + 1e-9 || y < plan.y_min - 1e-9 || y > plan.y_max + 1e-9) continue;
        cv::Point2d uv;
        if (!cam.floor_to_pixel({x, y}, uv, -margin_px - 8)) continue;  // same set in every snapshot
        if (!cam.floor_to_pixel(inv.apply({x, y}), uv)) continue;
        Pick p;
        p.snapshot = "snap" + std::to_string(s) + ".pgm";
        p.u = uv.x + nd(rng);
        p.v = uv.y + nd(rng);
        p.x = x;
        p.y = y;
        out.push_back(p);
      }
  }
  return out;
}
}  // namespace

TEST_CASE("calib: averaging and standard deviation match a hand computation") {
  std::vector<Pick> picks;
  const double us[] = {100, 101, 103, 100};
  const double vs[] = {50, 52, 51, 49};
  for (int i = 0; i < 4; ++i) picks.push_back({"s" + std::to_string(i), us[i], vs[i], 1.0, 0.5, {}});
  // Same point written with a sub-millimetre difference: grouped with the others.
  picks.push_back({"s4", 102, 50, 1.0004, 0.5, {}});
  picks.push_back({"s0", 300, 200, 2.0, 0.0, {}});
  GroupOptions go;
  go.outliers.sigma = 0;  // no rejection here
  PointSet ps = group_picks(picks, go);
  REQUIRE(ps.points.size() == 2);
  CHECK(ps.snapshots == 5);
  const CalibPoint& p = ps.points[0];
  CHECK(p.n == 5);
  CHECK(p.u == doctest::Approx(101.2));  // (100+101+103+100+102)/5
  CHECK(p.v == doctest::Approx(50.4));   // (50+52+51+49+50)/5
  // Sample s.d. (n-1): u deviations -1.2 -0.2 1.8 -1.2 0.8 -> sum sq 6.8 / 4 = 1.7
  CHECK(p.sd_u == doctest::Approx(std::sqrt(1.7)));
  // v deviations -0.4 1.6 0.6 -1.4 -0.4 -> 0.16+2.56+0.36+1.96+0.16 = 5.2 / 4 = 1.3
  CHECK(p.sd_v == doctest::Approx(std::sqrt(1.3)));
  CHECK(p.x == doctest::Approx(1.00008));
  CHECK(ps.points[1].n == 1);
  CHECK(std::isnan(ps.points[1].sd_u));
}

TEST_CASE("calib: outlier picks are caught and reported") {
  CameraModel cam = mounted_camera();
  auto picks = synth_picks(cam, 10, 0.7, 7);
  // Three blunders: a mis-click by 8 px, one by 15 px, and a pick at the wrong corner entirely.
  picks[5].u += 8;
  picks[140].v -= 15;
  picks[300].u += 40;
  picks[300].v += 25;
  PointSet ps = group_picks(picks);
  REQUIRE(ps.rejected.size() == 3);
  CHECK(ps.pooled_sd == doctest::Approx(0.7).epsilon(0.25));
  for (const RejectedPick& r : ps.rejected) CHECK(r.distance > r.threshold);
  // No good pick is rejected: every point keeps 10 or 9 picks.
  int nine = 0;
  for (const CalibPoint& p : ps.points) {
    CHECK(p.n >= 9);
    nine += p.n == 9;
  }
  CHECK(nine == 3);
  Json rep = points_report(ps);
  CHECK(rep["rejected"].size() == 3);
}

TEST_CASE("calib: a misaligned snapshot is alignment error, not outlier picks") {
  CameraModel cam = mounted_camera();
  // A robot re-aligned to 8 mm and 0.25 deg each time: picks of one snapshot move together by
  // several pixels; only the real blunder is rejected.
  auto picks = synth_picks(cam, 10, 0.5, 11, 3.0, 0.008, deg2rad(0.25));
  picks[77].u -= 7;
  PointSet ps = group_picks(picks);
  REQUIRE(ps.rejected.size() == 1);
  CHECK(ps.rejected[0].pick.where.line == picks[77].where.line);
  CHECK(ps.rejected[0].pick.u == picks[77].u);
  REQUIRE(ps.snapshot_stats.size() == 10);
  double worst_shift = 0;
  for (const SnapshotStats& s : ps.snapshot_stats) {
    CHECK(s.aligned);
    CHECK(s.residual_rms < 1.2);  // pick noise left after the alignment
    worst_shift = std::max(worst_shift, s.shift_rms);
  }
  CHECK(worst_shift > 1.5);  // the misalignment itself is several times the pick noise
  CHECK(ps.pooled_sd == doctest::Approx(0.5).epsilon(0.3));
}

TEST_CASE("calib: both methods map floor points to pixels close to the true camera") {
  CameraModel cam = mounted_camera();
  auto picks = synth_picks(cam, 10, 0.8, 42);
  PointSet ps = group_picks(picks);
  CHECK(ps.rejected.size() <= 1);  // Gaussian picks: a 5-sigma rejection hardly ever fires
  REQUIRE(ps.points.size() > 40);
  PlanGeometry plan;
  plan.cell = 0.01;  // coarse keeps the test quick; the geometry is the same
  const CalibTable truth = CalibTable::from_camera(cam, plan);
  BuildOptions bo;
  bo.plan = plan;
  bo.image_width = 640;
  bo.image_height = 480;

  bo.method = CalibMethod::model;
  BuildResult m = build_calibration(ps, bo);
  REQUIRE(m.model);
  CHECK(m.fit.rms_px < 0.5);  // averaged picks: 0.8 px / sqrt(10)
  TableError em = compare_tables(m.table, truth);
  MESSAGE("model: plan px rms " << em.plan_px.rms << " p95 " << em.plan_px.p95 << " max " << em.plan_px.max
                                << "; floor mm rms " << em.image_mm.rms << " max " << em.image_mm.max
                                << "; cells " << em.plan_valid_both << "/" << em.plan_valid_truth);
  CHECK(em.plan_px.rms < 0.3);
  CHECK(em.plan_px.max < 1.6);  // at the image border, extrapolated
  CHECK(em.image_mm.rms < 3.0);
  // Cells the fit claims but the truth does not: only along the image border.
  CHECK(em.plan_only_table < 0.002 * em.plan_valid_truth);
  CHECK(em.plan_valid_both > 0.6 * em.plan_valid_truth);

  bo.method = CalibMethod::bilinear;
  BuildResult b = build_calibration(ps, bo);
  CHECK(b.quads > 20);
  TableError eb = compare_tables(b.table, truth);
  MESSAGE("bilinear: plan px rms " << eb.plan_px.rms << " p95 " << eb.plan_px.p95 << " max " << eb.plan_px.max
                                   << "; floor mm rms " << eb.image_mm.rms << " max " << eb.image_mm.max
                                   << "; cells " << eb.plan_valid_both << "/" << eb.plan_valid_truth);
  CHECK(eb.plan_px.rms < 2.5);
  CHECK(eb.plan_px.max < 8.0);
  CHECK(eb.image_mm.rms < 25.0);
  CHECK(eb.plan_only_table == 0);
  // The fitted model is the more accurate one (hence the default).
  CHECK(em.plan_px.rms < eb.plan_px.rms);
  // Both directions agree with each other: the floor point of the pixel of a cell is that cell.
  for (const BuildResult* r : {&m, &b}) {
    int checked = 0;
    for (int row = 10; row < plan.rows(); row += 19)
      for (int c = 10; c < plan.cols(); c += 23) {
        const cv::Vec2f uv = r->table.plan_to_image.at<cv::Vec2f>(row, c);
        if (!std::isfinite(uv[0])) continue;
        const int u = int(std::lround(uv[0])), v = int(std::lround(uv[1]));
        if (u < 0 || v < 0 || u >= 640 || v >= 480) continue;
        const cv::Vec2f f = r->table.image_to_floor.at<cv::Vec2f>(v, u);
        if (!std::isfinite(f[0])) continue;
        // Within the footprint of a pixel (up to ~2 cm far away).
        CHECK(std::hypot(f[0] - plan.col_x(c), f[1] - plan.row_y(row)) < 0.03);
        ++checked;
      }
    CHECK(checked > 100);
  }
}

TEST_CASE("calib: too few points, pixels outside the image") {
  CameraModel cam = mounted_camera();
  auto picks = synth_picks(cam, 1, 0.0, 1);
  BuildOptions bo;
  bo.plan.cell = 0.02;
  bo.image_width = 640;
  bo.image_height = 480;
  // Three corners of one tile: no quad for bilinear, and not enough for the model.
  std::vector<Pick> few;
  for (const Pick& p : picks)
    if (few.size() < 3 && p.y == 0.0) few.push_back(p);
  PointSet ps = group_picks(few);
  bo.method = CalibMethod::bilinear;
  CHECK_THROWS_AS(build_calibration(ps, bo), InputError);
  bo.method = CalibMethod::model;
  CHECK_THROWS_AS(build_calibration(ps, bo), InputError);
  // A table for a different image size: the picks do not fit into a 320x240 image.
  PointSet all = group_picks(picks);
  bo.image_width = 320;
  bo.image_height = 240;
  CHECK_THROWS_AS(build_calibration(all, bo), InputError);
}

TEST_CASE("calib: picks file reading: missing snapshot, bad record, skip-invalid") {
  const fs::path dir = fs::temp_directory_path() / "tileloc_calib_picks_test";
  fs::create_directories(dir);
  { std::ofstream(dir / "a.pgm") << "P5\n1 1\n255\n" << char(0); }
  {
    std::ofstream f(dir / "picks.jsonl");
    f << R"({"version":1,"snapshot":"a.pgm","u":10,"v":20,"x":1.0,"y":0.5})" << "\n";
    f << R"({"version":1,"snapshot":"missing.pgm","u":10,"v":20,"x":1.0,"y":0.5})" << "\n";
  }
  try {
    read_picks((dir / "picks.jsonl").string());
    FAIL("expected an InputError");
  } catch (const InputError& e) {
    CHECK(e.line() == 2);
    CHECK(e.field() == "snapshot");
  }
  ReadPicksOptions ro;
  ro.skip_invalid = true;
  CHECK(read_picks((dir / "picks.jsonl").string(), ro).size() == 1);
  {
    std::ofstream f(dir / "bad.jsonl");
    f << R"({"version":1,"snapshot":"a.pgm","u":"ten","v":20,"x":1.0,"y":0.5})" << "\n";
  }
  CHECK_THROWS_AS(read_picks((dir / "bad.jsonl").string()), InputError);
  fs::remove_all(dir);
}

TEST_CASE("calib: planar model round trip and JSON") {
  CameraModel cam = mounted_camera();
  auto picks = synth_picks(cam, 1, 0.0, 3);
  std::vector<Vec2> fl;
  std::vector<cv::Point2d> px;
  for (const Pick& p : picks) {
    fl.push_back({p.x, p.y});
    px.push_back({p.u, p.v});
  }
  FitReport rep;
  PlanarModel m = fit_planar_model(fl, px, 640, 480, {}, &rep);
  CHECK(rep.rms_px < 0.02);  // exact data: the model family contains the camera
  PlanarModel m2 = PlanarModel::from_json(m.to_json());
  for (double x = 0.7; x < 3.0; x += 0.4)
    for (double y = -0.8; y < 0.8; y += 0.3) {
      cv::Point2d a, t;
      if (!cam.floor_to_pixel({x, y}, t)) continue;
      REQUIRE(m2.floor_to_pixel({x, y}, a));
      CHECK(std::hypot(a.x - t.x, a.y - t.y) < 0.05);
      Vec2 f;
      REQUIRE(m2.pixel_to_floor(a, f));
      CHECK(std::hypot(f.x - x, f.y - y) < 1e-6);
    }
}
