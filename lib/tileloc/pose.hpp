#pragma once
// From grid measurements to a world pose, against a prior (thesis section 4.8), and the
// tracking mode that supplies priors from odometry when frames carry none.
//
// Geometry: a world line x_w = ox + i Px seen from robot pose (tx, ty, theta) satisfies
//   x_r cos(-theta) + y_r sin(-theta) = ox + i Px - tx,
// and a line y_w = oy + j Py satisfies (normal angle 90 deg - theta)
//   x_r cos(pi/2 - theta) + y_r sin(pi/2 - theta) = oy + j Py - ty.
// So the mod-space offsets are r_x = (ox - tx) mod Px and r_y = (oy - ty) mod Py, and
// tx = ox - r_x + k Px with k chosen nearest the prior (likewise ty).
#include <optional>
#include <string>

#include "tileloc/credibility.hpp"
#include "tileloc/geometry.hpp"
#include "tileloc/odometry.hpp"

namespace tileloc {

// The alias of `origin - offset + k * period` nearest `prior`.
double resolve_alias(double offset, double period, double origin, double prior);
// The mod-space offset of a world coordinate: (origin - t) mod period.
double grid_offset(double t, double period, double origin);

// Priors for frames without one: the last trusted pose composed with the odometry increment
// since then (odometry interpolated at the frame time). Re-anchors only on trusted measurements.
class PoseTracker {
 public:
  // start = the robot's world pose at time t_start (usually the first frame's time).
  PoseTracker(const OdometryTrack& odom, Pose2 start, std::optional<double> t_start = std::nullopt);
  // The prior at time t; the first call fixes t_start when it was not given.
  // Throws InputError when t lies outside the odometry's time span (`what` names the record).
  Pose2 prior_at(double t, const std::string& what = "t");
  // A measurement at time t; re-anchors when trusted.
  void update(double t, const Pose2& measured, bool trusted);
  long anchors() const { return anchors_; }

 private:
  Pose2 odom_at(double t, const std::string& what) const;
  const OdometryTrack& odom_;
  Pose2 anchor_;
  std::optional<double> t_anchor_;
  long anchors_ = 0;
};

// The credibility test of tilecred applied to a match's confidence functions: true when x, y
// and theta are all trusted (x and y need a trusted theta anyway).
bool match_trusted(const CredibilityResult& c);

}  // namespace tileloc
