#include "tileloc/track/tracker.hpp"

#include <cmath>
#include <sstream>

#include "tileloc/core/errors.hpp"
#include "tileloc/motion/pose_update.hpp"

namespace tileloc {

PoseTracker::PoseTracker(const OdometryTrack& odom, Pose2 start, std::optional<double> t_start,
                         const ProcessNoise& noise, const Eigen::Matrix3d& start_cov)
    : odom_(odom), anchor_(start), t_anchor_(t_start), noise_(noise), start_cov_(start_cov), anchor_cov_(start_cov), prior_cov_(start_cov) {
  if (odom_.empty()) throw InputError("odometry: no samples (tracking needs odometry)");
}

Pose2 PoseTracker::odom_at(double t, const std::string& what) const {
  auto p = odom_.interpolate(t);
  if (!p) {
    std::ostringstream m;
    m.precision(9);
    m << what << ": time " << t << " s is outside the odometry span [" << odom_.t_begin() << ", " << odom_.t_end()
      << "] s";
    throw InputError(m.str());
  }
  return *p;
}

Pose2 PoseTracker::prior_at(double t, const std::string& what) {
  if (!t_anchor_) t_anchor_ = t;
  const Pose2 a = odom_at(*t_anchor_, what);
  const Pose2 b = odom_at(t, what);
  const Pose2 prior = anchor_.compose(a.between(b));
  // The covariance is carried along the odometry samples from the anchor (in world headings:
  // the odometry's own frame does not matter, only its increments), or on from the last prior
  // when it is not earlier: a long stretch without an anchor then costs each frame only the
  // samples since the previous one.
  if (cache_ok_ && t >= cache_t_)
    prior_cov_ = propagate_along(odom_, cache_t_, t, cache_pose_, cache_cov_, noise_);
  else
    prior_cov_ = propagate_along(odom_, *t_anchor_, t, anchor_, anchor_cov_, noise_);
  cache_ok_ = true;
  cache_t_ = t;
  cache_pose_ = prior;
  cache_cov_ = prior_cov_;
  return prior;
}

void PoseTracker::update(double t, const Pose2& measured, bool trusted, const Eigen::Matrix3d& cov, bool gated) {
  if (!trusted) {
    if (!gated || gate_reset_ <= 0) return;
    if (gated_run_++ == 0) gated_since_ = t;
    if (gated_run_ >= gate_reset_ && t - gated_since_ >= gate_reset_time_) {
      anchor_cov_ += start_cov_;
      cache_ok_ = false;
      gated_run_ = 0;
      ++gate_resets_;
    }
    return;
  }
  gated_run_ = 0;
  if (t_anchor_ && (prior_cov_.diagonal() + cov.diagonal()).minCoeff() > 0) {
    // The new anchor is the prior at t updated with the measurement (the Kalman update of
    // tilefuse), better than either alone: measured on tilesim loop runs, the next priors' errors
    // shrink, and with them the false trusts that pass the prior gate (tilematch(1)).
    const Pose2 prior = prior_at(t);
    Eigen::Vector3d x(prior.x, prior.y, prior.theta);
    Eigen::Matrix3d P = prior_cov_;
    if (pose_measurement_update(x, P, measured, {true, true, true}, cov, 0.0)) {
      anchor_ = Pose2{x(0), x(1), x(2)};
      anchor_cov_ = P;
      t_anchor_ = t;
      ++anchors_;
      cache_ok_ = false;
      return;
    }
  }
  anchor_ = measured;
  anchor_cov_ = cov;
  t_anchor_ = t;
  ++anchors_;
  cache_ok_ = false;
}

}  // namespace tileloc
