#include "tileloc/fuse/fusion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>

#include "tileloc/core/log.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/motion/pose_update.hpp"

namespace tileloc {

namespace {
const char* kAxisName[3] = {"x", "y", "theta"};
}

VisionMeasurement parse_measurement(const Json& rec, const Where& w, double latency) {
  VisionMeasurement m;
  m.t = require_number(rec, "t", w) - latency;
  if (has_field(rec, "frame")) m.frame = require_int(rec, "frame", w);
  require_object(rec, "match", w);
  m.ok = require_bool(rec, "match.ok", w);
  if (!m.ok) return m;
  m.pose.x = require_number(rec, "match.pose.x", w);
  m.pose.y = require_number(rec, "match.pose.y", w);
  m.pose.theta = wrap_angle(require_number(rec, "match.pose.theta", w));
  require_object(rec, "cred", w);
  for (int a = 0; a < 3; ++a) {
    const std::string base = std::string("cred.") + kAxisName[a];
    m.trusted[a] = require_bool(rec, base + ".trusted", w);
    if (m.trusted[a]) {
      const double v = require_number(rec, base + ".variance", w);
      if (!(v > 0)) throw_field_error(w, base + ".variance", "a trusted axis needs a positive variance");
      m.variance[a] = v;
    }
  }
  if (const Json* c = find_field(rec, "cred.correlation"); c && !c->is_null()) {
    if (!c->is_object()) throw_field_error(w, "cred.correlation", "expected an object or null");
    const char* names[3] = {"xy", "xtheta", "ytheta"};
    for (int k = 0; k < 3; ++k) {
      const std::string path = std::string("cred.correlation.") + names[k];
      const double r = require_number(rec, path, w);
      if (!(std::abs(r) < 1)) throw_field_error(w, path, "must be a correlation in (-1, 1)");
      m.correlation[k] = r;
    }
    // the three must form a positive definite correlation matrix
    const double a = m.correlation[0], b = m.correlation[1], c2 = m.correlation[2];
    if (!(1 + 2 * a * b * c2 - a * a - b * b - c2 * c2 > 0))
      throw_field_error(w, "cred.correlation", "the three correlations are not those of a covariance matrix");
  }
  return m;
}

double VisionMeasurement::covariance(int a, int b) const { return axis_covariance(variance, correlation, a, b); }

// A fused record is an odometry record's timed pose plus the covariance.
Json fused_record(const FusedState& s) {
  Json r = odometry_record({s.t, s.pose});
  Json c = Json::array();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c.push_back(s.cov(i, j));
  // (JSON has no NaN: it would be written as null.) Bounded odometry keeps the filter finite.
  if (!s.cov.allFinite() || !std::isfinite(s.pose.x) || !std::isfinite(s.pose.y) || !std::isfinite(s.pose.theta))
    throw Error(ExitCode::internal, "fused pose at t = " + std::to_string(s.t) + " is not finite");
  r["cov"] = std::move(c);
  return r;
}

FusedState parse_fused(const Json& rec, const Where& w) {
  const OdomSample pose = parse_odometry(rec, w);
  FusedState s;
  s.t = pose.t;
  s.pose = pose.pose;
  const auto c = require_number_array(rec, "cov", w);
  if (c.size() != 9) throw_field_error(w, "cov", "expected 9 numbers (3x3 row-major)");
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s.cov(i, j) = c[static_cast<std::size_t>(3 * i + j)];
  return s;
}

Json counts_json(const FusionCounts& c) {
  Json j;
  j["odometry"] = c.odometry;
  j["measurements"] = c.measurements;
  j["applied"] = c.applied;
  j["gated"] = c.gated;
  j["untrusted"] = c.untrusted;
  j["too_old"] = c.too_old;
  j["outside_odometry"] = c.outside_odometry;
  j["before_init"] = c.before_init;
  j["rewinds"] = c.rewinds;
  j["gate_resets"] = c.gate_resets;
  j["axes_applied"] = {{"x", c.axes_applied[0]}, {"y", c.axes_applied[1]}, {"theta", c.axes_applied[2]}};
  return j;
}

// ---------------------------------------------------------------------------------------------

Fusion::Fusion(FusionOptions opt, OutputRate rate, Sink sink) : opt_(opt), rate_(rate), sink_(std::move(sink)) {}

void Fusion::set_start(const Pose2& pose, const Eigen::Matrix3d& cov) {
  if (!events_.empty()) throw std::logic_error("Fusion::set_start after the first odometry sample");
  start_pose_ = Pose2{pose.x, pose.y, wrap_angle(pose.theta)};
  start_cov_ = cov;
}

bool Fusion::initialized() const { return !events_.empty() && events_.back().has_state; }

double Fusion::time() const {
  return events_.empty() ? std::numeric_limits<double>::quiet_NaN() : events_.back().t;
}

FusedState Fusion::current() const {
  if (!initialized()) throw std::logic_error("Fusion::current before initialization");
  const Event& e = events_.back();
  return {e.t, {e.x(0), e.x(1), e.x(2)}, e.P};
}

void Fusion::predict(Eigen::Vector3d& x, Eigen::Matrix3d& P, const Pose2& u, const ProcessNoise& q) {
  propagate_pose(x, P, u, q);
}

bool Fusion::update(Eigen::Vector3d& x, Eigen::Matrix3d& P, const VisionMeasurement& m, double gate, double* d2) {
  const std::array<bool, 3> use{m.ok && m.trusted[0], m.ok && m.trusted[1], m.ok && m.trusted[2]};
  Eigen::Matrix3d R;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) R(a, b) = m.covariance(a, b);
  return pose_measurement_update(x, P, m.pose, use, R, gate, d2);
}

void Fusion::set_status(Event& e, Status s, std::array<bool, 3> used) {
  auto bump = [this](Status st, const std::array<bool, 3>& u, long d) {
    switch (st) {
      case Status::applied:
        counts_.applied += d;
        for (int a = 0; a < 3; ++a)
          if (u[a]) counts_.axes_applied[a] += d;
        break;
      case Status::gated: counts_.gated += d; break;
      case Status::untrusted: counts_.untrusted += d; break;
      case Status::before_init: counts_.before_init += d; break;
      case Status::none: break;
    }
  };
  bump(e.status, e.used, -1);
  e.status = s;
  e.used = used;
  bump(e.status, e.used, +1);
}

void Fusion::process(std::size_t k) {
  Event& e = events_[k];
  if (k == 0) return;  // the oldest event keeps its state
  const Event& p = events_[k - 1];
  e.has_state = p.has_state;
  e.gated_run = p.gated_run;
  if (e.reset) {
    --counts_.gate_resets;
    e.reset = false;
  }
  if (p.has_state) {
    e.x = p.x;
    e.P = p.P;
    predict(e.x, e.P, p.odom.between(e.odom), opt_.noise);
  }
  if (!e.is_vision) return;
  const VisionMeasurement& m = e.meas;
  if (!e.has_state) {
    if (!start_pose_ && m.all_trusted()) {
      e.has_state = true;
      e.x = Eigen::Vector3d(m.pose.x, m.pose.y, wrap_angle(m.pose.theta));
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) e.P(a, b) = m.covariance(a, b);
      world_from_odom_ = m.pose.compose(e.odom.inverse());
      set_status(e, Status::applied, {true, true, true});
    } else {
      set_status(e, m.any_trusted() ? Status::before_init : Status::untrusted);
    }
    return;
  }
  if (!m.any_trusted()) {
    set_status(e, Status::untrusted);
    return;
  }
  const bool reset = opt_.gate_reset > 0 && p.gated_run >= opt_.gate_reset;
  if (update(e.x, e.P, m, reset ? 0.0 : opt_.gate)) {
    set_status(e, Status::applied, {m.trusted[0], m.trusted[1], m.trusted[2]});
    e.gated_run = 0;
    if (reset) {
      e.reset = true;
      ++counts_.gate_resets;
    }
  } else {
    set_status(e, Status::gated);
    e.gated_run = p.gated_run + 1;
  }
}

void Fusion::replay(std::size_t from) {
  for (std::size_t k = from; k < events_.size(); ++k) process(k);
}

void Fusion::emit(const Event& e) {
  if (sink_ && e.has_state) sink_(FusedState{e.t, {e.x(0), e.x(1), e.x(2)}, e.P});
}

void Fusion::insert_vision(const VisionMeasurement& m, const Pose2& odom, bool do_emit) {
  if (events_.empty() || m.t < events_.front().t) {
    ++counts_.too_old;
    return;
  }
  auto it = std::upper_bound(events_.begin(), events_.end(), m.t, [](double v, const Event& e) { return v < e.t; });
  const std::size_t pos = static_cast<std::size_t>(it - events_.begin());
  Event e;
  e.t = m.t;
  e.is_vision = true;
  e.odom = odom;
  e.meas = m;
  events_.insert(it, std::move(e));
  if (pos + 1 < events_.size()) ++counts_.rewinds;
  replay(pos);
  if (do_emit && rate_ == OutputRate::frames) emit(events_[pos]);
}

void Fusion::trim() {
  if (events_.empty()) return;
  const double limit = events_.back().t - opt_.history;
  while (events_.size() >= 2 && events_[1].t <= limit) events_.pop_front();
  odom_.trim_before(events_.front().t);
}

void Fusion::add_odometry(const OdomSample& s, const Where& w) {
  odom_.push(s, w);
  ++counts_.odometry;
  Event e;
  e.t = s.t;
  e.odom = s.pose;
  if (events_.empty()) {
    first_odom_t_ = s.t;
    if (start_pose_) {
      e.has_state = true;
      e.x = Eigen::Vector3d(start_pose_->x, start_pose_->y, start_pose_->theta);
      e.P = start_cov_;
      world_from_odom_ = start_pose_->compose(s.pose.inverse());
    }
    events_.push_back(std::move(e));
    if (rate_ == OutputRate::odom) emit(events_.back());
    while (!pending_.empty() && pending_.front().t <= s.t) {
      if (pending_.front().t < s.t)
        ++counts_.outside_odometry;
      else
        insert_vision(pending_.front(), s.pose, true);
      pending_.erase(pending_.begin());
    }
    return;
  }
  // Measurements that waited for this sample: strictly before it first (in time order)...
  std::size_t n = 0;
  while (n < pending_.size() && pending_[n].t < s.t) {
    insert_vision(pending_[n], *odom_.interpolate(pending_[n].t), true);
    ++n;
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<long>(n));
  events_.push_back(std::move(e));
  process(events_.size() - 1);
  if (rate_ == OutputRate::odom) emit(events_.back());
  // ... then those at exactly its time (after it, as a late one would be).
  while (!pending_.empty() && pending_.front().t == s.t) {
    insert_vision(pending_.front(), s.pose, true);
    pending_.erase(pending_.begin());
  }
  trim();
}

void Fusion::add_measurement(const VisionMeasurement& m) {
  ++counts_.measurements;
  if (!std::isfinite(m.t)) {
    ++counts_.outside_odometry;
    return;
  }
  if (odom_.empty() || m.t > odom_.t_end()) {
    auto it = std::upper_bound(pending_.begin(), pending_.end(), m.t,
                               [](double v, const VisionMeasurement& q) { return v < q.t; });
    pending_.insert(it, m);
    return;
  }
  if (m.t < first_odom_t_) {
    ++counts_.outside_odometry;
    return;
  }
  if (m.t < events_.front().t) {
    ++counts_.too_old;
    return;
  }
  insert_vision(m, *odom_.interpolate(m.t), true);
}

void Fusion::finish() {
  for (const auto& m : pending_) {
    if (!odom_.empty() && m.t - odom_.t_end() <= opt_.max_extrapolation)
      insert_vision(m, odom_.back().pose, true);
    else
      ++counts_.outside_odometry;
  }
  pending_.clear();
}

// ---------------------------------------------------------------------------------------------

FuseRun fuse_streams(const std::string& odom_path, const std::string& meas_path, RecordWriter& out,
                     const FuseStreamsOptions& opt) {
  if (odom_path == "-" && meas_path == "-") throw UsageError("odometry and measurements cannot both be stdin");
  if (meas_path.empty() && !opt.start) throw UsageError("without measurements a start pose (--start) is needed");
  FuseRun run;
  Fusion fusion(opt.filter, opt.rate, [&](const FusedState& s) {
    out.write(fused_record(s));
    ++run.written;
    if (opt.keep) run.fused.push_back(s);
    if (opt.also) opt.also(s);
  });
  if (opt.start) {
    const Eigen::Vector3d v = opt.start_std.cwiseProduct(opt.start_std);
    fusion.set_start(*opt.start, v.asDiagonal());
  }
  OdometryReader odom(odom_path, opt.root);
  std::unique_ptr<RecordReader> meas;
  if (!meas_path.empty()) meas = RecordReader::open(meas_path, opt.root);

  auto skip = [&](const InputError& e) {
    if (!opt.skip_invalid) throw e;
    log_warn(std::string(e.what()) + " (skipped)");
    ++run.skipped;
  };
  std::optional<OdomSample> oh;
  auto next_odom = [&] {
    oh.reset();
    for (;;) {
      OdomSample s;
      try {
        if (odom.next(s)) oh = s;
        return;
      } catch (const InputError& e) {
        skip(e);
      }
    }
  };
  std::optional<VisionMeasurement> mh;
  double mh_arrival = 0;
  auto next_meas = [&] {
    mh.reset();
    if (!meas) return;
    Json rec;
    for (;;) {
      try {
        if (!meas->next(rec)) return;
        mh_arrival = require_number(rec, "t", meas->where());
        mh = parse_measurement(rec, meas->where(), opt.latency);
        return;
      } catch (const InputError& e) {
        skip(e);
      }
    }
  };
  next_odom();
  next_meas();
  while (oh || mh) {
    // A measurement more than the history ahead of the odometry (a t far beyond it) waits in the
    // filter, not in the merge: else all odometry would be read past the measurements after it,
    // and those would arrive too old.
    const bool far_ahead = oh && mh && mh_arrival - oh->t > opt.filter.history;
    if (oh && !far_ahead && (!mh || oh->t <= mh_arrival)) {
      fusion.add_odometry(*oh, odom.where());
      if (opt.keep) run.odometry.push_back(*oh);
      next_odom();
    } else {
      fusion.add_measurement(*mh);
      if (opt.keep) run.measurements.push_back(*mh);
      next_meas();
    }
  }
  fusion.finish();
  run.counts = fusion.counts();
  run.world_from_odom = fusion.world_from_odom();
  if (run.skipped) log_warn("skipped " + std::to_string(run.skipped) + " invalid record(s)");
  if (!fusion.initialized() && run.counts.odometry > 0)
    log_warn("the filter never started: no --start and no measurement with x, y and theta trusted");
  return run;
}

}  // namespace tileloc
