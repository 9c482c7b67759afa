#include "tileloc/sim/motion.hpp"

#include <algorithm>
#include <cmath>

#include "tileloc/core/errors.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

SimTrajectory::SimTrajectory(std::vector<double> t, std::vector<Pose2> poses) : t_(std::move(t)), p_(std::move(poses)) {
  if (t_.size() != p_.size()) throw std::invalid_argument("SimTrajectory: size mismatch");
  for (size_t i = 1; i < t_.size(); ++i)
    if (!(t_[i] > t_[i - 1])) throw std::invalid_argument("SimTrajectory: times must increase");
}

Pose2 SimTrajectory::pose_at(double t) const {
  if (t_.empty()) return {};
  if (t <= t_.front()) return p_.front();
  if (t >= t_.back()) return p_.back();
  const size_t i = static_cast<size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin());
  const double a = (t - t_[i - 1]) / (t_[i] - t_[i - 1]);
  const Pose2& A = p_[i - 1];
  const Pose2& B = p_[i];
  return {A.x + a * (B.x - A.x), A.y + a * (B.y - A.y), wrap_angle(A.theta + a * angle_diff(B.theta, A.theta))};
}

SimTrajectory SimTrajectory::load(const std::string& path) {
  auto rd = RecordReader::open(path);
  std::vector<double> t;
  std::vector<Pose2> p;
  Json rec;
  while (rd->next(rec)) {
    if (rec.contains("kind") && rec["kind"].is_string() && rec["kind"].get<std::string>() == "odom") continue;
    const Where& w = rd->where();
    const double tt = require_number(rec, "t", w);
    if (!t.empty() && !(tt > t.back())) throw_field_error(w, "t", "times must increase");
    t.push_back(tt);
    p.push_back({require_number(rec, "x", w), require_number(rec, "y", w), require_number(rec, "theta", w)});
  }
  if (t.size() < 2) throw InputError(path, 0, "", "a trajectory needs at least 2 poses");
  return SimTrajectory(std::move(t), std::move(p));
}

std::vector<PathPiece> smooth_turn(double angle, double radius, double transition) {
  const double k = (angle >= 0 ? 1.0 : -1.0) / radius;
  const double a = std::abs(angle);
  // Each clothoid turns by |k| * transition / 2; shorten them if the turn is too small.
  double tr = transition;
  if (tr / radius > a) tr = a * radius;
  const double arc = (a - tr / radius) * radius;
  std::vector<PathPiece> p;
  if (tr > 0) p.push_back({tr, 0.0, k});
  if (arc > 1e-9) p.push_back({arc, k, k});
  if (tr > 0) p.push_back({tr, k, 0.0});
  return p;
}

double path_length(const std::vector<PathPiece>& path) {
  double L = 0;
  for (const auto& p : path) L += p.length;
  return L;
}

SimTrajectory make_path_trajectory(const Pose2& start, const std::vector<PathPiece>& path, double speed,
                                   double accel, double t0, double dt) {
  // Integrate the path in arc length.
  const double ds = 0.001;
  std::vector<Pose2> along{start};
  std::vector<double> s_at{0.0};
  Pose2 cur = start;
  double s = 0;
  for (const auto& pc : path) {
    const int n = std::max(1, static_cast<int>(std::ceil(pc.length / ds)));
    const double h = pc.length / n;
    for (int i = 0; i < n; ++i) {
      const double km = pc.k0 + (pc.k1 - pc.k0) * (i + 0.5) / n;
      const double th = cur.theta + 0.5 * km * h;
      cur.x += h * std::cos(th);
      cur.y += h * std::sin(th);
      cur.theta = wrap_angle(cur.theta + km * h);
      s += h;
      along.push_back(cur);
      s_at.push_back(s);
    }
  }
  const double L = s;
  // Trapezoidal speed profile.
  double v = speed, ta = v / accel, sa = 0.5 * v * ta;
  if (2 * sa > L) {
    v = std::sqrt(accel * L);
    ta = v / accel;
    sa = 0.5 * L;
  }
  const double tc = (L - 2 * sa) / v;
  const double T = 2 * ta + tc;
  auto s_of_t = [&](double t) {
    if (t <= 0) return 0.0;
    if (t < ta) return 0.5 * accel * t * t;
    if (t < ta + tc) return sa + v * (t - ta);
    if (t < T) {
      const double r = T - t;
      return L - 0.5 * accel * r * r;
    }
    return L;
  };
  const int n = static_cast<int>(std::ceil(T / dt)) + 1;
  std::vector<double> ts;
  std::vector<Pose2> ps;
  for (int i = 0; i <= n; ++i) {
    const double t = i * dt;
    const double si = std::min(s_of_t(t), L);
    const size_t j = std::min(static_cast<size_t>(std::upper_bound(s_at.begin(), s_at.end(), si) - s_at.begin()),
                              s_at.size() - 1);
    Pose2 p = along[j];
    if (j > 0 && s_at[j] > s_at[j - 1]) {
      const double a = std::clamp((si - s_at[j - 1]) / (s_at[j] - s_at[j - 1]), 0.0, 1.0);
      const Pose2& A = along[j - 1];
      const Pose2& B = along[j];
      p = {A.x + a * (B.x - A.x), A.y + a * (B.y - A.y), wrap_angle(A.theta + a * angle_diff(B.theta, A.theta))};
    }
    ts.push_back(t0 + t);
    ps.push_back(p);
  }
  return SimTrajectory(std::move(ts), std::move(ps));
}

namespace {
// Exact integration of a constant-curvature step.
Pose2 arc_step(const Pose2& p, double ds, double dth) {
  double chord = ds;
  if (std::abs(dth) > 1e-12) chord = 2 * ds / dth * std::sin(0.5 * dth);
  const double th = p.theta + 0.5 * dth;
  return {p.x + chord * std::cos(th), p.y + chord * std::sin(th), wrap_angle(p.theta + dth)};
}
}  // namespace

std::vector<SimOdomSample> simulate_odometry(const SimTrajectory& traj, const SimOdometryParams& prm) {
  std::vector<SimOdomSample> out;
  if (traj.empty() || !(prm.rate > 0)) return out;
  const double dt = 1.0 / prm.rate;
  const int sub = 10;
  const double b_true = prm.wheelbase * (1 + prm.wheelbase_error);
  const double rl_true = prm.wheel_radius * (1 + prm.radius_error_left);
  const double rr_true = prm.wheel_radius * (1 + prm.radius_error_right);
  const double circ_nom = 2 * kPi * prm.wheel_radius;
  auto measured = [&](double travel, double r_true) {
    double rev = travel / (2 * kPi * r_true);
    if (prm.ticks_per_rev > 0) rev = std::floor(rev * prm.ticks_per_rev + 1e-9) / prm.ticks_per_rev;
    return rev * circ_nom;
  };
  const double t0 = traj.t_begin();
  const long n = static_cast<long>(std::floor((traj.t_end() - t0) / dt + 1e-9));
  double Dl = 0, Dr = 0, ml_prev = 0, mr_prev = 0;
  Pose2 odom = traj.pose_at(t0);
  Pose2 prev = odom;
  out.push_back({t0, odom, odom});
  for (long k = 1; k <= n; ++k) {
    for (int j = 1; j <= sub; ++j) {
      const double t = t0 + (k - 1 + static_cast<double>(j) / sub) * dt;
      const Pose2 cur = traj.pose_at(t);
      const Pose2 d = prev.between(cur);
      const double dth = d.theta;
      double ds = std::hypot(d.x, d.y);
      if (d.x < 0) ds = -ds;
      if (std::abs(dth) > 1e-9) ds *= (0.5 * dth) / std::sin(0.5 * dth);
      Dl += ds - 0.5 * dth * b_true;
      Dr += ds + 0.5 * dth * b_true;
      prev = cur;
    }
    const double ml = measured(Dl, rl_true), mr = measured(Dr, rr_true);
    const double dl = ml - ml_prev, dr = mr - mr_prev;
    ml_prev = ml;
    mr_prev = mr;
    odom = arc_step(odom, 0.5 * (dl + dr), (dr - dl) / prm.wheelbase);
    const double t = t0 + k * dt;
    out.push_back({t, odom, traj.pose_at(t)});
  }
  return out;
}

}  // namespace tileloc
