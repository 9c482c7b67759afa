#pragma once
// tilesim's motion: robot trajectories (sampled poses over time, from path presets or files) and
// the simulation of differential-drive wheel encoders integrated into odometry.
#include <string>
#include <vector>

#include "tileloc/core/geometry.hpp"

namespace tileloc {

// Poses at increasing times; pose_at() interpolates linearly (heading along the shorter way) and
// clamps outside [t_begin, t_end].
class SimTrajectory {
 public:
  SimTrajectory() = default;
  SimTrajectory(std::vector<double> t, std::vector<Pose2> poses);
  Pose2 pose_at(double t) const;
  double t_begin() const { return t_.empty() ? 0.0 : t_.front(); }
  double t_end() const { return t_.empty() ? 0.0 : t_.back(); }
  bool empty() const { return t_.empty(); }
  size_t size() const { return t_.size(); }
  const std::vector<double>& times() const { return t_; }
  const std::vector<Pose2>& poses() const { return p_; }

  // Reads truth-like JSON lines {"t","x","y","theta"} (other fields ignored, "kind":"odom" skipped).
  static SimTrajectory load(const std::string& path);

 private:
  std::vector<double> t_;
  std::vector<Pose2> p_;
};

// A piece of a path: `length` metres over which the curvature goes linearly from k0 to k1 (1/m,
// left positive). k0 == k1 == 0: straight; k0 == k1: circular arc; otherwise a clothoid.
struct PathPiece {
  double length = 1.0, k0 = 0.0, k1 = 0.0;
};

// Drives the path from `start` with a trapezoidal speed profile (top speed, acceleration), from
// rest to rest, sampled every dt seconds, starting at time t0.
SimTrajectory make_path_trajectory(const Pose2& start, const std::vector<PathPiece>& path, double speed,
                                   double accel, double t0 = 0.0, double dt = 0.002);
// A smooth left turn of `angle` radians: clothoid in, arc of radius `radius`, clothoid out.
std::vector<PathPiece> smooth_turn(double angle, double radius, double transition);
// Total length of a path.
double path_length(const std::vector<PathPiece>& path);

// Differential-drive encoders and their systematic errors. True wheel radius = nominal * (1 + e),
// true wheel base = nominal * (1 + e); the odometry integrates with the nominal values.
struct SimOdometryParams {
  double rate = 50.0;             // Hz
  double wheel_radius = 0.10;     // m, nominal
  double wheelbase = 0.50;        // m, nominal
  double ticks_per_rev = 4096;    // encoder resolution; 0 = no quantization
  double radius_error_left = 0.0008;
  double radius_error_right = -0.0004;
  double wheelbase_error = 0.012;
  static SimOdometryParams exact() {
    SimOdometryParams p;
    p.ticks_per_rev = 0;
    p.radius_error_left = p.radius_error_right = p.wheelbase_error = 0;
    return p;
  }
};

struct SimOdomSample {
  double t = 0;
  Pose2 odom;   // odometry frame = world frame at the first sample (starts at the true pose)
  Pose2 truth;  // true pose at t
};

// Samples the encoders at params.rate over [t_begin, t_end] of the trajectory and integrates.
std::vector<SimOdomSample> simulate_odometry(const SimTrajectory& traj, const SimOdometryParams& params);

}  // namespace tileloc
