#include <cmath>

#include <doctest/doctest.h>

#include "tileloc/match/evidence.hpp"

using namespace tileloc;

TEST_CASE("evidence: a perfectly correlated fit keeps no correlations") {
  FitUncertainty u;
  u.x = 0.001, u.y = 0.002, u.theta = 0.0005;
  u.xy = 0.2, u.xtheta = -0.9, u.ytheta = 0.5;
  u.drop_degenerate_correlations();
  CHECK(u.xy == 0.2);
  CHECK(u.xtheta == -0.9);
  CHECK(u.ytheta == 0.5);
  // one family with a single line: its offset and the heading are one unknown, and rounding
  // leaves the correlation just above 1 (the value a checkerboard frame gave)
  u.ytheta = 1.0000000000000002;
  u.drop_degenerate_correlations();
  CHECK(std::isnan(u.xy));
  CHECK(std::isnan(u.xtheta));
  CHECK(std::isnan(u.ytheta));
  CHECK(u.x == 0.001);  // the standard errors stay
  FitUncertainty v;
  v.xy = 0.1, v.xtheta = -1.0, v.ytheta = 0.1;
  v.drop_degenerate_correlations();
  CHECK(std::isnan(v.xy));
}
