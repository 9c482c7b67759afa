#include <doctest/doctest.h>

#include <cmath>

#include "tileloc/core/tile_lengths.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/match/match.hpp"

using namespace tileloc;

namespace {

// The plan view of an exact grid of step edges (a chessboard's: one edge per line) seen from
// `truth`: every cell whose centre lies within half a cell of a line.
PlanEdges step_grid_plan(const Pose2& truth, const TileGrid& g, const PlanGeometry& plan) {
  PlanEdges e;
  e.plan = plan;
  for (int r = 0; r < plan.rows(); ++r)
    for (int c = 0; c < plan.cols(); ++c) {
      const Vec2 w = truth.apply({plan.col_x(c), plan.row_y(r)});
      const double dx = std::abs(cyclic_diff(w.x, g.origin_x, g.period_x));
      const double dy = std::abs(cyclic_diff(w.y, g.origin_y, g.period_y));
      if (dx < 0.5 * plan.cell || dy < 0.5 * plan.cell)
        e.points.push_back({static_cast<float>(plan.col_x(c)), static_cast<float>(plan.row_y(r)), 1.0f});
    }
  return e;
}

}  // namespace

TEST_CASE("tile lengths: the 12 in tile keeps the reference values exactly, other tiles scale them") {
  const MatchOptions ref = resolve_tile_lengths(MatchOptions{});
  CHECK(ref.smooth == 0.018);
  CHECK(ref.inlier_band == 0.025);
  CHECK(ref.pair_band == 0.015);
  CHECK(ref.photo.window == 0.015);
  CHECK(ref.photo.bin == 0.0005);
  CHECK(ref.photo.slice == 0.15);
  CHECK(ref.photo.grout_width == 0.003);

  MatchOptions board;
  board.grid.period_x = board.grid.period_y = 0.034;
  const MatchOptions b = resolve_tile_lengths(board);
  CHECK(b.smooth == doctest::Approx(0.018 * 0.034 / 0.3048));
  CHECK(b.inlier_band == doctest::Approx(0.025 * 0.034 / 0.3048));
  CHECK(b.photo.slice == doctest::Approx(0.15 * 0.034 / 0.3048));
  CHECK_NOTHROW(validate(board));

  // rectangular: the shorter side
  MatchOptions rect;
  rect.grid.period_x = 0.6;
  rect.grid.period_y = 0.3;
  CHECK(resolve_tile_lengths(rect).inlier_band == doctest::Approx(0.025 * 0.3 / 0.3048));
  // larger tiles keep the 12 in values
  MatchOptions large;
  large.grid.period_x = large.grid.period_y = 0.5;
  CHECK(resolve_tile_lengths(large).smooth == 0.018);
  CHECK(resolve_tile_lengths(large).photo.slice == 0.15);

  // explicit values (0 included) are kept
  board.smooth = 0;
  board.inlier_band = 0.004;
  board.photo.window = 0.002;
  const MatchOptions e = resolve_tile_lengths(board);
  CHECK(e.smooth == 0);
  CHECK(e.inlier_band == 0.004);
  CHECK(e.photo.window == 0.002);
  CHECK(e.photo.bin == doctest::Approx(0.0005 * 0.034 / 0.3048));
}

TEST_CASE("tile lengths: a 34 mm chessboard's step edges match with the defaults, priors 0.4 square and 1.5 deg off") {
  MatchOptions o;
  o.grid.period_x = o.grid.period_y = 0.034;
  PlanGeometry plan;
  plan.x_min = 0.05, plan.x_max = 0.40, plan.y_min = -0.13, plan.y_max = 0.13, plan.cell = 0.034 / 50;
  const Pose2 truth{0.0123, -0.0071, deg2rad(0.3)};
  const PlanEdges e = step_grid_plan(truth, o.grid, plan);
  for (const Pose2 off : {Pose2{0.4, 0, 1.5}, Pose2{-0.3, 0.28, -1.5}, Pose2{0, -0.4, 0.7}}) {
    CAPTURE(off.x);
    CAPTURE(off.theta);
    const Pose2 prior{truth.x + off.x * 0.034, truth.y + off.y * 0.034, truth.theta + deg2rad(off.theta)};
    const MatchResult m = match_frame(e, prior, o);
    REQUIRE(m.ok);
    CHECK(std::abs(m.pose.x - truth.x) < 0.034 / 20);
    CHECK(std::abs(m.pose.y - truth.y) < 0.034 / 20);
    CHECK(std::abs(angle_diff(m.pose.theta, truth.theta)) < deg2rad(0.1));
  }
}

TEST_CASE("tile lengths: the credibility's rival separation follows the function's period") {
  // A 34 mm period in 0.68 mm bins: the peak at bin 10, a second peak 8 bins (5.4 mm) away,
  // beyond the scaled separation (3.3 mm), within the 12 in one (30 mm).
  ConfidenceFunction f;
  f.period = 0.034;
  f.step = 0.034 / 50;
  f.start = 0.5 * f.step;
  f.values.assign(50, 0.0);
  f.values[10] = 10;
  f.values[18] = 6;
  const AxisCredibility a = assess_axis(f, 10, 5.0, AxisCredibilityParams{});
  CHECK(a.rival == doctest::Approx(0.6));
  CHECK(credibility_rival(f, 10, kRivalSeparation) == 0.0);
}
