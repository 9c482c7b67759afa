#include "tileloc/match/record.hpp"

#include <cmath>
#include <utility>

#include "tileloc/core/errors.hpp"

namespace tileloc {

// ---- the writer ---------------------------------------------------------------------------

namespace {
Json pose_json(const Pose2& p) { return Json{{"x", p.x}, {"y", p.y}, {"theta", p.theta}}; }

// sigma_x/y/theta and corr_xy/xtheta/ytheta of a fit into j, each group only when all of it is
// finite
void put_uncertainty(Json& j, const FitUncertainty& u) {
  if (std::isfinite(u.theta) && std::isfinite(u.x) && std::isfinite(u.y)) {
    j["sigma_theta"] = u.theta;
    j["sigma_x"] = u.x;
    j["sigma_y"] = u.y;
  }
  if (std::isfinite(u.xy) && std::isfinite(u.xtheta) && std::isfinite(u.ytheta)) {
    j["corr_xy"] = u.xy;
    j["corr_xtheta"] = u.xtheta;
    j["corr_ytheta"] = u.ytheta;
  }
}
}  // namespace

Json to_json(const MatchResult& r, const MatchOptions& o) {
  Json j = Json::object();
  j["ok"] = r.ok;
  if (!r.ok) j["reason"] = r.reason;
  if (r.ok) j["pose"] = pose_json(r.pose);
  if (r.has_conf) {
    j["grid"] = Json{{"heading", r.heading}, {"offset_x", r.offset_x}, {"offset_y", r.offset_y}};
    j["conf"] = Json{{"theta", r.conf_theta.to_json()}, {"x", r.conf_x.to_json()}, {"y", r.conf_y.to_json()}};
  }
  j["prior"] = pose_json(r.prior);
  if (r.prior_cov) j["prior"]["cov"] = *r.prior_cov;
  j["points"] = r.points;
  if (r.has_conf && o.refine) {
    j["refine"] = Json{{"inliers_x", r.inliers_x}, {"inliers_y", r.inliers_y}, {"residual_rms", r.residual_rms},
                       {"theta_coarse", r.theta_coarse}};
    if (r.edge_offset_x > 0 || r.edge_offset_y > 0) {
      j["refine"]["edge_offset_x"] = r.edge_offset_x;
      j["refine"]["edge_offset_y"] = r.edge_offset_y;
    }
    if (std::isfinite(r.contrast_x) && std::isfinite(r.contrast_y)) {
      j["refine"]["contrast_x"] = r.contrast_x;
      j["refine"]["contrast_y"] = r.contrast_y;
    }
    if (std::isfinite(r.polarity_x) && std::isfinite(r.polarity_y)) {
      j["refine"]["polarity_x"] = r.polarity_x;
      j["refine"]["polarity_y"] = r.polarity_y;
    }
    put_uncertainty(j["refine"], r.uncertainty);
  }
  if (r.photometric) {
    const PhotometricResult& p = *r.photometric;
    Json ph = Json{{"ok", p.ok}};
    if (r.photo_trigger) ph["trigger"] = r.photo_trigger;
    if (!p.ok) ph["reason"] = p.reason;
    ph["slices_x"] = p.slices_x;
    ph["slices_y"] = p.slices_y;
    if (p.ok) {
      ph["shift"] = pose_json(p.shift);
      ph["rounds"] = p.rounds;
      ph["weight_used"] = p.weight_used;
      ph["depth_x"] = p.depth_x;
      ph["depth_y"] = p.depth_y;
      put_uncertainty(ph, p.uncertainty);
    }
    j["photometric"] = ph;
  }
  if (std::isfinite(r.image_noise)) j["image_noise"] = r.image_noise;
  j["flags"] = r.flags;
  if (o.timing) {
    j["time_ms"] = Json{{"hough", r.time.hough}, {"modspace", r.time.modspace}, {"refine", r.time.refine},
                        {"total", r.time.total}};
    if (r.photometric) j["time_ms"]["photometric"] = r.time.photometric;
  }
  return j;
}

// ---- the reader ---------------------------------------------------------------------------

namespace {
// An optional number of a match record: absent or null leaves target as it is; otherwise it must
// be a number that valid() accepts, or the record is an input error naming the field.
template <class Valid>
void read_optional(const Json& rec, const Where& w, const std::string& path, double& target, Valid valid,
                   const char* why) {
  const Json* c = find_field(rec, path);
  if (!c || c->is_null()) return;
  const double value = require_number(rec, path, w);
  if (!valid(value)) throw_field_error(w, path, why);
  target = value;
}
}  // namespace

MatchView read_match(const Json& rec, const Where& w) {
  require_object(rec, "match", w);
  MatchView v;
  v.ok = require_bool(rec, "match.ok", w);
  const Json* conf = find_field(rec, "match.conf");
  if (conf && !conf->is_null()) {
    if (!conf->is_object()) throw_field_error(w, "match.conf", "expected an object");
    v.theta = ConfidenceFunction::from_json(rec, "match.conf.theta", w);
    v.x = ConfidenceFunction::from_json(rec, "match.conf.x", w);
    v.y = ConfidenceFunction::from_json(rec, "match.conf.y", w);
    v.has_conf = true;
  } else if (v.ok) {
    throw_field_error(w, "match.conf", "missing (an ok match must carry its confidence functions)");
  }
  // the grid-line contrast (tilematch with refinement); absent = NaN (untrusted when a params
  // file asks for a contrast)
  for (auto [path, target] : {std::pair{"match.refine.contrast_x", &v.evidence.contrast_x},
                              std::pair{"match.refine.contrast_y", &v.evidence.contrast_y}})
    read_optional(rec, w, path, *target, [](double x) { return x >= 0; }, "must be a non-negative number");
  // the edge polarity (tilematch from camera frames); absent = NaN (not tested)
  for (auto [path, target] : {std::pair{"match.refine.polarity_x", &v.evidence.polarity_x},
                              std::pair{"match.refine.polarity_y", &v.evidence.polarity_y}})
    read_optional(rec, w, path, *target, [](double x) { return x >= -1 && x <= 1; }, "must be a number in [-1, 1]");
  // the fit's standard errors and error correlations (tilematch with refinement); absent = NaN
  // (constant variance, no correlation)
  // (the photometric refinement's instead when it succeeded: its pose is the match's pose)
  const Json* photo_ok = find_field(rec, "match.photometric.ok");
  v.uncertainty.photometric = photo_ok && !photo_ok->is_null() && require_bool(rec, "match.photometric.ok", w);
  const std::string from = v.uncertainty.photometric ? "match.photometric." : "match.refine.";
  // the grout's dip depth per family (the grout-depth balance test), when the refinement succeeded
  if (v.uncertainty.photometric)
    for (auto [path, target] : {std::pair{"match.photometric.depth_x", &v.evidence.depth_x},
                                std::pair{"match.photometric.depth_y", &v.evidence.depth_y}})
      read_optional(rec, w, path, *target, [](double x) { return x >= 0 && std::isfinite(x); },
                    "must be a non-negative number");
  for (auto [name, target] : {std::pair{"sigma_x", &v.uncertainty.x}, std::pair{"sigma_y", &v.uncertainty.y},
                              std::pair{"sigma_theta", &v.uncertainty.theta}})
    read_optional(rec, w, from + name, *target, [](double x) { return x >= 0 && std::isfinite(x); },
                  "must be a non-negative number");
  for (auto [name, target] : {std::pair{"corr_xy", &v.uncertainty.xy}, std::pair{"corr_xtheta", &v.uncertainty.xtheta},
                              std::pair{"corr_ytheta", &v.uncertainty.ytheta}})
    read_optional(rec, w, from + name, *target, [](double x) { return std::abs(x) < 1; }, "must be a correlation in (-1, 1)");
  if (const Json* cov = find_field(rec, "match.prior.cov"); cov && !cov->is_null()) {
    const std::vector<double> c = require_number_array(rec, "match.prior.cov", w);
    if (c.size() != 9) throw_field_error(w, "match.prior.cov", "expected 9 numbers (3x3 row-major)");
    PriorWithCovariance p;
    p.pose = {require_number(rec, "match.prior.x", w), require_number(rec, "match.prior.y", w),
              require_number(rec, "match.prior.theta", w)};
    std::copy(c.begin(), c.end(), p.cov.begin());
    for (size_t i : {0, 4, 8})
      if (p.cov[i] < 0) throw_field_error(w, "match.prior.cov", "a variance (diagonal element) is negative");
    v.prior = p;
  }
  if (v.ok) {
    v.pose.x = require_number(rec, "match.pose.x", w);
    v.pose.y = require_number(rec, "match.pose.y", w);
    v.pose.theta = require_number(rec, "match.pose.theta", w);
  }
  return v;
}

// ---- from a match in memory --------------------------------------------------------------

LineEvidence line_evidence_of(const MatchResult& m) {
  LineEvidence e{m.contrast_x, m.contrast_y, m.polarity_x, m.polarity_y};
  if (m.photometric && m.photometric->ok) e.depth_x = m.photometric->depth_x, e.depth_y = m.photometric->depth_y;
  return e;
}


const FitUncertainty& pose_uncertainty(const MatchResult& m) {
  return m.photometric && m.photometric->ok ? m.photometric->uncertainty : m.uncertainty;
}

MatchView view_of(const MatchResult& m) {
  MatchView v;
  v.ok = m.ok;
  v.has_conf = m.has_conf;
  v.pose = m.pose;
  if (m.has_conf) v.theta = m.conf_theta, v.x = m.conf_x, v.y = m.conf_y;
  v.evidence = line_evidence_of(m);
  v.uncertainty = pose_uncertainty(m);
  if (m.prior_cov) v.prior = PriorWithCovariance{m.prior, *m.prior_cov};
  return v;
}

}  // namespace tileloc
