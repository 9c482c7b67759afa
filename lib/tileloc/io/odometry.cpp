#include "tileloc/io/odometry.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"

namespace tileloc {

OdomSample parse_odometry(const Json& rec, const Where& w) {
  OdomSample s;
  s.t = require_number(rec, "t", w);
  s.pose.x = require_number(rec, "x", w);
  s.pose.y = require_number(rec, "y", w);
  s.pose.theta = require_number(rec, "theta", w);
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

namespace {
std::string num(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}
}  // namespace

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
  if (last_t_ && !(s.t > *last_t_))
    throw InputError(w.file, w.line, "t",
                     (s.t == *last_t_ ? "duplicate odometry time " : "odometry out of order: t = ") + num(s.t) +
                         " is not after the previous sample's t = " + num(*last_t_));
  last_t_ = s.t;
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
