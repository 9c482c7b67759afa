#include <doctest/doctest.h>

#include <cmath>
#include <set>

#include "tileloc/core/errors.hpp"
#include "tileloc/sim/families.hpp"
#include "tileloc/sim/render.hpp"
#include "tileloc/sim/shading.hpp"

using namespace tileloc;

namespace {

// A family's scene around one pose, as tilesim --preset poses builds it.
SimScene family_scene(const std::string& family, std::uint64_t seed, const Pose2& pose) {
  const SimFloorDraw d = sim_draw_floor(family, seed);
  SimScene sc;
  sim_apply_floor(sc, d, false);
  sc.supersample = 1;
  SimRng r(seed);
  sim_add_floor_clutter(sc, d, pose, r);
  return sc;
}

// Mean radiance of the pixels whose floor point (robot frame: pixel_to_floor; world: pose) lies
// on a grout line (within `in` of it) or at least `out` from both lines, in the near view.
struct GroutContrast {
  double grout = 0, tile = 0;
  int n_grout = 0, n_tile = 0;
};
GroutContrast grout_contrast(const SimScene& sc, const cv::Mat& L, const Pose2& pose, double in, double out) {
  GroutContrast g;
  const TileGrid& grid = sc.grid;
  for (int v = 240; v < 480; v += 1)
    for (int u = 40; u < 600; u += 1) {
      Vec2 f;
      if (!sc.camera.pixel_to_floor({static_cast<double>(u), static_cast<double>(v)}, f)) continue;
      if (f.x > 2.0) continue;
      const Vec2 w = pose.apply(f);
      auto dist = [](double a, double o, double p) {
        const double r = std::fmod(a - o, p);
        const double q = r < 0 ? r + p : r;
        return std::min(q, p - q);
      };
      const double dx = dist(w.x, grid.origin_x, grid.period_x), dy = dist(w.y, grid.origin_y, grid.period_y);
      const double val = L.at<float>(v, u);
      if (std::min(dx, dy) < in) {
        g.grout += val;
        ++g.n_grout;
      } else if (dx > out && dy > out) {
        g.tile += val;
        ++g.n_tile;
      }
    }
  if (g.n_grout) g.grout /= g.n_grout;
  if (g.n_tile) g.tile /= g.n_tile;
  return g;
}

}  // namespace

TEST_CASE("sim families: every family renders a floor that is neither flat nor saturated") {
  const Pose2 pose{3.1, 2.2, 0.2};
  const auto families = sim_floor_families();
  CHECK(families.size() >= 11);
  for (const auto& [name, desc] : families) {
    const std::string family = name;  // a copy: clang cannot capture a structured binding
    CAPTURE(family);
    const SimScene sc = family_scene(name, 3, pose);
    const SimRenderer r(sc.camera, 1);
    const cv::Mat L = r.radiance(sc, {pose}, 0.0);
    cv::Scalar mean, sd;
    cv::meanStdDev(L, mean, sd);
    CHECK(mean[0] > 0.1);
    CHECK(mean[0] < 1.2);
    CHECK(sd[0] > 0.01);
  }
}

TEST_CASE("sim families: grout darker where the family says darker, lighter where lighter, gone in gaps") {
  const Pose2 pose{3.0, 2.0, 0.15};
  for (const char* name : {"plain-ceramic", "light-grout"}) {
    CAPTURE(name);
    SimScene sc = family_scene(name, 4, pose);
    sc.floor.grout_line_variation = sc.floor.grout_segment_variation = 0;
    const SimRenderer r(sc.camera, 2);
    const cv::Mat L = r.radiance(sc, {pose}, 0.0);
    const double w = sc.floor.grout_width;
    const GroutContrast g = grout_contrast(sc, L, pose, 0.25 * w, 0.03);
    REQUIRE(g.n_grout > 100);
    REQUIRE(g.n_tile > 1000);
    const double want = sc.floor.grout_brightness - sc.floor.tile_brightness;  // the family's contrast
    CAPTURE(g.grout);
    CAPTURE(g.tile);
    // Pixels straddle the line, so the contrast seen is a part of the family's, of its sign.
    CHECK((g.grout - g.tile) * want > 0);
    CHECK(std::abs(g.grout - g.tile) > 0.2 * std::abs(want));
    // Every segment invisible: no contrast left on the lines.
    sc.floor.grout_gap = 1.0;
    const cv::Mat L0 = r.radiance(sc, {pose}, 0.0);
    const GroutContrast g0 = grout_contrast(sc, L0, pose, 0.25 * w, 0.03);
    CHECK(std::abs(g0.grout - g0.tile) < 0.1 * std::abs(want) + 0.005);
  }
}

TEST_CASE("sim families: grout depth varies per segment and a gap fraction of segments is invisible") {
  SimFloor fl;
  fl.grout_segment_variation = 0.6;
  fl.grout_gap = 0.2;
  int gaps = 0, n = 0;
  std::set<int> depths;
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) {
      float ax, ay;
      sim_shading::grout_depth(fl, i, j, true, true, ax, ay);
      gaps += (ax == 0) + (ay == 0);
      n += 2;
      depths.insert(static_cast<int>(ax * 10));
      CHECK(ax >= 0);
      CHECK(ax <= 1);
    }
  CHECK(std::abs(static_cast<double>(gaps) / n - 0.2) < 0.03);
  CHECK(depths.size() >= 6);
}

TEST_CASE("sim families: hallway families put walls in view on both sides, others none") {
  const Pose2 pose{5.0, 5.0, 0.1};
  for (const char* name : {"glossy-hallway", "block-hallway", "plain-ceramic"}) {
    CAPTURE(name);
    const SimFloorDraw d = sim_draw_floor(name, 2);
    SimRng rr(9);
    const Pose2 turned = sim_floor_pose(d, pose, rr);
    SimScene sc = family_scene(name, 2, turned);
    const bool hall = std::string(name) != "plain-ceramic";
    REQUIRE(sc.walls.size() == (hall ? 2u : 0u));
    SimRenderStats st;
    const SimRenderer r(sc.camera, 1);
    (void)r.radiance(sc, {turned}, 0.0, &st);
    if (!hall) {
      CHECK(st.walls == 0);
      continue;
    }
    CHECK(st.walls > 0.05);
    // One wall on each side, 0.4-1.5 m from the robot across the hallway, the width the family drew.
    const double axis = std::round(turned.theta / (0.5 * kPi)) * 0.5 * kPi;
    const Pose2 inv = Pose2{turned.x, turned.y, axis}.inverse();
    double side[2];
    for (int k = 0; k < 2; ++k) {
      const Vec2 a = inv.apply({sc.walls[k].x0, sc.walls[k].y0}), b = inv.apply({sc.walls[k].x1, sc.walls[k].y1});
      side[k] = a.y + (b.y - a.y) * (0 - a.x) / (b.x - a.x);  // the wall's offset abeam the robot
      CHECK(std::abs(side[k]) >= 0.38);
      CHECK(std::abs(side[k]) <= 1.55);
    }
    CHECK(side[0] * side[1] < 0);
    CHECK(std::abs(side[0] - side[1]) == doctest::Approx(d.clutter.hall_width).epsilon(0.02));
  }
}

TEST_CASE("sim families: strips lie beside grid lines, their near edge 5-30 mm from the line") {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const SimScene sc = family_scene("strips-thresholds", seed, {2.0, 3.0, 0.4});
    int beside = 0;
    for (const SimStrip& s : sc.strips) {
      if (s.kind == "tape") continue;
      const bool along_x = s.y0 == s.y1;
      const double c = along_x ? s.y0 : s.x0, p = along_x ? sc.grid.period_y : sc.grid.period_x;
      const double o = along_x ? sc.grid.origin_y : sc.grid.origin_x;
      const double line = o + std::round((c - o) / p) * p;
      const double edge = std::abs(c - line) - 0.5 * s.width;
      CHECK(edge >= 0.005 - 1e-9);
      CHECK(edge <= 0.030 + 1e-9);
      ++beside;
    }
    CHECK(beside >= 3);  // two or three strips and the threshold
  }
}

TEST_CASE("sim families: a polished floor's ceiling-light images move with the camera") {
  SimFloor fl;
  fl.gloss = 0.5;
  fl.gloss_blur = 0.05;
  TileGrid g;
  int moved = 0, lit = 0;
  for (int i = 0; i < 400; ++i) {
    const double x = 1.0 + 0.01 * i, y = 0.0;  // under a row of fixtures
    const float a = sim_shading::floor_pattern(fl, g, {0.0, 0.0, 1.0}, x, y, 0.002f).add;
    const float b = sim_shading::floor_pattern(fl, g, {0.4, 0.0, 1.0}, x, y, 0.002f).add;
    lit += a > 0.4f;
    moved += std::abs(a - b) > 0.2f;
  }
  CHECK(lit > 20);
  CHECK(moved > 20);
}

TEST_CASE("sim families: checkerboard tiles alternate by the family's contrast") {
  const Pose2 pose{0.0, 0.0, 0.0};
  SimScene sc = family_scene("checkerboard", 1, pose);
  sc.floor.speckle_amplitude = 0;
  sc.floor.tile_variation = 0;
  const SimRenderer r(sc.camera, 1);
  const double p = sc.grid.period_x;
  const cv::Mat L = r.radiance(sc, {pose}, 0.0);
  // Centres of two neighbouring tiles ahead of the robot.
  cv::Point2d ua, ub;
  REQUIRE(sc.camera.floor_to_pixel({4.5 * p, 0.5 * p}, ua));
  REQUIRE(sc.camera.floor_to_pixel({5.5 * p, 0.5 * p}, ub));
  const double a = L.at<float>(static_cast<int>(ua.y), static_cast<int>(ua.x));
  const double b = L.at<float>(static_cast<int>(ub.y), static_cast<int>(ub.x));
  CHECK(std::min(a, b) / std::max(a, b) == doctest::Approx(1 - sc.floor.checker_contrast).epsilon(0.03));
}

TEST_CASE("sim families: draws are deterministic by seed and the camera mounts keep their lens monotonic") {
  for (const auto& [name, desc] : sim_floor_families()) {
    const std::string family = name;  // a copy: clang cannot capture a structured binding
    CAPTURE(family);
    CHECK(sim_draw_floor(name, 7).to_json() == sim_draw_floor(name, 7).to_json());
    SimScene a, b;
    sim_apply_floor(a, sim_draw_floor(name, 7), false);
    sim_apply_floor(b, sim_draw_floor(name, 8), false);
    CHECK(a.to_json() != b.to_json());
  }
  CHECK_THROWS_AS(sim_draw_floor("parquet", 1), UsageError);
  CHECK_THROWS_AS(sim_mount_camera("tripod", 1), UsageError);
  std::vector<CameraModel> cams;
  for (const auto& [name, desc] : sim_camera_mounts())
    for (std::uint64_t seed = 1; seed <= (name == "random" ? 10u : 1u); ++seed) cams.push_back(sim_mount_camera(name, seed));
  CHECK(cams.size() >= 13);
  for (const CameraModel& cam : cams) {
    const CameraIntrinsics& in = cam.intrinsics();
    CHECK(in.fx >= 300);
    CHECK(in.fx <= 600);
    CHECK(cam.mount().z >= 0.5);
    CHECK(cam.mount().z <= 1.5);
    CHECK(in.k1 <= -0.1);
    CHECK(in.k1 >= -0.35);
    // r (1 + k1 r^2 + k2 r^4) increases over the whole field (no fold-over of the distortion),
    // and rays from the renderer project back onto their pixels.
    double prev = 0;
    for (double rr = 0.01; rr < 2.5; rr += 0.01) {
      const double rd = rr * (1 + in.k1 * rr * rr + in.k2 * rr * rr * rr * rr);
      CHECK(rd > prev);
      prev = rd;
    }
    const SimRenderer r(cam, 1);
    for (const cv::Point2d uv : {cv::Point2d(80, 240), cv::Point2d(560, 240), cv::Point2d(320, 60), cv::Point2d(320, 420)}) {
      cv::Point2d warm(0, 0), back;
      const cv::Vec3d d = r.ray(uv, warm);
      REQUIRE(cam.project(cam.origin() + 3.0 * d, back));
      CHECK(std::hypot(back.x - uv.x, back.y - uv.y) < 0.01);
    }
  }
}
