#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/calib/table.hpp"
#include "tileloc/calib/camera.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/match/record.hpp"
#include "tileloc/plan/plan.hpp"
#include "tileloc/sim/render.hpp"
#include "tileloc/sim/run.hpp"

using namespace tileloc;

namespace {

// The thesis camera, its exact table over the default plan view, and every pixel's floor point
// (beyond the plan area too), computed once for all test cases.
struct Rig {
  CameraModel cam;
  CalibTable table;
  cv::Mat floor;  // CV_64FC2 robot-frame floor point per pixel centre
  Rig() : table(CalibTable::from_camera(cam, PlanGeometry{})) {
    const auto& in = cam.intrinsics();
    floor.create(in.height, in.width, CV_64FC2);
    for (int v = 0; v < in.height; ++v)
      for (int u = 0; u < in.width; ++u) {
        Vec2 f;
        const double nan = std::numeric_limits<double>::quiet_NaN();
        floor.at<cv::Vec2d>(v, u) = cam.pixel_to_floor({double(u), double(v)}, f) ? cv::Vec2d(f.x, f.y) : cv::Vec2d(nan, nan);
      }
  }
};
const Rig& rig() {
  static const Rig r;
  return r;
}

struct Scene {
  Pose2 pose{0.13, -0.07, 0.3};
  TileGrid grid;           // 12 in tiles
  double grout = 0.004;    // grout line width, m
  double tile = 150, line = 115;
  double noise = 3;        // speckle, gray-level sd
};

double overlap(double a0, double a1, double b0, double b1) { return std::max(0.0, std::min(a1, b1) - std::max(a0, b0)); }

// Renders the floor as the camera sees it: each pixel's footprint (from the local Jacobian)
// averaged over the grout strips along the footprint's extent across each line family.
cv::Mat render(const Scene& s) {
  const cv::Mat& F = rig().floor;
  cv::Mat img(F.rows, F.cols, CV_8UC1);
  cv::RNG rng(12345);
  const double c = std::cos(s.pose.theta), sn = std::sin(s.pose.theta);
  for (int v = 0; v < F.rows; ++v)
    for (int u = 0; u < F.cols; ++u) {
      const cv::Vec2d f = F.at<cv::Vec2d>(v, u);
      const cv::Vec2d fu = F.at<cv::Vec2d>(v, std::min(u + 1, F.cols - 1)) - F.at<cv::Vec2d>(v, std::max(u - 1, 0));
      const cv::Vec2d fv = F.at<cv::Vec2d>(std::min(v + 1, F.rows - 1), u) - F.at<cv::Vec2d>(std::max(v - 1, 0), u);
      const double su = (u == 0 || u == F.cols - 1) ? 1.0 : 0.5, sv = (v == 0 || v == F.rows - 1) ? 1.0 : 0.5;
      const Vec2 w = s.pose.apply({f[0], f[1]});
      // world-frame derivatives of the footprint
      const double xu = su * (c * fu[0] - sn * fu[1]), yu = su * (sn * fu[0] + c * fu[1]);
      const double xv = sv * (c * fv[0] - sn * fv[1]), yv = sv * (sn * fv[0] + c * fv[1]);
      const double ex = 0.5 * (std::abs(xu) + std::abs(xv)), ey = 0.5 * (std::abs(yu) + std::abs(yv));
      const double dx = cyclic_diff(w.x, s.grid.origin_x, s.grid.period_x);
      const double dy = cyclic_diff(w.y, s.grid.origin_y, s.grid.period_y);
      const double g = 0.5 * s.grout;
      const double cx = overlap(dx - ex, dx + ex, -g, g) / (2 * ex), cy = overlap(dy - ey, dy + ey, -g, g) / (2 * ey);
      double cov = cx + cy - cx * cy;
      if (!std::isfinite(cov)) cov = 0;  // above the horizon: plain wall
      const double val = s.tile * (1 - cov) + s.line * cov + (s.noise > 0 ? rng.gaussian(s.noise) : 0.0);
      img.at<uchar>(v, u) = cv::saturate_cast<uchar>(val);
    }
  return img;
}

struct LineStats {
  long n = 0, near = 0, near_x = 0, near_y = 0;
  double mean_dx = 0, mean_dy = 0;
};
// Folds world positions of the points onto the grid.
LineStats line_stats(const PlanEdges& e, const Scene& s) {
  LineStats st;
  for (const EdgePoint& p : e.points) {
    const Vec2 w = s.pose.apply({p.x, p.y});
    const double dx = cyclic_diff(w.x, s.grid.origin_x, s.grid.period_x);
    const double dy = cyclic_diff(w.y, s.grid.origin_y, s.grid.period_y);
    ++st.n;
    if (std::min(std::abs(dx), std::abs(dy)) < 0.02) ++st.near;
    if (std::abs(dx) < 0.02 && std::abs(dy) > 0.04) {
      ++st.near_x;
      st.mean_dx += dx;
    }
    if (std::abs(dy) < 0.02 && std::abs(dx) > 0.04) {
      ++st.near_y;
      st.mean_dy += dy;
    }
  }
  if (st.near_x) st.mean_dx /= double(st.near_x);
  if (st.near_y) st.mean_dy /= double(st.near_y);
  return st;
}

}  // namespace

TEST_CASE("plan: edge points of a rendered frame lie on the true grid lines (within a cell)") {
  const Scene s;
  const cv::Mat img = render(s);
  PlanOptions o;
  PlanStats st;
  const PlanEdges e = plan_edges(img, rig().table, o, &st);
  CHECK(e.plan.cols() == 1000);
  const LineStats ls = line_stats(e, s);
  MESSAGE("points " << ls.n << " near lines " << ls.near << " x-line mean " << ls.mean_dx << " y-line mean "
                    << ls.mean_dy << " off floor " << st.off_floor);
  CHECK(ls.n > 2000);
  CHECK(st.plan_edges == ls.n);
  CHECK(st.image_edges >= ls.n);
  CHECK(double(ls.near) / double(ls.n) > 0.7);  // smoothed edges: a band of ~+-1.5 px
  CHECK(ls.near_x > 300);
  CHECK(ls.near_y > 300);
  const double cell = e.plan.cell;
  CHECK(std::abs(ls.mean_dx) < cell);
  CHECK(std::abs(ls.mean_dy) < cell);
  // every point is inside the plan view
  for (const EdgePoint& p : e.points) {
    REQUIRE(p.x >= e.plan.x_min);
    REQUIRE(p.x < e.plan.x_max);
    REQUIRE(p.y > e.plan.y_min);
    REQUIRE(p.y <= e.plan.y_max);
    REQUIRE(p.w == 1.0f);
  }
  // The same scene seen from a pose 4 cm to the side: the folded positions no longer match.
  Scene wrong = s;
  wrong.pose.y += 0.04;
  wrong.pose.x += 0.04;
  CHECK(double(line_stats(e, wrong).near) / double(ls.n) < 0.5);
}

TEST_CASE("plan: the points' floor gradients lie across the grout lines and give the lines' polarity") {
  // A tilesim frame (grout darker than the tiles): at the edge points beside a line the
  // brightness grows away from it, so the fit's polarity is high; the negative image (light
  // grout) gives the same edges and grid with the opposite polarity.
  const SimScene sc = sim_preset_scene("static", 1);
  SimRenderOptions ro;
  ro.bayer = true;
  ro.noise_seed = 3;
  const Pose2 pose{2.13, -1.41, 0.37};
  const cv::Mat gray = bayer_rggb_to_gray(render_frame(sc, pose, ro), BayerMethod::direct);
  const CalibTable table = CalibTable::from_camera(sc.camera, PlanGeometry{});
  PlanOptions o;
  o.gradients = true;
  const PlanEdges e = plan_edges(gray, table, o);
  REQUIRE(e.gradient.size() == e.points.size());
  // the gradient of a point beside an x line (world x = const) lies along world x and points
  // away from the line; likewise for y
  const TileGrid& grid = sc.grid;
  const double c = std::cos(pose.theta), sn = std::sin(pose.theta);
  long across = 0, away = 0, tested = 0;
  for (size_t i = 0; i < e.points.size(); ++i) {
    const Vec2 w = pose.apply({e.points[i].x, e.points[i].y});
    const double dx = cyclic_diff(w.x, grid.origin_x, grid.period_x);
    const double dy = cyclic_diff(w.y, grid.origin_y, grid.period_y);
    const bool x_line = std::abs(dx) > 0.002 && std::abs(dx) < 0.015 && std::abs(dy) > 0.04;
    const bool y_line = std::abs(dy) > 0.002 && std::abs(dy) < 0.015 && std::abs(dx) > 0.04;
    if (!x_line && !y_line) continue;
    const cv::Vec2f g = e.gradient[i];
    const double gwx = c * g[0] - sn * g[1], gwy = sn * g[0] + c * g[1];  // world frame
    const double along_normal = x_line ? gwx : gwy, d = x_line ? dx : dy;
    ++tested;
    across += std::abs(along_normal) > std::sqrt(0.5) * std::hypot(gwx, gwy);
    away += (along_normal > 0) == (d > 0);
  }
  MESSAGE(tested << " points beside lines, " << across << " with the gradient within 45 deg of the normal, " << away
                 << " pointing away from the line");
  REQUIRE(tested > 1000);
  CHECK(double(across) / double(tested) > 0.85);
  CHECK(double(away) / double(tested) > 0.85);
  MatchOptions mo;
  mo.grid = grid;
  const Pose2 prior{pose.x + 0.01, pose.y - 0.02, pose.theta + deg2rad(0.5)};
  const MatchResult m = match_frame(e, prior, mo);
  REQUIRE(m.ok);
  CHECK(std::abs(m.pose.x - pose.x) < 0.005);
  CHECK(std::abs(m.pose.y - pose.y) < 0.005);
  MESSAGE("polarity " << m.polarity_x << " " << m.polarity_y);
  CHECK(m.polarity_x > 0.6);
  CHECK(m.polarity_y > 0.6);
  cv::Mat negative;
  cv::bitwise_not(gray, negative);
  const MatchResult mn = match_frame(plan_edges(negative, table, o), prior, mo);
  REQUIRE(mn.ok);
  CHECK(std::abs(mn.pose.x - pose.x) < 0.005);
  CHECK(mn.polarity_x < -0.6);
  CHECK(mn.polarity_y < -0.6);
  // without gradients (a plan-view edge image) there is none
  const MatchResult none = match_frame(plan_edges(gray, table, PlanOptions{}), prior, mo);
  CHECK(std::isnan(none.polarity_x));
  CHECK_FALSE(to_json(none, mo)["refine"].contains("polarity_x"));
  CHECK(to_json(m, mo)["refine"]["polarity_x"].get<double>() == doctest::Approx(m.polarity_x));
}

TEST_CASE("plan: plan-view images carry the points' strengths and gradient directions to the matcher") {
  // Points with weights and gradients through the two images and back: a cell keeps the
  // strongest point's weight and gradient direction (to the 1.4 degree step of its code).
  PlanEdges e;
  const PlanGeometry& g = e.plan;
  const float x0 = static_cast<float>(g.col_x(10)), y0 = static_cast<float>(g.row_y(20));
  const float x1 = static_cast<float>(g.col_x(500)), y1 = static_cast<float>(g.row_y(300));
  e.points = {{x0, y0, 0.4f}, {x0, y0, 0.9f}, {x1, y1, 1.0f}, {x1, y1, 1.0f}, {x0, y1, 0.5f}};
  e.gradient = {{0.0f, 5.0f}, {-3.0f, -3.0f}, {1.0f, 0.0f}, {0.0f, 1.0f}, {0.0f, 0.0f}};
  cv::Mat img, grad;
  plan_edges_to_image(e, img, &grad);
  CHECK(cv::countNonZero(img) == 3);
  CHECK(cv::countNonZero(grad) == 2);  // the cell of the point without a gradient has none
  const PlanEdges back = plan_edges_from_image(img, g, &grad);
  REQUIRE(back.points.size() == 3);
  REQUIRE(back.gradient.size() == 3);
  auto angle_of = [](cv::Vec2f v) { return std::atan2(static_cast<double>(v[1]), static_cast<double>(v[0])); };
  for (size_t i = 0; i < back.points.size(); ++i) {
    const EdgePoint& p = back.points[i];
    if (p.x == x0 && p.y == y0) {  // the stronger of the two: -135 degrees
      CHECK(p.w == doctest::Approx((1 + std::lround(0.9 * 254)) / 255.0).epsilon(1e-6));
      CHECK(std::abs(angle_diff(angle_of(back.gradient[i]), deg2rad(-135))) < deg2rad(0.8));
    } else if (p.x == x1) {  // equal strengths: the first
      CHECK(std::abs(angle_diff(angle_of(back.gradient[i]), 0.0)) < deg2rad(0.8));
    } else {
      CHECK(back.gradient[i] == cv::Vec2f(0, 0));
    }
    CHECK(std::hypot(back.gradient[i][0], back.gradient[i][1]) == doctest::Approx(p.x == x0 && p.y == y1 ? 0 : 1));
  }
  // every code decodes to its own direction
  for (int k = 0; k < 360; k += 7) {
    PlanEdges one;
    one.points = {{x1, y1, 1.0f}};
    const double a = deg2rad(k - 180 + 0.3);
    one.gradient = {{static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))}};
    plan_edges_to_image(one, img, &grad);
    const PlanEdges b = plan_edges_from_image(img, g, &grad);
    CHECK(std::abs(angle_diff(angle_of(b.gradient[0]), a)) < deg2rad(0.72));
  }
  // without a gradient image: no gradients
  CHECK(plan_edges_from_image(img, g).gradient.empty());
}

TEST_CASE("plan: the fused sobel pass equals detect_edges + plan_edges_from_map") {
  const Scene s;
  const cv::Mat img = render(s);
  PlanOptions o;
  o.weight_strength = true;
  o.weight_area = true;
  o.edges.mask = cv::Mat::zeros(img.size(), CV_8UC1);
  o.edges.mask.rowRange(400, 480).setTo(1);
  PlanStats a, b;
  const PlanEdges fused = plan_edges(img, rig().table, o, &a);
  const PlanEdges generic = plan_edges_from_map(detect_edges(img, o.edges), rig().table, o, &b);
  REQUIRE(fused.points.size() == generic.points.size());
  for (size_t i = 0; i < fused.points.size(); ++i) {
    REQUIRE(fused.points[i].x == generic.points[i].x);
    REQUIRE(fused.points[i].y == generic.points[i].y);
    REQUIRE(fused.points[i].w == doctest::Approx(generic.points[i].w).epsilon(1e-5));
  }
  CHECK(a.image_edges == b.image_edges);
  CHECK(a.off_floor == b.off_floor);
}

namespace {
// The reference path: the plain detector (detect_edges) and the pixel-by-pixel mapping.
void check_same_as_reference(const cv::Mat& gray, const CalibTable& table, const PlanOptions& o, const char* what) {
  PlanStats a, b;
  const PlanEdges fast = plan_edges(gray, table, o, &a);
  const PlanEdges ref = plan_edges_from_map(detect_edges(gray, o.edges), table, o, &b);
  INFO(what);
  REQUIRE(fast.points.size() == ref.points.size());
  size_t same_xy = 0, same_w = 0;
  for (size_t i = 0; i < fast.points.size(); ++i) {
    same_xy += fast.points[i].x == ref.points[i].x && fast.points[i].y == ref.points[i].y;
    same_w += std::abs(fast.points[i].w - ref.points[i].w) <= 1e-5f * std::max(1.0f, ref.points[i].w);
  }
  CHECK(same_xy == ref.points.size());  // the same pixels, in the same order, to the bit
  CHECK(same_w == ref.points.size());   // weights: float vs double square root only
  CHECK(a.image_edges == b.image_edges);
  CHECK(a.off_floor == b.off_floor);
  CHECK(a.direction_rejected == b.direction_rejected);
  CHECK(a.plan_edges == b.plan_edges);
  CHECK(a.thresholds.low == b.thresholds.low);
  CHECK(a.thresholds.high == b.thresholds.high);
  // the points' floor gradients: the same Jacobian blocks and image gradients on both paths
  REQUIRE(fast.gradient.size() == (o.gradients ? fast.points.size() : 0));
  REQUIRE(ref.gradient.size() == fast.gradient.size());
  size_t same_g = 0;
  for (size_t i = 0; i < fast.gradient.size(); ++i) same_g += fast.gradient[i] == ref.gradient[i];
  CHECK(same_g == fast.gradient.size());
}
}  // namespace

TEST_CASE("plan: the fast fused pass gives exactly the reference's edge points on a tilesim frame") {
  // A raw Bayer frame of the distracters preset (walls, tape, stains) at a pose of its run.
  const SimScene sc = sim_preset_scene("distracters", 1);
  SimRenderOptions ro;
  ro.bayer = true;
  ro.noise_seed = 17;
  const Pose2 pose{5.34, 28.08, -1.587};
  const cv::Mat gray = bayer_rggb_to_gray(render_frame(sc, pose, ro), BayerMethod::direct);
  const CalibTable table = CalibTable::from_camera(sc.camera, PlanGeometry{});
  PlanOptions o;
  PlanStats st;
  const PlanEdges def = plan_edges(gray, table, o, &st);
  MESSAGE("tilesim frame: " << st.image_edges << " edge pixels, " << st.off_floor << " off the floor, "
                            << def.points.size() << " points, thresholds " << st.thresholds.low << " "
                            << st.thresholds.high);
  CHECK(def.points.size() > 3000);
  CHECK(st.off_floor > 1000);  // walls and the far floor: edge pixels outside the plan view
  check_same_as_reference(gray, table, o, "defaults (automatic thresholds)");
  o.edges.low = 12;
  o.edges.high = 40;
  check_same_as_reference(gray, table, o, "fixed thresholds");
  o.edges.low = 0;
  o.edges.high = 1e9;
  check_same_as_reference(gray, table, o, "every nonzero gradient");
  o = PlanOptions{};
  o.edges.direction_tolerance = deg2rad(10);
  o.edges.heading = pose.theta;
  check_same_as_reference(gray, table, o, "direction filter");
  o = PlanOptions{};
  o.weight_area = true;
  o.weight_strength = true;
  o.edges.mask = cv::Mat::zeros(gray.size(), CV_8UC1);
  o.edges.mask(cv::Rect(101, 300, 233, 180)).setTo(255);  // block edges not on 16-pixel bounds
  check_same_as_reference(gray, table, o, "weights and a mask");
  o = PlanOptions{};
  o.edges.smooth = 0;
  check_same_as_reference(gray, table, o, "no smoothing");
  // the strong-edge guard: off, wider, on the strong pixels only, and a low factor
  o = PlanOptions{};
  o.edges.guard.factor = 0;
  check_same_as_reference(gray, table, o, "guard off");
  o.edges.guard.factor = 1.2;
  o.edges.guard.radius = 9;
  check_same_as_reference(gray, table, o, "guard radius 9");
  o.edges.guard.radius = 0;
  o.edges.guard.factor = 0.9;
  check_same_as_reference(gray, table, o, "guard radius 0, factor below 1");
  o = PlanOptions{};
  o.edges.direction_tolerance = deg2rad(15);
  o.edges.heading = pose.theta;
  o.edges.guard.radius = 2;
  o.weight_strength = true;
  check_same_as_reference(gray, table, o, "guard with the direction filter and strength weights");
  // thin edges: the fused pass thins the accepted pixels as detect_edges does
  o = PlanOptions{};
  o.edges.thin = true;
  check_same_as_reference(gray, table, o, "thin");
  const PlanEdges thin = plan_edges(gray, table, o);
  CHECK(thin.points.size() < 0.6 * def.points.size());
  o.weight_area = true;
  o.weight_strength = true;
  o.edges.direction_tolerance = deg2rad(20);
  o.edges.heading = pose.theta;
  o.edges.mask = cv::Mat::zeros(gray.size(), CV_8UC1);
  o.edges.mask(cv::Rect(101, 300, 233, 180)).setTo(255);
  check_same_as_reference(gray, table, o, "thin, weights, direction filter and a mask");
  // the points' gradients (tilematch --calib keeps them for the edge polarity)
  o = PlanOptions{};
  o.gradients = true;
  check_same_as_reference(gray, table, o, "gradients");
  o.weight_strength = true;
  o.edges.thin = true;
  check_same_as_reference(gray, table, o, "gradients, thin, strength weights");

  // A second table (its own buffer) with the left half and a hole off the floor: the per-table
  // floor lookup follows the table handed in, also when switching back and forth.
  CalibTable cut = table;
  cut.image_to_floor = table.image_to_floor.clone();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cut.image_to_floor.colRange(0, 321).setTo(cv::Scalar(nan, nan));
  cut.image_to_floor(cv::Rect(400, 250, 37, 21)).setTo(cv::Scalar(nan, nan));
  check_same_as_reference(gray, cut, PlanOptions{}, "cut table");
  const PlanEdges cut_pts = plan_edges(gray, cut, PlanOptions{});
  CHECK(cut_pts.points.size() < def.points.size());
  CHECK(plan_edges(gray, table, PlanOptions{}).points.size() == def.points.size());
  CHECK(plan_edges(gray, cut, PlanOptions{}).points.size() == cut_pts.points.size());

  // One workspace across both tables' PlanTables, back and forth: the workspace holds buffers
  // only, each call follows the table handed in.
  const PlanTable pt(table), pt_cut(cut);
  PlanWorkspace ws;
  PlanEdges e;
  for (int round = 0; round < 2; ++round) {
    plan_edges(gray, pt_cut, PlanOptions{}, ws, e);
    CHECK(e.points.size() == cut_pts.points.size());
    plan_edges(gray, pt, PlanOptions{}, ws, e);
    CHECK(e.points.size() == def.points.size());
  }
  // a table built without gradients refuses options that want them
  const PlanTable no_gradients(table, false);
  PlanOptions want;
  want.gradients = true;
  CHECK_THROWS_AS(plan_edges(gray, no_gradients, want, ws, e), std::logic_error);
  plan_edges(gray, no_gradients, PlanOptions{}, ws, e);
  CHECK(e.points.size() == def.points.size());
}

TEST_CASE("plan: filling one PlanEdges frame after frame gives each frame's own points") {
  // The buffer-reusing overload (a tool's loop): a frame with many edges, then one with few (a
  // stale tail would show), then without gradients (a stale gradient array would show).
  const SimScene sc = sim_preset_scene("distracters", 1);
  SimRenderOptions ro;
  ro.bayer = true;
  ro.noise_seed = 5;
  const cv::Mat busy = bayer_rggb_to_gray(render_frame(sc, Pose2{5.34, 28.08, -1.587}, ro), BayerMethod::direct);
  const Scene quiet_scene;
  const cv::Mat quiet = render(quiet_scene);
  const CalibTable table = CalibTable::from_camera(sc.camera, PlanGeometry{});
  PlanOptions with_gradients;
  with_gradients.gradients = true;
  const PlanOptions without_gradients;
  const PlanTable plan_table(table);
  PlanWorkspace ws;
  PlanEdges reused;
  struct Step {
    const cv::Mat* image;
    const PlanOptions* options;
  };
  size_t previous = 0;
  for (const Step& st : {Step{&busy, &with_gradients}, Step{&quiet, &with_gradients}, Step{&busy, &without_gradients}}) {
    PlanStats a, b;
    plan_edges(*st.image, plan_table, *st.options, ws, reused, &a);
    const PlanEdges fresh = plan_edges(*st.image, table, *st.options, &b);
    REQUIRE(reused.points.size() == fresh.points.size());
    CHECK(reused.points.size() != previous);  // the frames differ, so a stale size would show
    previous = reused.points.size();
    size_t same = 0;
    for (size_t i = 0; i < fresh.points.size(); ++i)
      same += reused.points[i].x == fresh.points[i].x && reused.points[i].y == fresh.points[i].y &&
              reused.points[i].w == fresh.points[i].w;
    CHECK(same == fresh.points.size());
    REQUIRE(reused.gradient.size() == fresh.gradient.size());
    CHECK(reused.gradient.size() == (st.options->gradients ? fresh.points.size() : 0));
    CHECK(std::equal(reused.gradient.begin(), reused.gradient.end(), fresh.gradient.begin()));
    CHECK(a.image_edges == b.image_edges);
    CHECK(a.plan_edges == b.plan_edges);
  }
}

TEST_CASE("plan: area weights add up to the cells a full remap would fill") {
  const CalibTable& t = rig().table;
  EdgeMap all;
  all.strength = cv::Mat::ones(t.image_height, t.image_width, CV_32FC1);
  all.gx = cv::Mat::zeros(t.image_height, t.image_width, CV_16SC1);
  all.gy = cv::Mat::zeros(t.image_height, t.image_width, CV_16SC1);
  all.thresholds = {0, 1};
  all.count = long(all.strength.total());
  PlanOptions o;
  o.weight_area = true;
  const PlanEdges e = plan_edges_from_map(all, t, o);
  double sum = 0;
  for (const EdgePoint& p : e.points) sum += p.w;
  long cells = 0;
  for (int r = 0; r < t.plan_to_image.rows; ++r)
    for (int c = 0; c < t.plan_to_image.cols; ++c) {
      const cv::Vec2f uv = t.plan_to_image.at<cv::Vec2f>(r, c);
      if (!std::isnan(uv[0]) && uv[0] >= 0 && uv[1] >= 0 && uv[0] <= t.image_width - 1 && uv[1] <= t.image_height - 1)
        ++cells;
    }
  MESSAGE("area-weight sum " << sum << " plan cells " << cells);
  CHECK(sum == doctest::Approx(double(cells)).epsilon(0.03));
}

TEST_CASE("plan: direction filter keeps the grid's edges and drops the rest") {
  Scene s;
  const cv::Mat img = render(s);
  PlanOptions o;
  const LineStats base = line_stats(plan_edges(img, rig().table, o), s);
  o.edges.direction_tolerance = deg2rad(20);
  o.edges.heading = s.pose.theta;
  PlanStats st;
  const LineStats kept = line_stats(plan_edges(img, rig().table, o, &st), s);
  MESSAGE("near-line points " << base.near << " of " << base.n << " -> " << kept.near << " of " << kept.n);
  CHECK(st.direction_rejected > 0);
  CHECK(kept.near > 0.8 * base.near);
  CHECK(double(kept.near) / kept.n >= double(base.near) / base.n);
  // a heading 45 deg off: the grid's own edges are rejected
  o.edges.heading = s.pose.theta + deg2rad(45);
  const LineStats off = line_stats(plan_edges(img, rig().table, o), s);
  CHECK(off.near < 0.2 * base.near);
}

TEST_CASE("plan: gray plan view shows the grout lines; bad sizes are input errors") {
  Scene s;
  s.noise = 0;
  s.grout = 0.01;
  const cv::Mat img = render(s);
  const cv::Mat pv = plan_view_gray(img, rig().table);
  const PlanGeometry& g = rig().table.plan;
  REQUIRE(pv.rows == g.rows());
  REQUIRE(pv.cols == g.cols());
  double on = 0, off = 0;
  long n_on = 0, n_off = 0;
  for (int r = 0; r < pv.rows; r += 3)
    for (int c = 0; c < pv.cols; c += 3) {
      const uchar val = pv.at<uchar>(r, c);
      if (val == 0) continue;  // no floor seen
      const Vec2 w = s.pose.apply({g.col_x(c), g.row_y(r)});
      const double d = std::min(std::abs(cyclic_diff(w.x, 0, s.grid.period_x)), std::abs(cyclic_diff(w.y, 0, s.grid.period_y)));
      if (d < 0.002) on += val, ++n_on;
      if (d > 0.03) off += val, ++n_off;
    }
  REQUIRE(n_on > 100);
  CHECK(on / n_on < off / n_off - 15);
  CHECK(pv.at<uchar>(0, 0) == 0);  // far left corner: outside the image

  const cv::Mat small(240, 320, CV_8UC1, cv::Scalar(100));
  CHECK_THROWS_WITH_AS(plan_edges(small, rig().table, PlanOptions{}), doctest::Contains("320x240"), InputError);
  PlanOptions o;
  o.edges.mask = cv::Mat::zeros(10, 10, CV_8UC1);
  CHECK_THROWS_AS(plan_edges(img, rig().table, o), InputError);
  CHECK_THROWS_AS(plan_view_gray(small, rig().table), InputError);
}

TEST_CASE("plan: thin edges lie closer to their lines' edges than the thresholded band") {
  const Scene s;
  const cv::Mat img = render(s);
  // The spread of |d| (d: distance from the x line) over the points near x lines, in 0.5 m
  // stretches of range (the blurred edges lie further out where a pixel covers more floor):
  // the RMS of |d| about its stretch's mean. The band spreads over the 2-4 pixels that pass the
  // thresholds; a ridge is one point per crossing.
  auto spread = [&](const PlanEdges& e, long* n) {
    double s1[16] = {}, s2[16] = {}, c[16] = {};
    *n = 0;
    for (const EdgePoint& p : e.points) {
      const Vec2 w = s.pose.apply({p.x, p.y});
      const double dx = cyclic_diff(w.x, s.grid.origin_x, s.grid.period_x);
      const double dy = cyclic_diff(w.y, s.grid.origin_y, s.grid.period_y);
      if (!(std::abs(dx) < 0.015 && std::abs(dy) > 0.04)) continue;
      const int k = std::clamp(static_cast<int>(p.x / 0.5), 0, 15);
      s1[k] += std::abs(dx), s2[k] += dx * dx, c[k] += 1;
      ++*n;
    }
    double ss = 0;
    for (int k = 0; k < 16; ++k)
      if (c[k] > 0) ss += s2[k] - s1[k] * s1[k] / c[k];
    return std::sqrt(ss / double(*n));
  };
  PlanOptions o;
  const PlanEdges band = plan_edges(img, rig().table, o, nullptr);
  o.edges.thin = true;
  PlanStats st;
  const PlanEdges thin = plan_edges(img, rig().table, o, &st);
  long nb = 0, nt = 0;
  const double rb = spread(band, &nb), rt = spread(thin, &nt);
  MESSAGE("near x lines: band " << nb << " points, spread " << rb * 1e3 << " mm; thin " << nt << ", " << rt * 1e3
                                << " mm");
  CHECK(st.plan_edges == long(thin.points.size()));
  CHECK(nt > 300);
  CHECK(nt < 0.6 * nb);
  CHECK(rt < 0.75 * rb);
  for (const EdgePoint& p : thin.points) {  // interpolated points stay inside the plan view
    REQUIRE(p.x >= thin.plan.x_min);
    REQUIRE(p.x < thin.plan.x_max);
    REQUIRE(p.y > thin.plan.y_min);
    REQUIRE(p.y <= thin.plan.y_max);
  }
}
