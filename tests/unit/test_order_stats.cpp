#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "tileloc/core/order_stats.hpp"

using namespace tileloc;

TEST_CASE("order_stats: the median averages the two middle values, the upper median takes the higher") {
  CHECK(std::isnan(median({})));
  CHECK(median({4.0}) == 4.0);
  CHECK(median({9.0, 1.0, 5.0}) == 5.0);
  CHECK(median({9.0, 1.0, 5.0, 2.0}) == 3.5);  // (2 + 5) / 2
  CHECK(median({-1.0, -1.0, 7.0, 7.0, 3.0, 3.0}) == 3.0);
  std::vector<double> v{9.0, 1.0, 5.0, 2.0};
  CHECK(upper_median(v) == 5.0);
  std::vector<double> w{3.0, 8.0, 1.0};
  CHECK(upper_median(w) == 3.0);
  // the median does not touch its argument's copy; the upper median reorders in place
  const std::vector<double> keep{3.0, 1.0, 2.0};
  CHECK(median(keep) == 2.0);
  CHECK(keep == std::vector<double>{3.0, 1.0, 2.0});
}
