#pragma once
// tilesim's shading helpers shared by the renderer and the floor families' patterns: hashing to
// uniform numbers, value noise, and analytic box-filter coverage of thin bands.
#include <algorithm>
#include <cstdint>

#include "tileloc/sim/scene.hpp"

namespace tileloc::sim_shading {

// floor() without a libm call (the baseline x86-64 target has no SSE4.1 round instruction).
inline double ffloor(double x) {
  const double t = static_cast<double>(static_cast<long long>(x));
  return t > x ? t - 1.0 : t;
}
inline float u01(std::uint64_t h) { return static_cast<float>(h >> 40) * (1.0f / 16777216.0f); }
inline std::uint64_t key2(std::int64_t i, std::int64_t j, std::uint64_t seed) {
  return sim_hash(static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL ^
                  static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4FULL ^ seed);
}
inline float clamp01(float x) { return x < 0 ? 0 : (x > 1 ? 1 : x); }
// Overlap of the footprint [d - h, d + h] with the band [-hw, hw], as a fraction of 2h.
inline float box_cov(float d, float hw, float h) {
  const float lo = std::max(d - h, -hw), hi = std::min(d + h, hw);
  return hi > lo ? (hi - lo) / (2 * h) : 0.0f;
}
// Overlap of [d - h, d + h] with [a, b] as a fraction of 2h.
inline float interval_cov(float d, float a, float b, float h) {
  const float lo = std::max(d - h, a), hi = std::min(d + h, b);
  return hi > lo ? (hi - lo) / (2 * h) : 0.0f;
}
// Smooth value noise in lattice units, in [-1, 1].
inline float value_noise(double x, double y, std::uint64_t seed) {
  const double fx = ffloor(x), fy = ffloor(y);
  const auto i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy);
  float tx = static_cast<float>(x - fx), ty = static_cast<float>(y - fy);
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const float a = u01(key2(i, j, seed)), b = u01(key2(i + 1, j, seed));
  const float c = u01(key2(i, j + 1, seed)), d = u01(key2(i + 1, j + 1, seed));
  const float v = (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
  return 2 * v - 1;
}

// The floor families' per-pixel pattern (marble veins, plank grain, worn patches, mirror images
// of the ceiling lights): an additive reflectance and a factor on the grout's coverage.
struct FloorPixel {
  float add = 0;
  float grout_gain = 1;
};
// Camera position in the world for the mirror images (they move with the camera).
struct FloorView {
  double cam_x = 0, cam_y = 0, cam_h = 1;
};
FloorPixel floor_pattern(const SimFloor& fl, const TileGrid& g, const FloorView& view, double x, double y, float fp);

// Relative depth (0..1) of the grout of the line nearest in x (ax) and in y (ay) at the tile
// (fi, fj), near_x/near_y telling whether that line is the tile's lower one.
void grout_depth(const SimFloor& fl, std::int64_t fi, std::int64_t fj, bool lower_x, bool lower_y, float& ax,
                 float& ay);

// A wall's doors and frames over the wall reflectance r at (along, z); h = half footprint.
float wall_doors(const SimWall& w, double along, double z, float h, float r);

}  // namespace tileloc::sim_shading
