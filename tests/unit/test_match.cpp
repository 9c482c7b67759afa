#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>

#include "tileloc/core/errors.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/match/record.hpp"
#include "tileloc/match/pose.hpp"

using namespace tileloc;

namespace {

// The plan view of an exact tile grid seen from `truth`: every cell whose centre lies on one of
// the two edges of a grout line (of width `grout`) is an edge point, as a Sobel detector gives.
PlanEdges grid_plan(const Pose2& truth, const TileGrid& g, double grout = 0.004, const PlanGeometry& plan = {}) {
  PlanEdges e;
  e.plan = plan;
  const double half_cell = 0.5 * plan.cell;
  for (int r = 0; r < plan.rows(); ++r)
    for (int c = 0; c < plan.cols(); ++c) {
      const Vec2 w = truth.apply({plan.col_x(c), plan.row_y(r)});
      const double dx = std::abs(cyclic_diff(w.x, g.origin_x, g.period_x));
      const double dy = std::abs(cyclic_diff(w.y, g.origin_y, g.period_y));
      if (std::abs(dx - 0.5 * grout) < half_cell || std::abs(dy - 0.5 * grout) < half_cell)
        e.points.push_back({static_cast<float>(plan.col_x(c)), static_cast<float>(plan.row_y(r)), 1.0f});
    }
  return e;
}

void check_pose(const MatchResult& m, const Pose2& truth, double pos_tol, double ang_tol) {
  REQUIRE(m.ok);
  CHECK(std::abs(m.pose.x - truth.x) < pos_tol);
  CHECK(std::abs(m.pose.y - truth.y) < pos_tol);
  CHECK(std::abs(angle_diff(m.pose.theta, truth.theta)) < ang_tol);
}

// Edge points scattered uniformly over the plan view, `on_lines` of the first `total` moved onto
// the grid lines (alternately an x and a y line), each at side(x_family, line, along, coin) from
// its line plus a normal spread; coin is uniform in [0, 1).
PlanEdges line_plan(const Pose2& truth, const TileGrid& g, unsigned seed, int total, int on_lines, double spread_sd,
                    const std::function<double(bool, long, double, double)>& side) {
  const PlanGeometry plan;
  const Pose2 to_plan = truth.inverse();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(plan.x_min, plan.x_max), uy(plan.y_min, plan.y_max), coin(0, 1);
  std::normal_distribution<double> spread(0.0, spread_sd);
  PlanEdges e;
  e.plan = plan;
  auto inside = [&](Vec2 p) { return p.x > plan.x_min && p.x < plan.x_max && p.y > plan.y_min && p.y < plan.y_max; };
  for (int i = 0; i < total; ++i) {
    Vec2 p{ux(rng), uy(rng)};
    if (i < on_lines) {
      Vec2 w = truth.apply(p);
      const bool xf = i % 2 == 0;
      const double P = xf ? g.period_x : g.period_y;
      const long line = std::lround((xf ? w.x : w.y) / P);
      const double off = side(xf, line, xf ? w.y : w.x, coin(rng));
      (xf ? w.x : w.y) = P * static_cast<double>(line) + off + spread(rng);
      p = to_plan.apply(w);
      if (!inside(p)) continue;
    }
    e.points.push_back({static_cast<float>(p.x), static_cast<float>(p.y), 1.0f});
  }
  return e;
}

// Edge points as tilesim frames give them: each grout line shows as two broad humps of points
// (one per edge, 8 mm either side of the line, spread 4 mm) over texture edges scattered
// uniformly, about as many of them as line points within the refinement's band. `far_share` is
// the share of a line's points on its side away from the grid origin (0.5: balanced).
PlanEdges textured_plan(const Pose2& truth, const TileGrid& g, double far_share = 0.5) {
  return line_plan(truth, g, 7, 18000, 6000, 0.004,
                   [&](bool, long, double, double coin) { return coin < far_share ? 0.008 : -0.008; });
}

// As textured_plan, but along each line the points come in 15 cm stretches that show both
// edges, only the near one or only the far one, as thresholded tilesim edges do (the tiles on
// the two sides of a line differ in brightness).
PlanEdges patchy_plan(const Pose2& truth, const TileGrid& g) {
  return line_plan(truth, g, 11, 12000, 8000, 0.003, [](bool xf, long line, double along, double coin) {
    const long stretch = static_cast<long>(std::floor(along / 0.15));
    uint64_t z = static_cast<uint64_t>(line * 1000003 + stretch * 7919 + (xf ? 17 : 0)) + 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;  // splitmix64: a random kind per stretch
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    const uint64_t kind = (z ^ (z >> 31)) % 3;  // both edges, the near one, the far one
    return kind == 1 ? -0.008 : kind == 2 ? 0.008 : (coin < 0.5 ? -0.008 : 0.008);
  });
}

}  // namespace

TEST_CASE("match: an exact grid at a known offset and heading gives that pose to sub-millimetre") {
  MatchOptions o;
  for (const Pose2 truth : {Pose2{1.2345, -0.5678, deg2rad(0.37)}, Pose2{-3.01, 2.2, deg2rad(31.3)},
                            Pose2{0.1, 0.2, deg2rad(-92.77)}, Pose2{5.0, 5.0, deg2rad(179.9)}}) {
    CAPTURE(truth.theta);
    const PlanEdges e = grid_plan(truth, o.grid);
    const Pose2 prior{truth.x + 0.05, truth.y - 0.07, truth.theta + deg2rad(1.1)};
    const MatchResult m = match_frame(e, prior, o);
    check_pose(m, truth, 0.0005, deg2rad(0.015));
    CHECK(m.offset_x == doctest::Approx(grid_offset(truth.x, o.grid.period_x, 0)).epsilon(0.002));
    CHECK(m.conf_x.values.size() == 100);
    CHECK(m.conf_theta.values.size() == 41);
    CHECK(m.flags.empty());
  }
}

TEST_CASE("match: the refinement converges within a few steps on blurred edges over a textured floor") {
  // Reweighted least squares converges only linearly on such points (each step about 0.8 of the
  // last); the Newton steps must reach the converged fit within 4.
  MatchOptions o;
  const Pose2 truth{2.37, -1.11, deg2rad(23.4)};
  const PlanEdges e = textured_plan(truth, o.grid);
  const Pose2 prior{truth.x + 0.03, truth.y + 0.04, truth.theta - deg2rad(0.8)};
  MatchOptions converged = o;
  converged.refine_iterations = 50;
  MatchOptions few = o;
  few.refine_iterations = 4;
  const MatchResult a = match_frame(e, prior, converged), b = match_frame(e, prior, few);
  check_pose(a, truth, 0.002, deg2rad(0.05));  // the statistical error of these points
  REQUIRE(b.ok);
  CHECK(std::abs(angle_diff(a.pose.theta, b.pose.theta)) < 2e-6);
  CHECK(std::abs(a.pose.x - b.pose.x) < 2e-6);
  CHECK(std::abs(a.pose.y - b.pose.y) < 2e-6);
}

TEST_CASE("match: the offsets sit midway between the two edges when one edge passes more points") {
  // 62% of every line's points on its far side (from the grid origin): a fit over all points
  // leans that way by about 2 mm; the side balance takes the offsets where both edges weigh alike.
  MatchOptions o;
  o.line_model = LineModel::single;
  const Pose2 truth{2.37, -1.11, deg2rad(3.4)};
  const PlanEdges e = textured_plan(truth, o.grid, 0.62);
  const Pose2 prior{truth.x + 0.03, truth.y + 0.04, truth.theta - deg2rad(0.8)};
  MatchOptions plain = o;
  plain.balance_sides = false;
  const MatchResult bal = match_frame(e, prior, o), all = match_frame(e, prior, plain);
  REQUIRE(bal.ok);
  REQUIRE(all.ok);
  // The offsets are grid offsets: a line shifted by +d moves the pose by -d.
  CHECK(all.pose.x < truth.x - 0.0012);
  CHECK(all.pose.y < truth.y - 0.0012);
  CHECK(std::abs(bal.pose.x - truth.x) < 0.0006);
  CHECK(std::abs(bal.pose.y - truth.y) < 0.0006);
  // The heading keeps the plain fit (the second pass selects around slightly other offsets).
  CHECK(std::abs(angle_diff(bal.pose.theta, all.pose.theta)) < 5e-5);
}

TEST_CASE("match: the edge-pair model is not pulled by stretches of a line that show one edge only") {
  // One line through such points leans towards the edge shown along each stretch: 0.046 and
  // 0.061 deg here. The pair model fits both edges and their separation (errors 0.004 and
  // 0.002 deg, under 0.2 mm).
  MatchOptions o;
  REQUIRE(o.line_model == LineModel::edge_pair);
  MatchOptions single = o;
  single.line_model = LineModel::single;
  for (const Pose2 truth : {Pose2{2.37, -1.11, deg2rad(3.4)}, Pose2{-0.52, 0.81, deg2rad(-41.0)}}) {
    CAPTURE(truth.theta);
    const PlanEdges e = patchy_plan(truth, o.grid);
    const Pose2 prior{truth.x + 0.03, truth.y + 0.04, truth.theta - deg2rad(0.8)};
    const MatchResult pair = match_frame(e, prior, o), one = match_frame(e, prior, single);
    REQUIRE(one.ok);
    CHECK(std::abs(angle_diff(one.pose.theta, truth.theta)) > deg2rad(0.04));
    check_pose(pair, truth, 0.0004, deg2rad(0.01));
    CHECK(std::abs(angle_diff(pair.pose.theta, truth.theta)) < 0.2 * std::abs(angle_diff(one.pose.theta, truth.theta)));
    // The fitted half-separation of the two edges (8 mm here).
    CHECK(pair.edge_offset_x == doctest::Approx(0.008).epsilon(0.1));
    CHECK(pair.edge_offset_y == doctest::Approx(0.008).epsilon(0.1));
    CHECK(one.edge_offset_x == 0);
  }
}

TEST_CASE("match: the grid-line contrast is the density on the fitted edges over that of the clutter") {
  // Lines of two edges 8 mm either side of the grout line (spread 3 mm) over uniform clutter.
  // Expected, per family: its L / 2 line points lie along A / P metres of line (A = the plan
  // area), 82% of them within 4 mm of their edge, in a zone 16 mm wide; the clutter has density
  // U / A everywhere, in the edge zone too. Contrast = (line density + U / A) / (U / A); within
  // 12%: line points moved off the plan are dropped, and the zones hold a few thousand points.
  MatchOptions o;
  const PlanGeometry plan;
  const double A = (plan.x_max - plan.x_min) * (plan.y_max - plan.y_min), P = o.grid.period_x;
  const double in_zone = std::erf(4.0 / 3.0 / std::sqrt(2.0));  // P(|N(0, 3 mm)| < 4 mm)
  const Pose2 truth{1.37, -2.11, deg2rad(-13.4)};
  const Pose2 prior{truth.x - 0.02, truth.y + 0.03, truth.theta + deg2rad(0.6)};
  double last = 0;
  for (const int on_lines : {1500, 3000, 6000, 9000}) {
    CAPTURE(on_lines);
    const int total = 18000;
    const PlanEdges e = line_plan(truth, o.grid, 5, total, on_lines, 0.003,
                                  [](bool, long, double, double coin) { return coin < 0.5 ? 0.008 : -0.008; });
    const double clutter = (total - on_lines) / A;
    const double line_density = 0.5 * on_lines / (A / P) * in_zone / 0.016;
    const double expected = (line_density + clutter) / clutter;
    const MatchResult m = match_frame(e, prior, o);
    check_pose(m, truth, 0.002, deg2rad(0.1));
    CHECK(m.contrast_x == doctest::Approx(expected).epsilon(0.12));
    CHECK(m.contrast_y == doctest::Approx(expected).epsilon(0.12));
    CHECK(m.contrast_x > last);  // more line points, more contrast
    last = m.contrast_x;
    const Json j = to_json(m, o);
    CHECK(j["refine"]["contrast_x"].get<double>() == doctest::Approx(m.contrast_x));
  }
  // the single-line model measures it at d = 0 with a zone half as wide: the same ratio here
  MatchOptions single = o;
  single.line_model = LineModel::single;
  const PlanEdges e = line_plan(truth, o.grid, 5, 18000, 6000, 0.003, [](bool, long, double, double) { return 0.0; });
  const MatchResult m = match_frame(e, prior, single);
  const double clutter = 12000 / A, line_density = 0.5 * 6000 / (A / P) * in_zone / 0.008;
  CHECK(m.contrast_x == doctest::Approx((line_density + clutter) / clutter).epsilon(0.12));
  // without refinement there is no fitted grid to measure it on
  MatchOptions coarse = o;
  coarse.refine = false;
  const MatchResult c = match_frame(e, prior, coarse);
  CHECK(std::isnan(c.contrast_x));
  CHECK_FALSE(to_json(c, coarse).contains("refine"));
}

TEST_CASE("match: the edge polarity is +1 for dark lines, -1 for light ones and falls with the clutter") {
  // The points of textured_plan-like lines get the gradient a dark line gives (pointing away
  // from the line along its normal); the clutter random directions. Within the fitted edges'
  // zone the clutter adds as many + as - on average, so the polarity is the line points' share
  // of the zone, 1 - 1 / contrast.
  MatchOptions o;
  const Pose2 truth{-0.42, 3.07, deg2rad(21.7)};
  const Pose2 prior{truth.x + 0.03, truth.y - 0.02, truth.theta - deg2rad(0.4)};
  const double c = std::cos(truth.theta), sn = std::sin(truth.theta);
  for (const int on_lines : {3000, 9000}) {
    CAPTURE(on_lines);
    // the line points (first) and the clutter (after them), as line_plan would mix them
    const PlanEdges lines = line_plan(truth, o.grid, 3, on_lines, on_lines, 0.003,
                                      [](bool, long, double, double coin) { return coin < 0.5 ? 0.008 : -0.008; });
    const PlanEdges clutter = line_plan(truth, o.grid, 4, 18000 - on_lines, 0, 0.003,
                                        [](bool, long, double, double) { return 0.0; });
    PlanEdges e = lines;
    e.points.insert(e.points.end(), clutter.points.begin(), clutter.points.end());
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> angle(-kPi, kPi);
    auto gradients = [&](double sign) {
      e.gradient.clear();
      for (size_t i = 0; i < e.points.size(); ++i) {
        const Vec2 w = truth.apply({e.points[i].x, e.points[i].y});
        const double dx = cyclic_diff(w.x, o.grid.origin_x, o.grid.period_x);
        const double dy = cyclic_diff(w.y, o.grid.origin_y, o.grid.period_y);
        double gx, gy;  // world frame: along the nearer line's normal, away from it
        if (i >= lines.points.size()) {
          const double a = angle(rng);
          gx = std::cos(a), gy = std::sin(a);
        } else if (std::abs(dx) < std::abs(dy)) {
          gx = dx > 0 ? sign : -sign, gy = 0;
        } else {
          gx = 0, gy = dy > 0 ? sign : -sign;
        }
        // to the robot frame
        e.gradient.emplace_back(static_cast<float>(c * gx + sn * gy), static_cast<float>(-sn * gx + c * gy));
      }
    };
    gradients(1);
    const MatchResult dark = match_frame(e, prior, o);
    check_pose(dark, truth, 0.002, deg2rad(0.1));
    CHECK(dark.polarity_x == doctest::Approx(1 - 1 / dark.contrast_x).epsilon(0.1));
    CHECK(dark.polarity_y == doctest::Approx(1 - 1 / dark.contrast_y).epsilon(0.1));
    gradients(-1);
    const MatchResult light = match_frame(e, prior, o);
    check_pose(light, truth, 0.002, deg2rad(0.1));
    CHECK(light.polarity_x == doctest::Approx(-(1 - 1 / light.contrast_x)).epsilon(0.1));
    CHECK(light.polarity_y == doctest::Approx(-(1 - 1 / light.contrast_y)).epsilon(0.1));
  }
}

TEST_CASE("match: the fit's sigmas are the spread of its estimates over independent point sets") {
  // The sandwich covariance takes the edges as independent samples (summing the pulls per edge);
  // line_plan() draws independent points, so its edges are independent too: over 40 plans of
  // the same grid the standard deviation of each estimate must match the mean sigma (the
  // 40-sample deviation itself is good to about 11%, so within 25%). Clutter inside the band
  // tells the fit nothing and must widen its sigmas. With five clutter points to each line point
  // the sigmas fall about 30% short (measured: x 0.24 against 0.42 mm, heading 0.72 of its
  // spread): the points that enter and leave the band as the fit moves are not in the linearized
  // covariance. That is one reason tilecred learns a model over them.
  MatchOptions o;
  const Pose2 truth{0.61, 1.93, deg2rad(7.2)};
  const Pose2 prior{truth.x + 0.02, truth.y - 0.03, truth.theta - deg2rad(0.5)};
  double corr_yt = 0, corr_xt = 0, emp_yt = 0, emp_xt = 0;
  auto spread = [&](int on_lines, double& sd_x, double& sd_y, double& sd_t, double& s_x, double& s_y, double& s_t) {
    double ex = 0, ey = 0, et = 0, ex2 = 0, ey2 = 0, et2 = 0, eyt = 0, ext = 0;
    s_x = s_y = s_t = 0;
    corr_yt = corr_xt = 0;
    const int n = 40;
    for (int k = 0; k < n; ++k) {
      const PlanEdges e = line_plan(truth, o.grid, 100 + k, 6000, on_lines, 0.003,
                                    [](bool, long, double, double coin) { return coin < 0.5 ? 0.008 : -0.008; });
      const MatchResult m = match_frame(e, prior, o);
      REQUIRE(m.ok);
      REQUIRE(std::isfinite(m.uncertainty.x));
      const double dx = m.pose.x - truth.x, dy = m.pose.y - truth.y, dt = angle_diff(m.pose.theta, truth.theta);
      ex += dx, ey += dy, et += dt, ex2 += dx * dx, ey2 += dy * dy, et2 += dt * dt, eyt += dy * dt, ext += dx * dt;
      s_x += m.uncertainty.x / n, s_y += m.uncertainty.y / n, s_t += m.uncertainty.theta / n;
      corr_yt += m.uncertainty.ytheta / n, corr_xt += m.uncertainty.xtheta / n;
    }
    auto sd = [n](double a, double a2) { return std::sqrt((a2 - a * a / n) / (n - 1)); };
    sd_x = sd(ex, ex2), sd_y = sd(ey, ey2), sd_t = sd(et, et2);
    emp_yt = (eyt - ey * et / n) / (n - 1) / (sd_y * sd_t);
    emp_xt = (ext - ex * et / n) / (n - 1) / (sd_x * sd_t);
  };
  double dx, dy, dt, sx, sy, st;
  spread(3000, dx, dy, dt, sx, sy, st);
  CHECK(sx / dx == doctest::Approx(1).epsilon(0.25).scale(0));
  CHECK(sy / dy == doctest::Approx(1).epsilon(0.25).scale(0));
  CHECK(st / dt == doctest::Approx(1).epsilon(0.25).scale(0));
  CHECK(sx < 0.0005);
  // The offsets at the robot's origin are extrapolated from lines ahead of it (heading 7 deg):
  // y moves with the heading, x barely. The fit's correlations match those of its errors to
  // within the 40-sample scatter (about 0.1 at these values).
  CHECK(corr_yt < -0.6);
  CHECK(corr_yt == doctest::Approx(emp_yt).epsilon(0.2).scale(0));
  CHECK(std::abs(corr_xt - emp_xt) < 0.3);
  double dx2, dy2, dt2, sx2, sy2, st2;
  spread(1000, dx2, dy2, dt2, sx2, sy2, st2);  // a third of the line points, twice the clutter
  CHECK(sx2 / dx2 == doctest::Approx(0.7).epsilon(0.25).scale(0));
  CHECK(sy2 / dy2 == doctest::Approx(0.7).epsilon(0.25).scale(0));
  CHECK(st2 / dt2 == doctest::Approx(0.7).epsilon(0.25).scale(0));
  CHECK(sx2 > 1.5 * sx);
  CHECK(st2 > 1.5 * st);
  const Json j = to_json(match_frame(line_plan(truth, o.grid, 7, 6000, 3000, 0.003,
                                               [](bool, long, double, double) { return 0.0; }),
                                     prior, o),
                         o);
  CHECK(j["refine"]["sigma_x"].get<double>() > 0);
  CHECK(j["refine"]["sigma_theta"].get<double>() > 0);
}

TEST_CASE("match: rectangular tiles and a grid origin") {
  MatchOptions o;
  o.grid.period_x = 0.40;
  o.grid.period_y = 0.25;
  o.grid.origin_x = 0.07;
  o.grid.origin_y = -0.03;
  const Pose2 truth{0.81, 0.33, deg2rad(12.0)};
  const MatchResult m = match_frame(grid_plan(truth, o.grid), {0.9, 0.3, deg2rad(13.5)}, o);
  check_pose(m, truth, 0.0005, deg2rad(0.01));
}

TEST_CASE("match: the wrap-around offset (r near 0 and near P) is found as one peak") {
  MatchOptions o;
  // Offsets r = (0 - t) mod P: t = 0.0005 -> r = P - 0.5 mm: the two grout edges straddle r = 0.
  const Pose2 truth{0.0005, -0.0003, deg2rad(0.3)};
  const MatchResult m = match_frame(grid_plan(truth, o.grid), {0.02, 0.01, deg2rad(0.5)}, o);
  check_pose(m, truth, 0.0005, deg2rad(0.01));
  const size_t j = std::max_element(m.conf_x.values.begin(), m.conf_x.values.end()) - m.conf_x.values.begin();
  CHECK((j <= 1 || j >= 98));
}

TEST_CASE("match: a strong distracter line plus two weak true lines still gives the true offset") {
  MatchOptions o;
  o.refine = false;  // the property under test is the mod-space normalization itself
  const double P = o.grid.period_x;
  PlanEdges e;
  const Pose2 truth{-0.10, 0.0, 0.0};  // x lines at robot x = 0.10 + i P
  auto add_line_x = [&](double x, int copies) {
    for (int k = 0; k < copies; ++k)
      for (double y = -1.2; y <= 1.2; y += e.plan.cell) e.points.push_back({static_cast<float>(x), static_cast<float>(y), 1.0f});
  };
  auto add_line_y = [&](double y) {
    for (double x = 0.6; x <= 3.3; x += e.plan.cell) e.points.push_back({static_cast<float>(x), static_cast<float>(y), 1.0f});
  };
  add_line_x(0.10 + 2 * P, 1);             // weak true line
  add_line_x(0.10 + 4 * P, 1);             // weak true line
  add_line_x(0.10 + 6.5 * P, 3);           // strong distracter at half a tile off
  add_line_y(0.05);
  add_line_y(0.05 + P);
  const MatchResult m = match_frame(e, {-0.08, 0.01, 0.0}, o);
  REQUIRE(m.ok);
  CHECK(std::abs(m.pose.x - truth.x) < 0.003);
  o.alpha = 0.0;  // plain sums: the distracter wins
  const MatchResult plain = match_frame(e, {-0.08, 0.01, 0.0}, o);
  CHECK(std::abs(std::abs(plain.pose.x - truth.x) - 0.5 * P) < 0.003);
}

TEST_CASE("match: aliasing picks the copy nearest the prior") {
  MatchOptions o;
  const double P = o.grid.period_x;
  const Pose2 truth{0.5, 0.25, deg2rad(3.0)};
  const PlanEdges e = grid_plan(truth, o.grid);
  for (double d : {-0.49, -0.3, 0.3, 0.49}) {
    CAPTURE(d);
    const MatchResult m = match_frame(e, {truth.x + d * P, truth.y - d * P, truth.theta}, o);
    check_pose(m, truth, 0.0005, deg2rad(0.01));
  }
  // Just beyond half a tile the nearest copy is the next tile: one period off, and flagged.
  const MatchResult m = match_frame(e, {truth.x + 0.51 * P, truth.y, truth.theta}, o);
  REQUIRE(m.ok);
  CHECK(m.pose.x == doctest::Approx(truth.x + P).epsilon(1e-3));
  CHECK(std::find(m.flags.begin(), m.flags.end(), "x_alias_near_half_tile") != m.flags.end());
}

TEST_CASE("match: empty edge maps and headings outside the window give a documented no-result") {
  MatchOptions o;
  PlanEdges empty;
  const MatchResult m = match_frame(empty, {1, 2, 0.1}, o);
  CHECK_FALSE(m.ok);
  CHECK(m.reason == "no edge points");
  const Json j = to_json(m, o);
  CHECK(j["ok"] == false);
  CHECK(j["reason"] == "no edge points");
  CHECK_FALSE(j.contains("pose"));
  CHECK(j["prior"]["x"] == 1.0);

  const Pose2 truth{0.3, 0.1, deg2rad(10.0)};
  const MatchResult off = match_frame(grid_plan(truth, o.grid), {0.3, 0.1, deg2rad(15.0)}, o);
  CHECK_FALSE(off.ok);
  CHECK(off.reason.find("edge of the window") != std::string::npos);
  CHECK_THROWS_AS([&] { MatchOptions b; b.alpha = 2; validate(b); }(), UsageError);
  CHECK_THROWS_AS([&] { MatchOptions b; b.refine_passes = 0; validate(b); }(), UsageError);
  CHECK_THROWS_AS([&] { MatchOptions b; b.refine_passes = 11; validate(b); }(), UsageError);
}

TEST_CASE("match: the JSON object follows the record schema") {
  MatchOptions o;
  o.timing = false;
  const Pose2 truth{0.3, 0.1, deg2rad(10.0)};
  const MatchResult m = match_frame(grid_plan(truth, o.grid), {0.31, 0.1, deg2rad(10.5)}, o);
  const Json j = to_json(m, o);
  CHECK(j["ok"] == true);
  CHECK(j["pose"]["theta"].get<double>() == doctest::Approx(truth.theta).epsilon(1e-4));
  CHECK(j["grid"]["offset_x"].get<double>() >= 0);
  CHECK(j["grid"]["offset_x"].get<double>() < o.grid.period_x);
  const ConfidenceFunction cx = ConfidenceFunction::from_json(j, "conf.x", Where{});
  CHECK(cx.period == doctest::Approx(o.grid.period_x));
  const ConfidenceFunction ct = ConfidenceFunction::from_json(j, "conf.theta", Where{});
  CHECK(ct.start == doctest::Approx(deg2rad(8.5)));
  CHECK(ct.period == 0);
  CHECK_FALSE(j.contains("time_ms"));
  // Deterministic: the same input gives the same JSON.
  CHECK(to_json(match_frame(grid_plan(truth, o.grid), {0.31, 0.1, deg2rad(10.5)}, o), o).dump() == j.dump());
}

TEST_CASE("match: the heading does not depend on where the prior falls inside the window") {
  // The heading bins lie on a lattice of whole steps, not at the prior: priors a fraction of a
  // bin apart, and whole bins apart within the window, give the same coarse heading and so the
  // same fit.
  MatchOptions o;
  const Pose2 truth{1.7, 0.4, deg2rad(12.34)};
  const PlanEdges e = textured_plan(truth, o.grid);
  double lo = 1e9, hi = -1e9, coarse_lo = 1e9, coarse_hi = -1e9;
  for (const double off : {1.47, -1.33, 0.81, -0.56, 0.03, 0.57}) {
    const MatchResult m = match_frame(e, {truth.x + 0.05, truth.y - 0.04, truth.theta + deg2rad(off)}, o);
    REQUIRE(m.ok);
    lo = std::min(lo, m.pose.theta), hi = std::max(hi, m.pose.theta);
    coarse_lo = std::min(coarse_lo, m.theta_coarse), coarse_hi = std::max(coarse_hi, m.theta_coarse);
  }
  MESSAGE("heading spread over six priors: ", rad2deg(hi - lo), " deg, coarse ", rad2deg(coarse_hi - coarse_lo), " deg");
  CHECK(rad2deg(coarse_hi - coarse_lo) < 0.01);  // 0.048 deg with the bins laid from the prior
  CHECK(rad2deg(hi - lo) < 0.001);
}
