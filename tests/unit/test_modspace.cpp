#include <doctest/doctest.h>

#include <cmath>

#include "tileloc/match/modspace.hpp"

using namespace tileloc;

namespace {
// A Hough window with given votes in one angle row.
HoughWindow window_with(long rho_first, const std::vector<uint32_t>& row, double step) {
  HoughWindow h;
  h.spec = HoughSpec{0, 0.001, 1, step};
  h.rho_first = rho_first;
  h.nrho = static_cast<int>(row.size());
  h.votes = row;
  return h;
}
}  // namespace

TEST_CASE("modspace: band normalization lets two weak aligned lines beat one strong distracter") {
  const int nr = 10;
  const double P = 1.0;
  // Bands: absolute bins [-10,0), [0,10), [10,20). True lines at r = 3 (weak, 10 votes) in two
  // bands, distracter at r = 7 (40 votes) in the third.
  std::vector<uint32_t> row(30, 0);
  row[0 + 3] = 10;
  row[10 + 3] = 10;
  row[20 + 7] = 40;
  HoughWindow h = window_with(-10, row, P / nr);
  ModSpace ms = fold_modspace(h, P, nr, 0.5);
  CHECK(ms.at(0, 3) == doctest::Approx(2 * (0.5 / 10 + 0.5 / 40) * 10));  // 1.25
  CHECK(ms.at(0, 7) == doctest::Approx(1.0));
  // Without normalization (alpha = 0: plain sum scaled by 1/G) the distracter wins.
  ModSpace plain = fold_modspace(h, P, nr, 0.0);
  CHECK(plain.at(0, 7) > plain.at(0, 3));
  CHECK(heading_confidence(ms)[0] == doctest::Approx(1.25));
}

TEST_CASE("modspace: rho_first not aligned to a band and negative bins fold with floor-mod") {
  std::vector<uint32_t> row(7, 0);
  row[0] = 5;  // absolute bin -13 -> r = 7 (mod 10)
  HoughWindow h = window_with(-13, row, 0.1);
  ModSpace ms = fold_modspace(h, 1.0, 10, 0.5);
  CHECK(ms.at(0, 7) == doctest::Approx(1.0));
  CHECK_THROWS(fold_modspace(h, 1.05, 10, 0.5));
}

TEST_CASE("modspace: the wrap-around peak (r near 0 and near P) is one peak") {
  std::vector<double> f(100, 0.0);
  f[99] = 1.0;  // the two edges of a line at r = 0, one on each side of the wrap
  f[0] = 1.0;
  std::vector<double> s = smooth_cyclic(f, 3.0);
  const size_t i = argmax(s);
  CHECK((i == 0 || i == 99));
  const double p = parabolic_peak(s, i, true);
  // Peak at the boundary between bins 99 and 0: -0.5 cyclically = 99.5.
  CHECK(p == doctest::Approx(99.5).epsilon(1e-9));
  // The smoothed function has a single local maximum region: values decrease away from the wrap.
  CHECK(s[1] < s[0]);
  CHECK(s[98] < s[99]);
  CHECK(s[50] == doctest::Approx(0.0));
  // Non-cyclic parabolic peak keeps an edge maximum at the edge.
  CHECK(parabolic_peak(f, 0, false) == doctest::Approx(0.0));
}

TEST_CASE("modspace: smoothing merges the two Sobel edges of a grout line into one central peak") {
  std::vector<double> f(100, 0.0);
  f[40] = 1.0;
  f[42] = 1.0;
  std::vector<double> s = smooth_cyclic(f, 3.0);
  CHECK(argmax(s) == 41);
  CHECK(parabolic_peak(s, 41, true) == doctest::Approx(41.0));
  CHECK(bins_per_period(0.3048, 0.003048) == 100);
  CHECK(bins_per_period(0.30, 0.003048) == 98);
}
