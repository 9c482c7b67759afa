#include "tileloc/pose.hpp"

#include <cmath>
#include <sstream>

#include "tileloc/errors.hpp"

namespace tileloc {

double grid_offset(double t, double period, double origin) { return pos_mod(origin - t, period); }

double resolve_alias(double offset, double period, double origin, double prior) {
  const double base = origin - offset;
  const double k = std::round((prior - base) / period);
  return base + k * period;
}

PoseTracker::PoseTracker(const OdometryTrack& odom, Pose2 start, std::optional<double> t_start)
    : odom_(odom), anchor_(start), t_anchor_(t_start) {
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
  return anchor_.compose(a.between(b));
}

void PoseTracker::update(double t, const Pose2& measured, bool trusted) {
  if (!trusted) return;
  anchor_ = measured;
  t_anchor_ = t;
  ++anchors_;
}

bool match_trusted(const CredibilityResult& c) { return c.theta.trusted && c.x.trusted && c.y.trusted; }

}  // namespace tileloc
