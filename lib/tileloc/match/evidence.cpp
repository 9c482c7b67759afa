#include "tileloc/match/evidence.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace tileloc {

double LineEvidence::contrast_theta() const {
  return std::isnan(contrast_x) || std::isnan(contrast_y) ? std::numeric_limits<double>::quiet_NaN()
                                                          : std::min(contrast_x, contrast_y);
}

std::array<double, 3> LineEvidence::axis_depths() const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto usable = [nan](double d) { return d > 0 && std::isfinite(d) ? d : nan; };
  const double x = usable(depth_x), y = usable(depth_y);
  // the deeper family; one that was not measured leaves the other's
  const double theta = std::isnan(x) ? y : std::isnan(y) ? x : std::max(x, y);
  return {x, y, theta};
}

void FitUncertainty::drop_degenerate_correlations() {
  for (double r : {xy, xtheta, ytheta})
    if (!(std::abs(r) < 1)) {
      xy = xtheta = ytheta = std::numeric_limits<double>::quiet_NaN();
      return;
    }
}

std::array<double, 2> LineEvidence::depth_balance() const {
  const std::array<double, 3> d = axis_depths();  // NaN where a depth is not usable
  return {d[0] / d[1], d[1] / d[0]};
}

std::string to_string(GroutPolarity g) {
  switch (g) {
    case GroutPolarity::dark: return "dark";
    case GroutPolarity::light: return "light";
    default: return "auto";
  }
}

GroutPolarity parse_grout_polarity(const std::string& s) {
  if (s == "auto") return GroutPolarity::automatic;
  if (s == "dark") return GroutPolarity::dark;
  if (s == "light") return GroutPolarity::light;
  throw std::invalid_argument("grout must be auto, dark or light, got '" + s + "'");
}

double grout_sign(double polarity_x, double polarity_y, GroutPolarity grout) {
  if (grout == GroutPolarity::dark) return 1;
  if (grout == GroutPolarity::light) return -1;
  return polarity_x + polarity_y < 0 ? -1 : 1;
}

std::array<double, 3> oriented_polarity(const LineEvidence& e, GroutPolarity grout) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(e.polarity_x) || !std::isfinite(e.polarity_y)) return {nan, nan, nan};
  const double sign = grout_sign(e.polarity_x, e.polarity_y, grout);
  const double x = sign * e.polarity_x, y = sign * e.polarity_y;
  return {x, y, std::max(x, y)};
}

}  // namespace tileloc
