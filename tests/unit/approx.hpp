#pragma once
// doctest::Approx compares |a - b| < epsilon * (scale + max(|a|, |b|)) with scale 1 by default,
// so a variance of 1e-5 "equals" 0 or 1e-4. rel() drops the scale: a relative comparison for
// small quantities (variances, covariances, thresholds in m^2).
#include <doctest/doctest.h>

namespace tileloc_test {
inline doctest::Approx rel(double x, double eps = 1e-9) { return doctest::Approx(x).scale(0).epsilon(eps); }
}  // namespace tileloc_test
