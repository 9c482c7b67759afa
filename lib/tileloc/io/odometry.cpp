#include "tileloc/io/odometry.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"

namespace tileloc {

namespace {
std::string num(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}
}  // namespace

OdomSample parse_odometry(const Json& rec, const Where& w) {
  OdomSample s;
  s.t = require_number(rec, "t", w);
  s.pose.x = require_number(rec, "x", w);
  s.pose.y = require_number(rec, "y", w);
  s.pose.theta = require_number(rec, "theta", w);
  for (const auto& [field, v] : {std::pair{"x", s.pose.x}, std::pair{"y", s.pose.y}})
    if (std::abs(v) > kMaxOdomPosition)
      throw_field_error(w, field, num(v) + " m is beyond the odometry bound of " + num(kMaxOdomPosition) + " m");
  return s;
}

Json odometry_record(const OdomSample& s) {
  Json r;
  r["version"] = kRecordVersion;
  r["t"] = s.t;
  r["x"] = s.pose.x;
  r["y"] = s.pose.y;
  r["theta"] = s.pose.theta;
  return r;
}

Pose2 interpolate_pose(const OdomSample& a, const OdomSample& b, double t) {
  const double dt = b.t - a.t;
  const double f = dt > 0 ? (t - a.t) / dt : 0.0;
  Pose2 p;
  p.x = a.pose.x + f * (b.pose.x - a.pose.x);
  p.y = a.pose.y + f * (b.pose.y - a.pose.y);
  p.theta = wrap_angle(a.pose.theta + f * angle_diff(b.pose.theta, a.pose.theta));
  return p;
}


void OdometryTrack::push(const OdomSample& s, const Where& w) {
  if (!std::isfinite(s.t)) throw InputError(w.file, w.line, "t", "must be a finite number");
  if (!samples_.empty() && !(s.t > samples_.back().t))
    throw InputError(w.file, w.line, "t",
                     (s.t == samples_.back().t ? "duplicate odometry time " : "odometry out of order: t = ") +
                         num(s.t) + " is not after the previous sample's t = " + num(samples_.back().t));
  samples_.push_back(s);
}

long OdometryTrack::index_at(double t) const {
  if (samples_.empty() || t < samples_.front().t) return -1;
  // upper_bound: first sample with time > t
  auto it = std::upper_bound(samples_.begin(), samples_.end(), t,
                             [](double v, const OdomSample& s) { return v < s.t; });
  return static_cast<long>(it - samples_.begin()) - 1;
}

std::optional<Pose2> OdometryTrack::interpolate(double t) const {
  if (samples_.empty() || t < samples_.front().t || t > samples_.back().t) return std::nullopt;
  const long i = index_at(t);
  const auto& a = samples_[static_cast<std::size_t>(i)];
  if (a.t == t || static_cast<std::size_t>(i) + 1 == samples_.size()) return a.pose;
  return interpolate_pose(a, samples_[static_cast<std::size_t>(i) + 1], t);
}

Pose2 OdometryTrack::interpolate_clamped(double t) const {
  if (samples_.empty()) throw std::logic_error("OdometryTrack::interpolate_clamped on an empty track");
  if (t <= samples_.front().t) return samples_.front().pose;
  if (t >= samples_.back().t) return samples_.back().pose;
  return *interpolate(t);
}

void OdometryTrack::trim_before(double t) {
  while (samples_.size() >= 2 && samples_[1].t <= t) samples_.pop_front();
}

OdometryReader::OdometryReader(const std::string& path, const std::string& root)
    : reader_(RecordReader::open(path, root)) {}

bool OdometryReader::next(OdomSample& s) {
  Json rec;
  if (!reader_->next(rec)) return false;
  const Where& w = reader_->where();
  s = parse_odometry(rec, w);
  if (last_ && !(s.t > last_->t))
    throw InputError(w.file, w.line, "t",
                     (s.t == last_->t ? "duplicate odometry time " : "odometry out of order: t = ") + num(s.t) +
                         " is not after the previous sample's t = " + num(last_->t));
  if (last_) {
    const double dt = s.t - last_->t;
    const double speed = std::hypot(s.pose.x - last_->pose.x, s.pose.y - last_->pose.y) / dt;
    const double rate = std::abs(angle_diff(s.pose.theta, last_->pose.theta)) / dt;
    if (speed > kMaxOdomSpeed)
      throw InputError(w.file, w.line, "x",
                       "odometry moves at " + num(speed) + " m/s since the previous sample, beyond the bound of " +
                           num(kMaxOdomSpeed) + " m/s");
    // (a wrapped heading difference is at most pi: only samples far apart in time can hide a turn)
    if (rate > kMaxOdomTurnRate)
      throw InputError(w.file, w.line, "theta",
                       "odometry turns at " + num(rate) + " rad/s since the previous sample, beyond the bound of " +
                           num(kMaxOdomTurnRate) + " rad/s");
  }
  last_ = s;
  return true;
}

OdometryTrack read_odometry_file(const std::string& path, bool skip_invalid, const std::string& root) {
  OdometryReader r(path, root);
  OdometryTrack track;
  long skipped = 0;
  for (;;) {
    OdomSample s;
    try {
      if (!r.next(s)) break;
    } catch (const InputError& e) {
      if (!skip_invalid) throw;
      log_warn(std::string(e.what()) + " (skipped)");
      ++skipped;
      continue;
    }
    track.push(s, r.where());
  }
  if (skipped) log_warn(path + ": skipped " + std::to_string(skipped) + " invalid odometry record(s)");
  return track;
}

}  // namespace tileloc
