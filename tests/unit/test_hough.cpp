#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "tileloc/match/hough.hpp"

using namespace tileloc;

namespace {
PlanEdges line_points(double phi, double rho, int n, double len) {
  PlanEdges e;
  const double c = std::cos(phi), s = std::sin(phi);
  for (int i = 0; i < n; ++i) {
    const double t = -0.5 * len + len * i / (n - 1);
    const double x = rho * c - t * s + 2.0, y = rho * s + t * c;  // shifted into the plan
    e.points.push_back({static_cast<float>(x), static_cast<float>(y), 1.0f});
  }
  return e;
}
}  // namespace

TEST_CASE("hough: every point votes once per angle bin, same peak as the double reference") {
  // A line x cos(phi) + y sin(phi) = rho (after the +2 m shift along x the rho changes).
  const double phi = 0.01;
  PlanEdges e = line_points(phi, 0.0, 400, 2.0);
  const double rho = 2.0 * std::cos(phi);
  HoughSpec spec{phi - 20 * 0.001745, 0.001745, 41, 0.003048};
  HoughPoints q = quantize_points(e, false);
  REQUIRE(q.size() == e.points.size());
  HoughWindow h = hough_window(q, spec);
  HoughWindow ref = hough_window_reference(e, spec, false);
  for (int k = 0; k < spec.nphi; ++k) {
    const uint64_t total = std::accumulate(h.row(k), h.row(k) + h.nrho, uint64_t{0});
    CHECK(total == e.points.size());
  }
  // Peak at the middle angle bin and at the line's rho bin.
  size_t best = std::max_element(h.votes.begin(), h.votes.end()) - h.votes.begin();
  const int kb = static_cast<int>(best / h.nrho), jb = static_cast<int>(best % h.nrho);
  CHECK(kb == 20);
  CHECK(h.rho_first + jb == static_cast<long>(std::floor(rho / spec.rho_step)));
  CHECK(h.at(20, jb) >= 0.95 * e.points.size());
  // Fixed point agrees with the double reference except for points within a hair of a bin edge.
  long diff = 0;
  for (int k = 0; k < spec.nphi; ++k)
    for (int j = 0; j < h.nrho; ++j) {
      const long a = static_cast<long>(h.rho_first) + j - ref.rho_first;
      if (a >= 0 && a < ref.nrho) diff += std::labs(static_cast<long>(h.at(k, j)) - static_cast<long>(ref.at(k, static_cast<int>(a))));
    }
  CHECK(diff <= static_cast<long>(0.02 * spec.nphi * e.points.size()));
}

TEST_CASE("hough: negative rho, negative angle steps and weights") {
  PlanEdges e = line_points(kPi, 0.0, 200, 1.0);  // x = 2 m line seen with normal angle pi: rho = -2
  e.points[0].w = 0.5f;
  HoughSpec spec{kPi + 0.1, -0.01, 21, 0.003};
  HoughWindow h = hough_window(quantize_points(e, true), spec);
  size_t best = std::max_element(h.votes.begin(), h.votes.end()) - h.votes.begin();
  CHECK(static_cast<int>(best / h.nrho) == 10);
  CHECK(h.rho_first + static_cast<long>(best % h.nrho) == static_cast<long>(std::floor(-2.0 / 0.003)));
  // Weighted: 199 points of weight 255 and one of 128 (0.5 scaled).
  const uint64_t total = std::accumulate(h.row(10), h.row(10) + h.nrho, uint64_t{0});
  CHECK(total == 199u * 255u + 128u);
}

TEST_CASE("hough: empty input gives an empty window, not a crash") {
  PlanEdges e;
  HoughWindow h = hough_window(quantize_points(e, false), HoughSpec{0, 0.001, 5, 0.003});
  CHECK(h.votes.size() == static_cast<size_t>(5 * h.nrho));
  CHECK(std::all_of(h.votes.begin(), h.votes.end(), [](uint32_t v) { return v == 0; }));
}

TEST_CASE("hough: quantizing into a reused HoughPoints gives each point set's own points and box") {
  const PlanEdges a = line_points(0.01, 0.0, 400, 2.0), b = line_points(0.5, 0.3, 50, 0.5);
  HoughPoints reused;
  for (const PlanEdges* e : {&a, &b, &a}) {
    for (const bool weighted : {false, true}) {
      quantize_points(*e, weighted, reused);
      const HoughPoints fresh = quantize_points(*e, weighted);
      CHECK(reused.xy == fresh.xy);
      CHECK(reused.w == fresh.w);
      CHECK(reused.q == fresh.q);
      CHECK(reused.unit_weights == fresh.unit_weights);
      CHECK(reused.xq_min == fresh.xq_min);
      CHECK(reused.xq_max == fresh.xq_max);
      CHECK(reused.yq_min == fresh.yq_min);
      CHECK(reused.yq_max == fresh.yq_max);
      // and the box is the points' own
      int16_t lo = INT16_MAX, hi = INT16_MIN;
      for (size_t i = 0; i < fresh.size(); ++i) lo = std::min(lo, fresh.xy[2 * i]), hi = std::max(hi, fresh.xy[2 * i]);
      CHECK(fresh.xq_min == lo);
      CHECK(fresh.xq_max == hi);
    }
  }
  HoughPoints sub;
  subsample(reused, 3, sub);
  CHECK(sub.size() == (reused.size() + 2) / 3);
  subsample(reused, 1, sub);
  CHECK(sub.xy == reused.xy);
}
