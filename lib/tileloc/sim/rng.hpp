#pragma once
// tilesim's small portable generator (the same numbers on every platform).
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "tileloc/core/geometry.hpp"
#include "tileloc/sim/scene.hpp"

namespace tileloc {

struct SimRng {
  std::uint64_t s;
  explicit SimRng(std::uint64_t seed) : s(sim_hash(seed)) {}
  std::uint64_t next() { return sim_hash(s += 0x632BE59BD9B4E019ULL); }
  double uni() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uni(double a, double b) { return a + (b - a) * uni(); }
  double normal() {
    const double u1 = std::max(uni(), 1e-300), u2 = uni();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
  bool chance(double p) { return uni() < p; }
  double sign() { return chance(0.5) ? 1.0 : -1.0; }
};

}  // namespace tileloc
