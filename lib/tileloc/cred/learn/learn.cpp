#include "tileloc/cred/learn/internal.hpp"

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

namespace {

// The threshold search of the three axes, each over the samples with use[axis][i], leaving out
// the bad samples of an axis with skip_bad[axis][i]: theta first, then x and y on the samples
// whose theta passes (they need it anyway): the theta being learned where use[theta][i],
// theta_otherwise elsewhere. The rival of a sample is the one over the whole period where
// full_rival[axis][i] (a sample whose axis the tracked thresholds will score: the axes' own
// thresholds learn from it as from an untracked one), else the one tilecred looks for. Writes the
// thresholds into params and the search's findings into stats.
void search_thresholds(const std::vector<CredSample>& samples, const std::array<std::vector<bool>, 3>& use,
                       const std::array<std::vector<bool>, 3>& skip_bad,
                       const std::array<std::vector<bool>, 3>& full_rival, const LearnOptions& opt,
                       CredibilityParams& params, std::array<AxisLearnStats, 3>& stats,
                       const AxisCredibilityParams& theta_otherwise) {
  std::vector<bool> theta_trusted(samples.size(), false);
  for (int a : {kAxisTheta, kAxisX, kAxisY}) {
    AxisLearnStats& st = stats[a];
    std::vector<double> r, m, k, q, pv;
    std::vector<bool> g;
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& s = samples[i];
      if (!s.ok || !use[a][i]) continue;
      if (a != kAxisTheta && !theta_trusted[i]) continue;
      if (!s.good[a] && !s.bad[a]) continue;  // marginal
      if (s.bad[a] && skip_bad[a][i]) continue;  // left to the prior gate
      r.push_back(s.rms[a]);
      m.push_back(s.mse[a]);
      k.push_back(opt.use_contrast ? s.contrast[a] : kNaN);
      q.push_back(opt.use_rival ? (full_rival[a][i] ? s.rival_full[a] : s.rival[a]) : kNaN);
      pv.push_back(opt.use_polarity ? s.polarity[a] : kNaN);
      g.push_back(s.good[a]);
    }
    st.learn_samples = r.size();
    st.learn_good = static_cast<size_t>(std::count(g.begin(), g.end(), true));
    // without contrasts and rivals (all NaN) this is the two-threshold search
    const ThresholdChoice c = choose_thresholds(r, m, k, q, pv, g, opt.margin, opt.polarity_quantile);
    AxisCredibilityParams& p = axis_params(params, a);
    p.rms_max = c.rms_max;
    p.mse_max = c.mse_max;
    p.contrast_min = c.contrast_min;
    p.rival_max = c.rival_max;
    p.polarity_min = c.polarity_min;
    st.contrast_used = c.contrast_min > 0;
    st.rival_used = c.rival_max < 1;
    st.polarity_used = c.polarity_min > -1;
    st.lost_good = c.lost_good;
    // single-function separability on the learn set
    double grm = -kInf, brm = kInf, gmm = -kInf, bmm = kInf, gkm = kInf, bkm = -kInf, gqm = -kInf, bqm = kInf;
    double gpm = kInf, bpm = -kInf;
    size_t ng = 0, nb = 0;
    for (size_t i = 0; i < r.size(); ++i) {
      if (g[i]) {
        ++ng;
        grm = std::max(grm, r[i]);
        gmm = std::max(gmm, m[i]);
        if (std::isfinite(k[i])) gkm = std::min(gkm, k[i]);
        if (std::isfinite(q[i])) gqm = std::max(gqm, q[i]);
        if (std::isfinite(pv[i])) gpm = std::min(gpm, pv[i]);
      } else {
        ++nb;
        brm = std::min(brm, r[i]);
        bmm = std::min(bmm, m[i]);
        if (std::isfinite(k[i])) bkm = std::max(bkm, k[i]);
        if (std::isfinite(q[i])) bqm = std::min(bqm, q[i]);
        if (std::isfinite(pv[i])) bpm = std::max(bpm, pv[i]);
      }
    }
    st.good_polarity_min = std::isfinite(gpm) ? gpm : kNaN;
    st.bad_polarity_max = std::isfinite(bpm) ? bpm : kNaN;
    st.good_rival_max = std::isfinite(gqm) ? gqm : kNaN;
    st.bad_rival_min = std::isfinite(bqm) ? bqm : kNaN;
    st.good_contrast_min = std::isfinite(gkm) ? gkm : kNaN;
    st.bad_contrast_max = std::isfinite(bkm) ? bkm : kNaN;
    st.good_rms_max = ng ? grm : kNaN;
    st.good_mse_max = ng ? gmm : kNaN;
    st.bad_rms_min = nb ? brm : kNaN;
    st.bad_mse_min = nb ? bmm : kNaN;
    st.rms_separates = ng && nb && grm < brm;
    st.mse_separates = ng && nb && gmm < bmm;
    st.separable = ng && c.lost_good == 0;
    if (a == kAxisTheta)
      for (size_t i = 0; i < samples.size(); ++i)
        theta_trusted[i] = samples[i].ok && passes_thresholds(samples[i].rms[a], samples[i].mse[a],
                                                              samples[i].contrast[a], samples[i].rival[a],
                                                              samples[i].polarity[a], use[a][i] ? p : theta_otherwise);
  }
}

const std::array<double, 9>* prior_cov(const CredSample& s) { return s.prior ? &s.prior->cov : nullptr; }

// The learned thresholds applied (the tracked ones to the tracked samples), the variances
// fitted to the good and marginal trusted samples, the prior gate, and the confusion.
void assess_learned(const std::vector<CredSample>& samples, const LearnOptions& opt, LearnResult& res) {
  res.assessed.resize(samples.size());
  const double tol[3] = {opt.label.good_x, opt.label.good_y, opt.label.good_theta};
  std::array<std::vector<double>, 3> errs, sigmas, contrasts;
  std::array<std::vector<char>, 3> photometric;
  for (size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    CredibilityResult& cr = res.assessed[i];
    const CredibilityParams applied = res.params.for_match(prior_cov(s));
    for (int a = 0; a < 3; ++a) {
      AxisCredibility& ac = axis_result(cr, a);
      ac.rms = s.rms[a];
      ac.mse = s.mse[a];
      ac.contrast = s.contrast[a];
      ac.rival = s.rival[a];
      ac.polarity = s.polarity[a];
    }
    // the rule tilecred applies, grout-depth tests included (the thresholds are searched without
    // those, so they do not lean on them)
    apply_trust_rule(cr, s.depth_evidence(), applied, s.ok);
    cr.correlation = s.correlation;
    for (int a = 0; a < 3; ++a) {
      const bool marginal = !s.good[a] && !s.bad[a];
      if (s.ok && axis_result(cr, a).trusted && (s.good[a] || marginal))
        errs[a].push_back(s.err[a]), sigmas[a].push_back(s.sigma[a]), contrasts[a].push_back(s.contrast[a]),
            photometric[a].push_back(s.photometric);
    }
  }
  for (int a = 0; a < 3; ++a) {
    AxisLearnStats& st = res.axes[a];
    AxisCredibilityParams& p = axis_params(res.params, a);
    const auto& e = errs[a];
    st.variance_samples = e.size();
    if (!e.empty()) {
      double sum = 0, sq = 0;
      for (double v : e) sum += v, sq += v * v;
      const double n = static_cast<double>(e.size());
      st.err_mean = sum / n;
      st.err_rms = std::sqrt(sq / n);
      st.err_std = e.size() > 1 ? std::sqrt(std::max(0.0, (sq - n * st.err_mean * st.err_mean) / (n - 1))) : 0.0;
    } else {
      st.err_mean = st.err_std = st.err_rms = kNaN;
    }
    if (e.size() >= std::max<size_t>(opt.min_variance_samples, 1) && st.err_rms > 0) {
      p.variance = st.err_rms * st.err_rms;
      st.variance_estimated = true;
    }
    // The variance model over the fit's own sigma (and the axis's contrast): see
    // fit_variance_model(). Only when every one of the measurements carries a sigma.
    p.variance_scale = 0;
    p.variance_sigma_exponent = 2;
    p.variance_contrast_exponent = 0;
    p.variance_photometric_factor = 1;
    const auto& sg = sigmas[a];
    const bool all_sigmas =
        !sg.empty() && std::all_of(sg.begin(), sg.end(), [](double v) { return std::isfinite(v) && v > 0; });
    if (opt.scaled_variance && st.variance_estimated && all_sigmas) {
      const VarianceModel m = fit_variance_model(e, sg, contrasts[a], photometric[a], opt.fit_variance_exponents);
      p.variance_scale = m.scale;
      p.variance_sigma_exponent = m.sigma_exponent;
      p.variance_contrast_exponent = m.contrast_exponent;
      p.variance_photometric_factor = m.photometric_factor;
      if (!m.note.empty()) st.notes.push_back(m.note);
      st.sigma_rms = m.sigma_rms;
    }
    for (size_t i = 0; i < samples.size(); ++i) {
      AxisCredibility& ac = axis_result(res.assessed[i], a);
      if (ac.trusted) {
        const double v = trusted_variance(p, samples[i].sigma[a], samples[i].contrast[a], samples[i].photometric);
        ac.trusted = std::isfinite(v);
        if (ac.trusted) ac.variance = v; else ac.variance.reset();
      }
    }
  }
  // the prior gate (it needs the assigned variances), then the confusion of what is trusted
  res.gated = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    CredibilityResult& cr = res.assessed[i];
    // the axes tested against the tracked thresholds (tracked_axes counts these)
    std::array<bool, 3> tracked_axis{};
    if (s.ok) tracked_axis = res.params.tracked_thresholds_apply(prior_cov(s));
    if (s.ok && s.prior) {
      const CredibilityResult before = cr;
      apply_prior_gate(cr, Pose2{s.est[0], s.est[1], s.est[2]}, *s.prior, res.params);
      res.gated += cr.prior_gated;
      if (cr.prior_gated)
        for (int a = 0; a < 3; ++a) {
          if (!axis_result(before, a).trusted || !s.good[a]) continue;
          ++res.axes[a].gated_good;
          if (tracked_axis[static_cast<size_t>(a)]) ++res.tracked_axes[a].gated_good;
        }
    }
    for (int a = 0; a < 3; ++a) {
      for (AxisLearnStats* st : {&res.axes[a], tracked_axis[static_cast<size_t>(a)] ? &res.tracked_axes[a] : nullptr}) {
        if (!st) continue;
        const bool t = axis_result(cr, a).trusted;
        ++st->samples;
        if (!s.ok) continue;
        const bool marginal = !s.good[a] && !s.bad[a];
        (s.good[a] ? st->good : s.bad[a] ? st->bad : st->marginal)++;
        if (t && s.good[a]) ++st->trusted_good;
        if (t && s.bad[a]) ++st->trusted_bad;
        if (t && marginal) ++st->trusted_marginal;
        if (!t && s.good[a]) ++st->untrusted_good;
        if (!t && s.bad[a]) ++st->untrusted_bad;
        if (!t && marginal) ++st->untrusted_marginal;
        if (t && s.good[a] && !opt.label.world_error && std::abs(s.world_err[a]) > tol[a]) ++st->alias_errors;
      }
    }
  }
  for (int a = 0; a < 3; ++a) {
    AxisLearnStats& st = res.axes[a];
    AxisCredibilityParams& p = axis_params(res.params, a);
    const auto& e = errs[a];
    const auto& sg = sigmas[a];
    const bool all_sigmas =
        !sg.empty() && std::all_of(sg.begin(), sg.end(), [](double v) { return std::isfinite(v) && v > 0; });
    // findings
    const std::string name = kCredAxisNames[a];
    if (st.good == 0) st.notes.push_back("no good measurements: nothing will be trusted on " + name);
    if (st.bad == 0)
      st.notes.push_back("no bad measurements: the thresholds are extrapolated from the good ones (margin " +
                         fmt(opt.margin) + ") and were not tested against any failure");
    if (st.lost_good > 0)
      st.notes.push_back("good and bad overlap: " + std::to_string(st.lost_good) + " of " +
                         std::to_string(st.learn_good) +
                         " good measurements cannot be trusted without trusting a bad one");
    if (st.good && st.bad && !st.rms_separates && !st.mse_separates && st.lost_good == 0)
      st.notes.push_back("neither rms nor mse alone separates good from bad, but the pair of thresholds does");
    const size_t by_tests = st.untrusted_good - std::min(st.untrusted_good, st.gated_good);
    if (a != kAxisTheta && by_tests > st.lost_good)
      st.notes.push_back(std::to_string(by_tests - st.lost_good) + " good measurements are untrusted because their theta is");
    if (st.gated_good > 0)
      st.notes.push_back(std::to_string(st.gated_good) +
                         " good measurements passed the thresholds but lay too far from their prior (the prior gate)");
    if (opt.scaled_variance && st.variance_estimated && !all_sigmas)
      st.notes.push_back("some good trusted measurements carry no fit sigma (match.refine.sigma_*): the variance "
                         "stays constant");
    if (!st.variance_estimated && !e.empty() && e.size() >= opt.min_variance_samples)
      st.notes.push_back("the good trusted measurements have no error at all; kept the variance " + fmt(p.variance));
    else if (!st.variance_estimated)
      st.notes.push_back("too few good trusted measurements (" + std::to_string(e.size()) +
                         ") to estimate the variance; kept " + fmt(p.variance));
    if (st.alias_errors)
      st.notes.push_back(std::to_string(st.alias_errors) +
                         " trusted measurements are right modulo the tile but wrong in the world (alias "
                         "resolution against the prior, which the credibility test cannot see)");
  }
}

// depth_min from the good measurements' grout depths (LearnOptions::depth_fraction), and how
// the bad ones lie against it.
void learn_depth_min(const std::vector<CredSample>& samples, const LearnOptions& opt, LearnResult& res) {
  if (!(opt.depth_fraction >= 0 && opt.depth_fraction <= 1)) throw UsageError("--depth-fraction: must be in [0, 1]");
  DepthLearnStats& st = res.depth;
  std::vector<double> good;
  for (const CredSample& s : samples) {
    if (!s.ok) continue;
    for (size_t a = 0; a < 2; ++a)
      if (s.good[a] && s.depth[a] > 0 && std::isfinite(s.depth[a])) good.push_back(s.depth[a]);
  }
  st.good_samples = good.size();
  if (!good.empty()) {
    st.good_min = *std::min_element(good.begin(), good.end());
    st.good_median = median(good);
  }
  if (opt.depth_fraction > 0 && good.size() >= std::max<size_t>(opt.min_depth_samples, 1)) {
    res.params.depth_min = opt.depth_fraction * st.good_median;
    st.learned = true;
  }
  if (res.params.depth_min > 0)
    st.good_below = static_cast<size_t>(std::count_if(good.begin(), good.end(), [&](double d) { return d < res.params.depth_min; }));
  for (const CredSample& s : samples) {
    if (!s.ok) continue;
    const std::array<double, 3> d = s.depth_evidence().axis_depths();
    for (size_t a = 0; a < 3; ++a) {
      if (!s.bad[a] || std::isnan(d[a])) continue;
      ++st.bad_samples;
      st.bad_below += res.params.depth_min > 0 && d[a] < res.params.depth_min;
    }
  }
}

}  // namespace

LearnResult learn_credibility(const std::vector<CredSample>& samples, const LearnOptions& opt) {
  if (!(opt.margin >= 0 && opt.margin < 1)) throw UsageError("--margin: must be in [0, 1)");
  LearnResult res;
  res.params = opt.base;
  res.params.tracked.reset();
  // The tracked thresholds hold while the prior is tight enough that the gate rejects an error of
  // the bad tolerance: its standard deviations at most the tolerance over the gate (no gate: none
  // is tight). The tracked samples are the ones with such a prior.
  const auto bad_tolerance = [](double bad, double good) { return std::isfinite(bad) ? std::max(bad, good) : good; };
  const double gate = res.params.prior_gate;
  res.params.tracked_position_std_max =
      gate > 0 ? std::min(bad_tolerance(opt.label.bad_x, opt.label.good_x), bad_tolerance(opt.label.bad_y, opt.label.good_y)) / gate
               : 0.0;
  res.params.tracked_heading_std_max = gate > 0 ? bad_tolerance(opt.label.bad_theta, opt.label.good_theta) / gate : 0.0;
  res.samples = samples.size();
  const size_t n = samples.size();
  // per axis, per sample
  const auto axis_flags = [n](bool v) {
    return std::array<std::vector<bool>, 3>{std::vector<bool>(n, v), std::vector<bool>(n, v), std::vector<bool>(n, v)};
  };
  const std::array<std::vector<bool>, 3> use_all = axis_flags(true), skip_none = axis_flags(false);
  std::array<std::vector<bool>, 3> use_tracked = axis_flags(false);
  for (size_t i = 0; i < n; ++i) {
    if (!samples[i].ok) ++res.not_ok;
    if (!(samples[i].ok && samples[i].prior && gate > 0)) continue;
    const std::array<bool, 3> tight = res.params.tight_prior(samples[i].prior->cov);
    for (size_t a = 0; a < 3; ++a) use_tracked[a][i] = tight[a];
    res.tracked_samples += tight[0] || tight[1] || tight[2];
  }
  const bool learn_tracked = opt.learn_tracked && res.tracked_samples >= std::max<size_t>(opt.min_tracked_samples, 1);
  // The axes' own thresholds, learned on every sample. A tracked sample that the tracked
  // thresholds will score counts with the rival over the whole period, as an untracked one: its
  // bad measurements are what keep the own thresholds safe on untracked matches. Without tracked
  // thresholds every sample counts as tilecred will score it.
  search_thresholds(samples, use_all, skip_none, learn_tracked ? use_tracked : skip_none, opt, res.params, res.axes,
                    res.params.theta);
  learn_depth_min(samples, opt, res);
  if (!learn_tracked) {
    assess_learned(samples, opt, res);
    return res;
  }
  // Tracked thresholds: the search on the tracked samples, every bad one left to the prior gate
  // at first; a bad one that the gate then lets through (trusted with the learned thresholds and
  // variances) constrains the next search. Each round puts at least one bad back, so this ends,
  // and it ends with no bad tracked sample trusted.
  res.tracked_learned = true;
  std::array<std::vector<bool>, 3> skip = skip_none;
  for (int a = 0; a < 3; ++a)
    for (size_t i = 0; i < n; ++i) skip[a][i] = use_tracked[a][i] && samples[i].bad[a];
  const LearnResult searched = res;
  std::array<AxisLearnStats, 3> tracked_search;
  while (true) {
    res = searched;
    CredibilityParams tp = res.params;
    search_thresholds(samples, use_tracked, skip, skip_none, opt, tp, res.tracked_axes, res.params.theta);
    // an axis with no good tracked sample to learn from keeps its own thresholds
    for (int a = 0; a < 3; ++a)
      if (res.tracked_axes[a].learn_good == 0) set_thresholds(axis_params(tp, a), thresholds_of(axis_params(res.params, a)));
    tracked_search = res.tracked_axes;
    res.params.tracked = std::array<AxisThresholds, 3>{thresholds_of(tp.x), thresholds_of(tp.y), thresholds_of(tp.theta)};
    assess_learned(samples, opt, res);
    bool put_back = false;
    for (int a = 0; a < 3; ++a)
      for (size_t i = 0; i < n; ++i)
        if (skip[a][i] && axis_result(res.assessed[i], a).trusted) skip[a][i] = false, put_back = true;
    if (!put_back) break;
  }
  // A tracked match faces every test an untracked one does, and the gate besides, so its
  // thresholds need not be tighter than the axes' own (which were tested against every bad
  // measurement, tracked or not): few tracked measurements with no failure among them give
  // thresholds extrapolated from a narrow set of goods. The looser of the two, threshold by
  // threshold, is kept when it trusts no bad measurement either.
  {
    LearnResult loose = searched;
    loose.tracked_axes = tracked_search;
    loose.params.tracked = res.params.tracked;
    const AxisCredibilityParams* own[3] = {&res.params.x, &res.params.y, &res.params.theta};
    bool looser = false;
    for (size_t a = 0; a < 3; ++a) {
      AxisThresholds& t = (*loose.params.tracked)[a];
      const AxisThresholds o = thresholds_of(*own[a]);
      const AxisThresholds before = t;
      t.rms_max = std::max(t.rms_max, o.rms_max);
      t.mse_max = std::max(t.mse_max, o.mse_max);
      t.contrast_min = std::min(t.contrast_min, o.contrast_min);
      t.rival_max = std::max(t.rival_max, o.rival_max);
      t.polarity_min = std::min(t.polarity_min, o.polarity_min);
      looser |= t.rms_max != before.rms_max || t.mse_max != before.mse_max || t.contrast_min != before.contrast_min ||
                t.rival_max != before.rival_max || t.polarity_min != before.polarity_min;
    }
    if (looser) {
      assess_learned(samples, opt, loose);
      bool safe = true;
      for (int a = 0; a < 3; ++a) safe &= loose.axes[a].trusted_bad == 0;
      if (safe) {
        res = std::move(loose);
        res.tracked_loosened = true;
      }
    }
  }
  for (int a = 0; a < 3; ++a) {
    res.left_to_gate[a] = static_cast<size_t>(std::count(skip[a].begin(), skip[a].end(), true));
    AxisLearnStats& st = res.tracked_axes[a];
    const std::string name = kCredAxisNames[a];
    if (st.learn_samples > st.learn_good && st.lost_good > 0)
      st.notes.push_back("tracked: good and bad overlap: " + std::to_string(st.lost_good) + " of " +
                         std::to_string(st.learn_good) + " good measurements cannot be trusted without trusting a bad one");
    if (st.learn_samples == st.learn_good)
      st.notes.push_back("tracked: no bad measurement constrains the tracked " + name + " thresholds (" +
                         std::to_string(res.left_to_gate[a]) +
                         " left to the prior gate): they are extrapolated from the good ones (margin " + fmt(opt.margin) +
                         "), and the gate is what rejects a failure near the prior");
  }
  return res;
}

}  // namespace tileloc
