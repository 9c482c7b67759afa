#include <doctest/doctest.h>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/core/units.hpp"

using namespace tileloc;

TEST_CASE("units: lengths, angles and durations with suffixes") {
  CHECK(parse_length("12in") == doctest::Approx(0.3048));
  CHECK(parse_length("0.3048m") == doctest::Approx(0.3048));
  CHECK(parse_length("30cm") == doctest::Approx(0.30));
  CHECK(parse_length("1ft") == doctest::Approx(0.3048));
  CHECK(parse_length("5mm") == doctest::Approx(0.005));
  CHECK(parse_length("2") == doctest::Approx(2.0));
  CHECK(parse_length("2", "in") == doctest::Approx(0.0508));
  CHECK(parse_angle("2deg") == doctest::Approx(deg2rad(2)));
  CHECK(parse_angle("0.03rad") == doctest::Approx(0.03));
  CHECK(parse_angle("90", "deg") == doctest::Approx(kPi / 2));
  CHECK(parse_duration("100ms") == doctest::Approx(0.1));
  CHECK_THROWS_AS(parse_length("12parsecs"), UsageError);
  CHECK_THROWS_AS(parse_length("abc"), UsageError);
  CHECK_THROWS_AS(parse_length("nan"), UsageError);
  CHECK_THROWS_AS(parse_angle("inf"), UsageError);
  const Pose2 p = parse_pose("1m,12in,90deg");
  CHECK(p.x == doctest::Approx(1));
  CHECK(p.y == doctest::Approx(0.3048));
  CHECK(p.theta == doctest::Approx(kPi / 2));
  CHECK_THROWS_AS(parse_pose("1,2"), UsageError);
}

TEST_CASE("geometry: angle wrapping and cyclic differences") {
  CHECK(wrap_angle(3 * kPi) == doctest::Approx(-kPi));
  CHECK(wrap_angle(-kPi / 2) == doctest::Approx(-kPi / 2));
  CHECK(angle_diff(deg2rad(179), deg2rad(-179)) == doctest::Approx(deg2rad(-2)));
  CHECK(pos_mod(-0.1, 0.3) == doctest::Approx(0.2));
  CHECK(cyclic_diff(0.29, 0.01, 0.3) == doctest::Approx(-0.02));
}

TEST_CASE("geometry: pose composition, inverse and increments") {
  const Pose2 a{1, 2, deg2rad(30)}, b{0.5, -0.2, deg2rad(100)};
  const Pose2 ab = a.compose(b);
  const Pose2 back = a.between(ab);
  CHECK(back.x == doctest::Approx(b.x));
  CHECK(back.y == doctest::Approx(b.y));
  CHECK(back.theta == doctest::Approx(b.theta));
  const Pose2 id = a.compose(a.inverse());
  CHECK(std::abs(id.x) < 1e-12);
  CHECK(std::abs(id.theta) < 1e-12);
  const Vec2 p = Pose2{0, 0, kPi / 2}.apply({1, 0});
  CHECK(std::abs(p.x) < 1e-12);
  CHECK(p.y == doctest::Approx(1));
}

TEST_CASE("geometry: plan view defaults are the thesis's 1000 x 900 cells") {
  PlanGeometry g;
  CHECK(g.cols() == 1000);
  CHECK(g.rows() == 900);
  CHECK(g.x_col(g.col_x(17)) == doctest::Approx(17));
  CHECK(g.y_row(g.row_y(33)) == doctest::Approx(33));
}
