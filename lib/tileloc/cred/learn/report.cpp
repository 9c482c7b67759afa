#include "tileloc/cred/learn/internal.hpp"

#include <cstdio>

#include "tileloc/core/log.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Dense>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/order_stats.hpp"
#include "tileloc/plot/svg_plot.hpp"

namespace tileloc {

using namespace learn_detail;

namespace learn_detail {
// The labelling tolerances, as both the report and the parameter file's "learned" record them.
Json labels_json(const LabelOptions& l) {
  return Json{{"good_x", l.good_x},
              {"good_y", l.good_y},
              {"good_theta", l.good_theta},
              {"bad_x", num_or_null(l.bad_x)},
              {"bad_y", num_or_null(l.bad_y)},
              {"bad_theta", num_or_null(l.bad_theta)},
              {"errors", l.world_error ? "world" : "mod"}};
}
}  // namespace learn_detail

namespace {
// The confusion table of one axis: trusted or not, by good or bad.
Json confusion_json(const AxisLearnStats& s) {
  return Json{{"trusted_good", s.trusted_good},
              {"trusted_bad", s.trusted_bad},
              {"untrusted_good", s.untrusted_good},
              {"untrusted_bad", s.untrusted_bad}};
}
}  // namespace

Json learn_report(const LearnResult& r, const LearnOptions& opt) {
  Json j;
  j["version"] = kRecordVersion;
  j["samples"] = r.samples;
  j["no_result"] = r.not_ok;
  j["labels"] = labels_json(opt.label);
  j["margin"] = opt.margin;
  j["params"] = r.params.to_json();
  Json axes = Json::object();
  for (int a = 0; a < 3; ++a) {
    const AxisLearnStats& s = r.axes[a];
    Json x;
    x["learn_samples"] = s.learn_samples;
    x["good"] = s.good;
    x["bad"] = s.bad;
    x["confusion"] = confusion_json(s);
    x["marginal"] = Json{{"n", s.marginal}, {"trusted", s.trusted_marginal}, {"untrusted", s.untrusted_marginal}};
    x["trusted_fraction"] =
        r.samples ? double(s.trusted_good + s.trusted_bad + s.trusted_marginal) / double(r.samples) : 0.0;
    x["good_trusted_fraction"] = s.good ? double(s.trusted_good) / double(s.good) : 0.0;
    x["alias_errors"] = s.alias_errors;
    x["separable"] = s.separable;
    x["lost_good"] = s.lost_good;
    x["gated_good"] = s.gated_good;
    x["rms_separates"] = s.rms_separates;
    x["mse_separates"] = s.mse_separates;
    x["good_rms_max"] = num_or_null(s.good_rms_max);
    x["bad_rms_min"] = num_or_null(s.bad_rms_min);
    x["good_mse_max"] = num_or_null(s.good_mse_max);
    x["bad_mse_min"] = num_or_null(s.bad_mse_min);
    x["contrast_used"] = s.contrast_used;
    x["rival_used"] = s.rival_used;
    x["good_rival_max"] = num_or_null(s.good_rival_max);
    x["bad_rival_min"] = num_or_null(s.bad_rival_min);
    x["good_contrast_min"] = num_or_null(s.good_contrast_min);
    x["bad_contrast_max"] = num_or_null(s.bad_contrast_max);
    x["polarity_used"] = s.polarity_used;
    x["good_polarity_min"] = num_or_null(s.good_polarity_min);
    x["bad_polarity_max"] = num_or_null(s.bad_polarity_max);
    x["error"] = Json{{"n", s.variance_samples},
                      {"mean", num_or_null(s.err_mean)},
                      {"std", num_or_null(s.err_std)},
                      {"rms", num_or_null(s.err_rms)}};
    const AxisCredibilityParams& p = axis_params(r.params, a);
    x["variance"] = p.variance;
    x["variance_estimated"] = s.variance_estimated;
    x["variance_scale"] = p.variance_scale;
    x["variance_sigma_exponent"] = p.variance_sigma_exponent;
    x["variance_contrast_exponent"] = p.variance_contrast_exponent;
    x["variance_photometric_factor"] = p.variance_photometric_factor;
    x["sigma_rms"] = num_or_null(s.sigma_rms);
    x["notes"] = s.notes;
    axes[kCredAxisNames[a]] = x;
  }
  j["axes"] = axes;
  j["gated"] = r.gated;
  j["depth"] = Json{{"learned", r.depth.learned},
                    {"depth_min", r.params.depth_min},
                    {"fraction", opt.depth_fraction},
                    {"good_samples", r.depth.good_samples},
                    {"good_median", num_or_null(r.depth.good_median)},
                    {"good_min", num_or_null(r.depth.good_min)},
                    {"good_below", r.depth.good_below},
                    {"bad_samples", r.depth.bad_samples},
                    {"bad_below", r.depth.bad_below}};
  Json tr;
  tr["samples"] = r.tracked_samples;
  tr["min_samples"] = opt.min_tracked_samples;
  tr["learned"] = r.tracked_learned;
  tr["loosened"] = r.tracked_loosened;
  if (r.tracked_learned) {
    Json ta = Json::object();
    for (int a = 0; a < 3; ++a) {
      const AxisLearnStats& s = r.tracked_axes[a];
      const AxisThresholds& t = (*r.params.tracked)[static_cast<size_t>(a)];
      Json x = to_json(t);
      x["learn_samples"] = s.learn_samples;
      x["good"] = s.good;
      x["bad"] = s.bad;
      x["left_to_gate"] = r.left_to_gate[static_cast<size_t>(a)];
      x["lost_good"] = s.lost_good;
      x["gated_good"] = s.gated_good;
      x["confusion"] = confusion_json(s);
      x["notes"] = s.notes;
      ta[kCredAxisNames[a]] = x;
    }
    tr["axes"] = ta;
  }
  j["tracked"] = tr;
  return j;
}

Json learned_params_json(const LearnResult& r, const LearnOptions& opt) {
  Json j = r.params.to_json();
  Json l;
  l["samples"] = r.samples;
  l["no_result"] = r.not_ok;
  l["labels"] = labels_json(opt.label);
  l["margin"] = opt.margin;
  Json conf = Json::object();
  for (int a = 0; a < 3; ++a) {
    const AxisLearnStats& s = r.axes[a];
    Json c = confusion_json(s);
    c["trusted_marginal"] = s.trusted_marginal;
    c["untrusted_marginal"] = s.untrusted_marginal;
    c["separable"] = s.separable;
    conf[kCredAxisNames[a]] = c;
  }
  l["confusion"] = conf;
  l["gated"] = r.gated;
  l["depth"] = Json{{"learned", r.depth.learned},
                    {"fraction", opt.depth_fraction},
                    {"good_samples", r.depth.good_samples},
                    {"good_median", num_or_null(r.depth.good_median)},
                    {"bad_below", r.depth.bad_below}};
  if (r.tracked_learned) {
    Json t = Json::object();
    for (int a = 0; a < 3; ++a) {
      const AxisLearnStats& s = r.tracked_axes[a];
      Json c = confusion_json(s);
      c["left_to_gate"] = r.left_to_gate[static_cast<size_t>(a)];
      t[kCredAxisNames[a]] = c;
    }
    l["tracked"] = Json{{"samples", r.tracked_samples}, {"confusion", t}};
  }
  j["learned"] = l;
  return j;
}

void log_learn_summary(const LearnResult& r) {
  log_info("learned on " + std::to_string(r.samples) + " measurements (" + std::to_string(r.not_ok) +
           " without a result)");
  log_info(
      "axis   rms_max    mse_max      contrast_min rival_max  variance     var_scale  var_p  var_q  var_f  trusted good/bad  "
      "untrusted good/bad");
  for (int a = 0; a < 3; ++a) {
    const AxisLearnStats& s = r.axes[a];
    const AxisCredibilityParams& p = a == kAxisX ? r.params.x : a == kAxisY ? r.params.y : r.params.theta;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%-6s %-10.4g %-12.4g %-12.4g %-10.4g %-12.4g %-10.4g %-6.3g %-6.3g %-6.3g %6zu/%-6zu        %6zu/%-6zu",
                  kCredAxisNames[a], p.rms_max, p.mse_max, p.contrast_min, p.rival_max, p.variance, p.variance_scale,
                  p.variance_sigma_exponent, p.variance_contrast_exponent, p.variance_photometric_factor, s.trusted_good,
                  s.trusted_bad, s.untrusted_good, s.untrusted_bad);
    log_info(buf);
    for (const auto& n : s.notes) {
      if (n.rfind("good and bad overlap", 0) == 0 || n.rfind("no good", 0) == 0)
        log_warn(std::string(kCredAxisNames[a]) + ": " + n);
      else
        log_info(std::string(kCredAxisNames[a]) + ": " + n);
    }
  }
  {
    const DepthLearnStats& d = r.depth;
    char buf[256];
    if (d.learned)
      std::snprintf(buf, sizeof buf,
                    "grout depth: depth_min %.3g from %zu good depths (median %.3g, shallowest %.3g; %zu below); %zu "
                    "of %zu bad axes with a depth lie below it",
                    r.params.depth_min, d.good_samples, d.good_median, d.good_min, d.good_below, d.bad_below,
                    d.bad_samples);
    else
      std::snprintf(buf, sizeof buf, "grout depth: depth_min %.3g kept (%zu good depths)", r.params.depth_min,
                    d.good_samples);
    log_info(buf);
    if (d.learned && 20 * d.good_below > d.good_samples)
      log_warn("grout depth: " + std::to_string(d.good_below) + " of " + std::to_string(d.good_samples) +
               " good depths lie below depth_min: the floor's grout depth varies more than --depth-fraction allows");
  }
  if (!r.tracked_learned) {
    if (r.tracked_samples > 0)
      log_info("tracked: " + std::to_string(r.tracked_samples) +
               " tracked measurements, too few for thresholds of their own (--min-tracked)");
    return;
  }
  char head[160];
  std::snprintf(head, sizeof head, "tracked thresholds, learned on the %zu tracked measurements (prior gate %g, %zu gated%s):",
                r.tracked_samples, r.params.prior_gate, r.gated,
                r.tracked_loosened ? "; none tighter than the axis's own" : "");
  log_info(head);
  log_info("axis   rms_max    mse_max      contrast_min rival_max  left to the gate  trusted good/bad  untrusted good/bad");
  for (int a = 0; a < 3; ++a) {
    const AxisLearnStats& s = r.tracked_axes[a];
    const AxisThresholds& t = (*r.params.tracked)[static_cast<size_t>(a)];
    char buf[256];
    std::snprintf(buf, sizeof buf, "%-6s %-10.4g %-12.4g %-12.4g %-10.4g %6zu            %6zu/%-6zu        %6zu/%-6zu",
                  kCredAxisNames[a], t.rms_max, t.mse_max, t.contrast_min, t.rival_max,
                  r.left_to_gate[static_cast<size_t>(a)], s.trusted_good, s.trusted_bad, s.untrusted_good,
                  s.untrusted_bad);
    log_info(buf);
    for (const auto& n : s.notes) log_info(std::string(kCredAxisNames[a]) + ": " + n);
  }
}

}  // namespace tileloc
