#include <doctest/doctest.h>

#include <cmath>

#include "tileloc/core/errors.hpp"
#include "tileloc/match/pose.hpp"
#include "tileloc/track/tracker.hpp"

using namespace tileloc;

TEST_CASE("pose: offsets and aliases") {
  const double P = 0.3048;
  CHECK(grid_offset(0.1, P, 0.0) == doctest::Approx(P - 0.1));
  CHECK(grid_offset(-0.1, P, 0.0) == doctest::Approx(0.1));
  CHECK(resolve_alias(grid_offset(1.0, P, 0.05), P, 0.05, 1.0 + 0.49 * P) == doctest::Approx(1.0));
  CHECK(resolve_alias(grid_offset(1.0, P, 0.05), P, 0.05, 1.0 - 0.49 * P) == doctest::Approx(1.0));
  CHECK(resolve_alias(grid_offset(1.0, P, 0.05), P, 0.05, 1.0 + 0.51 * P) == doctest::Approx(1.0 + P));
}

TEST_CASE("pose: tracking composes the odometry increment onto the last trusted pose") {
  OdometryTrack odom;
  // Odometry frame: robot drives along odom x at 1 m/s, turning 0.1 rad/s.
  for (int i = 0; i <= 100; ++i) {
    const double t = 0.1 * i;
    odom.push({t, Pose2{t, 0.0, 0.1 * t}});
  }
  const Pose2 start{2.0, 1.0, kPi / 2};  // world pose at t = 1
  PoseTracker tr(odom, start, 1.0);
  Pose2 p = tr.prior_at(1.0);
  CHECK(p.x == doctest::Approx(2.0));
  CHECK(p.theta == doctest::Approx(kPi / 2));
  // At t = 2.05: odometry increment from (1,0,0.1) to (2.05,0,0.205): 1.05 m along odom x, which
  // the start heading (odom heading 0.1 at t=1 maps to world pi/2) turns into world direction pi/2 - 0.1.
  p = tr.prior_at(2.05);
  CHECK(p.x == doctest::Approx(2.0 + 1.05 * std::cos(kPi / 2 - 0.1)).epsilon(1e-9));
  CHECK(p.y == doctest::Approx(1.0 + 1.05 * std::sin(kPi / 2 - 0.1)).epsilon(1e-9));
  CHECK(p.theta == doctest::Approx(kPi / 2 + 0.105));
  // Untrusted measurements do not move the anchor, trusted ones do.
  tr.update(2.05, Pose2{9, 9, 0}, false);
  CHECK(tr.prior_at(2.05).x == doctest::Approx(p.x));
  tr.update(2.05, Pose2{3.0, 3.0, 0.0}, true);
  const Pose2 q = tr.prior_at(3.05);
  // Increment: 1 m along odom x seen from odom heading 0.205, onto world heading 0.
  CHECK(q.x == doctest::Approx(3.0 + std::cos(0.205)).epsilon(1e-9));
  CHECK(q.y == doctest::Approx(3.0 - std::sin(0.205)).epsilon(1e-9));
  CHECK(q.theta == doctest::Approx(0.1));
  CHECK(tr.anchors() == 1);
  CHECK_THROWS_AS(tr.prior_at(20.0), InputError);
}
