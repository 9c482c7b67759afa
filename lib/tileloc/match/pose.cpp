#include "tileloc/match/pose.hpp"

#include <cmath>

#include "tileloc/core/errors.hpp"

namespace tileloc {

double grid_offset(double t, double period, double origin) { return pos_mod(origin - t, period); }

double resolve_alias(double offset, double period, double origin, double prior) {
  const double base = origin - offset;
  const double k = std::round((prior - base) / period);
  return base + k * period;
}

}  // namespace tileloc
