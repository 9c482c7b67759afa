#include "tileloc/motion/process_noise.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tileloc/core/errors.hpp"

namespace tileloc {

namespace {
constexpr const char* kNoiseFields[4] = {"forward", "lateral", "turn", "heading_drift"};
}

ProcessNoise ProcessNoise::from_json(const Json& doc, const std::string& name) {
  if (!doc.is_object()) throw InputError(name, 0, "", "a process noise file must be a JSON object");
  if (auto v = doc.find("version"); v != doc.end()) {
    if (!v->is_number_integer() || v->get<long long>() != kRecordVersion)
      throw InputError(name, 0, "version", "unsupported version (expected " + std::to_string(kRecordVersion) + ")");
  }
  ProcessNoise q;
  const std::array<double*, 4> targets = q.fields();
  for (size_t i = 0; i < 4; ++i) {
    auto k = doc.find(kNoiseFields[i]);
    if (k == doc.end() || k->is_null()) continue;
    if (!k->is_number()) throw InputError(name, 0, kNoiseFields[i], "expected a number");
    const double v = k->get<double>();
    if (!std::isfinite(v) || v < 0) throw InputError(name, 0, kNoiseFields[i], "must be a finite number >= 0");
    *targets[i] = v;
  }
  return q;
}

ProcessNoise ProcessNoise::load(const std::string& path) { return from_json(read_json_file(path), path); }

Json ProcessNoise::to_json() const {
  return Json{{"version", kRecordVersion}, {"forward", forward}, {"lateral", lateral}, {"turn", turn},
              {"heading_drift", heading_drift}};
}

void propagate_pose(Eigen::Vector3d& x, Eigen::Matrix3d& P, const Pose2& u, const ProcessNoise& q) {
  const double c = std::cos(x(2)), s = std::sin(x(2));
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 2) = -s * u.x - c * u.y;
  F(1, 2) = c * u.x - s * u.y;
  Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
  G(0, 0) = c;
  G(0, 1) = -s;
  G(1, 0) = s;
  G(1, 1) = c;
  G(2, 2) = 1;
  const double d = std::hypot(u.x, u.y);
  const Eigen::Vector3d qd(q.forward * d, q.lateral * d, q.turn * std::abs(u.theta) + q.heading_drift * d);
  x(0) += c * u.x - s * u.y;
  x(1) += s * u.x + c * u.y;
  x(2) = wrap_angle(x(2) + u.theta);
  P = F * P * F.transpose() + G * qd.asDiagonal() * G.transpose();
  P = 0.5 * (P + P.transpose()).eval();
}

namespace {
// Calls f(u) for each odometry increment between t0 and t1, sample by sample: from the pose
// interpolated at t0 through the samples strictly between to the pose interpolated at t1.
template <class F>
void for_each_increment(const OdometryTrack& odom, double t0, double t1, F f) {
  Pose2 prev = odom.interpolate_clamped(t0);
  for (long i = std::max(odom.index_at(t0) + 1, 0L); i < static_cast<long>(odom.size()) && odom[static_cast<size_t>(i)].t < t1;
       ++i) {
    const Pose2& cur = odom[static_cast<size_t>(i)].pose;
    f(prev.between(cur));
    prev = cur;
  }
  f(prev.between(odom.interpolate_clamped(t1)));
}
}  // namespace

Eigen::Matrix3d propagate_along(const OdometryTrack& odom, double t0, double t1, const Pose2& start,
                                const Eigen::Matrix3d& P0, const ProcessNoise& q) {
  Eigen::Vector3d x(start.x, start.y, start.theta);
  Eigen::Matrix3d P = P0;
  if (!(t1 > t0)) return P;
  for_each_increment(odom, t0, t1, [&](const Pose2& u) { propagate_pose(x, P, u, q); });
  return P;
}

// ---- estimation ------------------------------------------------------------------------------

namespace {
// Path length and angle turned along the odometry between t0 and t1 (sample by sample).
void path_between(const OdometryTrack& odom, double t0, double t1, double& dist, double& turn) {
  dist = turn = 0;
  for_each_increment(odom, t0, t1, [&](const Pose2& u) {
    dist += std::hypot(u.x, u.y);
    turn += std::abs(u.theta);
  });
}
// Least squares y ~ c * a with c >= 0.
double fit_one(const std::vector<double>& y, const std::vector<double>& a) {
  double num = 0, den = 0;
  for (size_t i = 0; i < y.size(); ++i) {
    num += y[i] * a[i];
    den += a[i] * a[i];
  }
  return den > 0 ? std::max(0.0, num / den) : 0.0;
}
}  // namespace

Json NoiseLearnResult::report() const {
  return Json{{"segment", segment},               {"segments", segments},           {"distance", distance},       {"turned", turned},
              {"rms_forward", rms_forward},     {"rms_lateral", rms_lateral}, {"rms_theta", rms_theta}};
}

NoiseLearnResult learn_process_noise(const OdometryTrack& odom, const OdometryTrack& truth,
                                     const NoiseLearnOptions& opt) {
  if (!(opt.segment > 0) || !std::isfinite(opt.segment)) throw UsageError("--segment must be a positive time");
  if (odom.empty() || truth.empty()) throw InputError("learn: the odometry and the truth must both have samples");
  const double t_begin = std::max(odom.t_begin(), truth.t_begin());
  const double t_end = std::min(odom.t_end(), truth.t_end());
  // One stretch is compared per segment: a drive of hours in 1 ms stretches is already 1e7.
  if ((t_end - t_begin) / opt.segment > 1e7)
    throw UsageError("--segment: " + std::to_string(opt.segment) + " s makes more than 10000000 stretches of the drive");
  std::vector<double> ex2, ey2, et2, dist, turn;
  NoiseLearnResult r;
  r.segment = opt.segment;
  for (double a = t_begin; a + opt.segment <= t_end + 1e-9; a += opt.segment) {
    const double b = std::min(a + opt.segment, t_end);
    const Pose2 uo = odom.interpolate_clamped(a).between(odom.interpolate_clamped(b));
    const Pose2 ut = truth.interpolate_clamped(a).between(truth.interpolate_clamped(b));
    double d = 0, th = 0;
    path_between(odom, a, b, d, th);
    ex2.push_back((uo.x - ut.x) * (uo.x - ut.x));
    ey2.push_back((uo.y - ut.y) * (uo.y - ut.y));
    const double et = wrap_angle(uo.theta - ut.theta);
    et2.push_back(et * et);
    dist.push_back(d);
    turn.push_back(th);
    r.distance += d;
    r.turned += th;
  }
  r.segments = static_cast<long>(ex2.size());
  if (r.segments < 3)
    throw InputError("learn: the odometry and the truth overlap in fewer than 3 stretches of " +
                     std::to_string(opt.segment) + " s");
  auto rms = [](const std::vector<double>& v) {
    double s = 0;
    for (double e : v) s += e;
    return std::sqrt(s / static_cast<double>(v.size()));
  };
  r.rms_forward = rms(ex2);
  r.rms_lateral = rms(ey2);
  r.rms_theta = rms(et2);
  r.noise.forward = fit_one(ex2, dist);
  r.noise.lateral = fit_one(ey2, dist);
  // heading: et^2 ~ turn * |dtheta| + heading_drift * d, both >= 0 (2x2 normal equations; when
  // one coefficient comes out negative, the other regressor alone)
  double saa = 0, sab = 0, sbb = 0, sya = 0, syb = 0;
  for (size_t i = 0; i < et2.size(); ++i) {
    saa += turn[i] * turn[i];
    sab += turn[i] * dist[i];
    sbb += dist[i] * dist[i];
    sya += et2[i] * turn[i];
    syb += et2[i] * dist[i];
  }
  const double det = saa * sbb - sab * sab;
  double ct = -1, cd = -1;
  if (det > 1e-12 * std::max(1.0, saa * sbb)) {
    ct = (sya * sbb - syb * sab) / det;
    cd = (syb * saa - sya * sab) / det;
  }
  if (ct < 0 || cd < 0) {
    const double only_t = fit_one(et2, turn), only_d = fit_one(et2, dist);
    // keep the single-regressor fit with the smaller residual
    auto resid = [&](double a, double b) {
      double s = 0;
      for (size_t i = 0; i < et2.size(); ++i) {
        const double e = et2[i] - a * turn[i] - b * dist[i];
        s += e * e;
      }
      return s;
    };
    if (resid(only_t, 0) <= resid(0, only_d)) {
      ct = only_t;
      cd = 0;
    } else {
      ct = 0;
      cd = only_d;
    }
  }
  r.noise.turn = ct;
  r.noise.heading_drift = cd;
  return r;
}

}  // namespace tileloc
