#pragma once
// tilematch's tracking mode: priors for frames that carry none, from the last trusted match and
// the odometry since then.
#include <optional>
#include <string>

#include <Eigen/Core>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/motion/process_noise.hpp"

namespace tileloc {

// Priors for frames without one: the last anchor composed with the odometry increment since then
// (odometry interpolated at the frame time). Re-anchors only on trusted measurements; the new
// anchor is the prior at the measurement's time updated with it (a Kalman update, with the
// measurement's covariance) when both covariances are known, else the measurement itself.
// The prior carries a covariance: the anchor's (the start's, then each anchoring measurement's)
// carried along the odometry through the process noise model, so that a measurement can be
// checked against it (credibility.hpp, prior gate).
class PoseTracker {
 public:
  // start = the robot's world pose at time t_start (usually the first frame's time), with
  // covariance start_cov (m^2, rad^2).
  PoseTracker(const OdometryTrack& odom, Pose2 start, std::optional<double> t_start = std::nullopt,
              const ProcessNoise& noise = {}, const Eigen::Matrix3d& start_cov = Eigen::Matrix3d::Zero());
  // The prior at time t; the first call fixes t_start when it was not given.
  // Throws InputError when t lies outside the odometry's time span (`what` names the record).
  Pose2 prior_at(double t, const std::string& what = "t");
  // The covariance of the prior that the last prior_at() returned.
  const Eigen::Matrix3d& prior_cov() const { return prior_cov_; }
  // A measurement at time t with covariance cov; re-anchors when trusted. `gated`: it passed the
  // credibility functions but lay too far from its prior (apply_prior_gate). After gate_reset
  // such measurements in a row spanning at least gate_reset_time seconds, the tracker takes itself
  // to be lost rather than the vision: the start covariance is added to the anchor's, so the next
  // priors are wide enough for the next good measurement to pass (0: never; the odometry's
  // systematic errors outgrow any random-walk model over a long enough gap). The time keeps the
  // rule the same at any frame rate: a patch of floor on which the matcher is consistently wrong
  // (a distracter it locks onto) gates a run of frames that at 10 frames/s lasts a fraction of a
  // second, too short for the odometry to have gone wrong, and a reset there re-anchors the
  // tracker on the failure.
  void update(double t, const Pose2& measured, bool trusted, const Eigen::Matrix3d& cov = Eigen::Matrix3d::Zero(),
              bool gated = false);
  void set_gate_reset(int n, double min_time = 0) {
    gate_reset_ = n;
    gate_reset_time_ = min_time;
  }
  long anchors() const { return anchors_; }
  long gate_resets() const { return gate_resets_; }

 private:
  Pose2 odom_at(double t, const std::string& what) const;
  const OdometryTrack& odom_;
  Pose2 anchor_;
  std::optional<double> t_anchor_;
  ProcessNoise noise_;
  Eigen::Matrix3d start_cov_, anchor_cov_, prior_cov_;
  // the last prior (time, pose, covariance), from which the next one is propagated on
  bool cache_ok_ = false;
  double cache_t_ = 0;
  Pose2 cache_pose_;
  Eigen::Matrix3d cache_cov_;
  int gate_reset_ = 3, gated_run_ = 0;
  double gate_reset_time_ = 0, gated_since_ = 0;  // the run's first gated measurement's time
  long anchors_ = 0, gate_resets_ = 0;
};

}  // namespace tileloc
