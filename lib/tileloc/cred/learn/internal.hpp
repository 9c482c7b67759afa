#pragma once
// What the files of tilecred learn (cred/learn/*.cpp) share and nothing else uses.
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "tileloc/cred/learn.hpp"

namespace tileloc::learn_detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline Json num_or_null(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
// The labelling tolerances, as both the report and the parameter file's "learned" record them.
Json labels_json(const LabelOptions& l);

inline AxisCredibilityParams& axis_params(CredibilityParams& p, int a) { return a == kAxisX ? p.x : a == kAxisY ? p.y : p.theta; }
inline const AxisCredibilityParams& axis_params(const CredibilityParams& p, int a) {
  return a == kAxisX ? p.x : a == kAxisY ? p.y : p.theta;
}
inline AxisCredibility& axis_result(CredibilityResult& r, int a) { return a == kAxisX ? r.x : a == kAxisY ? r.y : r.theta; }
inline const AxisCredibility& axis_result(const CredibilityResult& r, int a) {
  return a == kAxisX ? r.x : a == kAxisY ? r.y : r.theta;
}

inline std::string fmt(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

struct VarianceModel {
  double scale = 0, sigma_exponent = 2, contrast_exponent = 0, photometric_factor = 1;
  double sigma_rms = 0;  // of the measurements it was fitted to (the report's sigma_rms)
  std::string note;  // why an exponent was kept, if one was
};

// The variance model var = scale * sigma^p * contrast^q (times f where sigma is the photometric
// refinement's), fitted to the errors e of the good trusted measurements by maximum likelihood
// (e ~ N(0, var)): log var is linear in (1, log sigma, log contrast, photometric), the Gaussian
// log-likelihood is concave in those coefficients, and Newton's method (step H^-1 g with
// H = S (e^2 / var) x x^T, g = S x (e^2 / var - 1), the logs taken about their means) converges
// in a few steps. With fit_exponents off, or when sigma (the contrast) does not vary over the
// measurements, its exponent is held at 2 (0); with both held the scale is sum e^2 / sum sigma^2
// (over the edge fits' measurements when there are both kinds, the factor the same ratio's over
// the photometric ones). The factor is fitted only when both kinds are present. A fit that does
// not converge or leaves +-kMaxVarianceExponent holds both exponents. Why exponents, why a
// photometric factor, and why Newton rather than Fisher scoring: doc/design.md.
VarianceModel fit_variance_model(const std::vector<double>& e, const std::vector<double>& sigma,
                                 const std::vector<double>& contrast, const std::vector<char>& photometric,
                                 bool fit_exponents);

}  // namespace tileloc::learn_detail
