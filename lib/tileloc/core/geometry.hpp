#pragma once
// Frames (see tileloc-records(5)):
//  world: the floor plane, z up; tile grid lines at x = ox + i*Px and y = oy + j*Py.
//  robot: origin on the floor at the robot's reference point, x forward, y left.
//  theta: heading, counter-clockwise from world x, radians.
//  plan view: a metric raster of the floor in the ROBOT frame (see PlanGeometry).
#include <cmath>

#include "tileloc/core/units.hpp"

namespace tileloc {

// Wraps an angle to [-pi, pi).
inline double wrap_angle(double a) {
  double w = std::fmod(a + kPi, 2.0 * kPi);
  if (w < 0) w += 2.0 * kPi;
  return w - kPi;
}
// Smallest signed difference a - b on the circle, in [-pi, pi).
inline double angle_diff(double a, double b) { return wrap_angle(a - b); }
// x modulo p into [0, p).
inline double pos_mod(double x, double p) {
  double m = std::fmod(x, p);
  if (m < 0) m += p;
  if (m >= p) m -= p;
  return m;
}
// Smallest signed cyclic difference a - b modulo period p, in [-p/2, p/2).
inline double cyclic_diff(double a, double b, double p) { return pos_mod(a - b + 0.5 * p, p) - 0.5 * p; }

// Round to nearest (ties to even) without a library call (and so inside SIMD loops):
// |v| < 2^51 for double, |v| < 2^22 for float.
inline double round_fast(double v) {
  constexpr double magic = 6755399441055744.0;  // 1.5 * 2^52
  return (v + magic) - magic;
}
constexpr float kRoundMagicF = 12582912.0f;  // 1.5 * 2^23
inline float round_fast(float v) { return (v + kRoundMagicF) - kRoundMagicF; }

struct Vec2 {
  double x = 0, y = 0;
};

// A rigid 2-D pose: maps points of the child frame into the parent frame.
struct Pose2 {
  double x = 0, y = 0, theta = 0;

  Vec2 apply(Vec2 p) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {x + c * p.x - s * p.y, y + s * p.x + c * p.y};
  }
  // this * other
  Pose2 compose(const Pose2& o) const {
    const Vec2 t = apply({o.x, o.y});
    return {t.x, t.y, wrap_angle(theta + o.theta)};
  }
  Pose2 inverse() const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {-c * x - s * y, s * x - c * y, wrap_angle(-theta)};
  }
  // The pose of b relative to this: this^-1 * b (an odometry increment).
  Pose2 between(const Pose2& b) const { return inverse().compose(b); }
};

// The tile grid on the world floor.
struct TileGrid {
  double period_x = 12 * kInch;  // Px: spacing of the lines x = const
  double period_y = 12 * kInch;  // Py: spacing of the lines y = const
  double origin_x = 0.0;         // ox
  double origin_y = 0.0;         // oy
  bool square() const { return std::abs(period_x - period_y) < 1e-12; }
};

// The plan view: a raster over the floor in the robot frame.
// Column c covers robot x in [x_min + c*cell, x_min + (c+1)*cell) (forward = right in the image);
// row r covers robot y in (y_max - (r+1)*cell, y_max - r*cell] (left = up in the image).
// Cell centres: x = x_min + (c + 0.5) * cell, y = y_max - (r + 0.5) * cell.
// Default: the thesis's 10 ft forward x 9 ft wide at 0.01 ft: 1000 columns x 900 rows.
struct PlanGeometry {
  double x_min = 1.5 * kFoot;
  double x_max = 11.5 * kFoot;
  double y_min = -4.5 * kFoot;
  double y_max = 4.5 * kFoot;
  double cell = 0.01 * kFoot;

  int cols() const { return static_cast<int>(std::lround((x_max - x_min) / cell)); }
  int rows() const { return static_cast<int>(std::lround((y_max - y_min) / cell)); }
  double col_x(double c) const { return x_min + (c + 0.5) * cell; }
  double row_y(double r) const { return y_max - (r + 0.5) * cell; }
  // Fractional column/row of a robot-frame point (inverse of the two above).
  double x_col(double x) const { return (x - x_min) / cell - 0.5; }
  double y_row(double y) const { return (y_max - y) / cell - 0.5; }
};

}  // namespace tileloc
