#include "tileloc/cred/learn.hpp"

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

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
Json num_or_null(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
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
}  // namespace

// ---- apply -------------------------------------------------------------------------------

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

CredibilityResult assess_match(const MatchView& m, const CredibilityParams& p) {
  if (!m.has_conf) return untrusted_credibility();
  CredibilityResult r = assess_against_prior(m.theta, m.x, m.y, m.evidence, m.uncertainty, p, m.prior,
                                             m.ok ? &m.pose : nullptr);
  if (!m.ok)
    for (AxisCredibility* a : {&r.x, &r.y, &r.theta}) {
      a->trusted = false;
      a->variance.reset();
    }
  return r;
}

CredibilityResult add_cred(Json& rec, const Where& w, const CredibilityParams& p) {
  const MatchView m = read_match(rec, w);
  CredibilityResult r = assess_match(m, p);
  rec["cred"] = to_json(r);
  return r;
}

// ---- samples -----------------------------------------------------------------------------

CredSample make_sample(const Json& rec, const Where& w, const Pose2& truth, const LabelOptions& opt,
                       const CredibilityParams& scoring) {
  const MatchView m = read_match(rec, w);
  CredSample s;
  s.where = w;
  if (const Json* f = find_field(rec, "frame"); f && f->is_number_integer()) s.frame = f->get<long long>();
  s.ok = m.ok && m.has_conf;
  s.truth = {truth.x, truth.y, truth.theta};
  s.rms.fill(kNaN);
  s.mse.fill(kNaN);
  s.contrast = {m.evidence.contrast_x, m.evidence.contrast_y, m.evidence.contrast_theta()};
  s.polarity = oriented_polarity(m.evidence, scoring.grout);
  s.rival.fill(kNaN);
  s.rival_full.fill(kNaN);
  s.sigma = {m.uncertainty.x, m.uncertainty.y, m.uncertainty.theta};
  s.photometric = m.uncertainty.photometric;
  s.depth = {m.evidence.depth_x, m.evidence.depth_y};
  if (std::isfinite(m.uncertainty.xy) && std::isfinite(m.uncertainty.xtheta) && std::isfinite(m.uncertainty.ytheta))
    s.correlation = std::array<double, 3>{m.uncertainty.xy, m.uncertainty.xtheta, m.uncertainty.ytheta};
  s.prior = m.prior;
  s.est.fill(kNaN);
  s.err.fill(kNaN);
  s.world_err.fill(kNaN);
  s.good.fill(false);
  s.bad.fill(false);
  if (m.has_conf) {
    const ConfidenceFunction* fs[3] = {&m.x, &m.y, &m.theta};
    const AxisCredibilityParams* ps[3] = {&scoring.x, &scoring.y, &scoring.theta};
    // the rivals as assess_match() looks for them (within the prior's reach when it has a covariance)
    const std::array<double, 3> window = rival_windows(m.prior ? &m.prior->cov : nullptr, m.uncertainty, scoring.prior_gate);
    for (int a = 0; a < 3; ++a) {
      const AxisCredibility ac = assess_axis(*fs[a], s.contrast[a], *ps[a], window[a]);
      s.rms[a] = ac.rms;
      s.mse[a] = ac.mse;
      s.rival[a] = ac.rival;
      s.rival_full[a] = std::isinf(window[a]) ? ac.rival : assess_axis(*fs[a], s.contrast[a], *ps[a]).rival;
    }
  }
  if (!s.ok) return s;
  s.est = {m.pose.x, m.pose.y, m.pose.theta};
  s.world_err = {m.pose.x - truth.x, m.pose.y - truth.y, angle_diff(m.pose.theta, truth.theta)};
  if (opt.world_error) {
    s.err = s.world_err;
  } else {
    const double sym = opt.grid.square() ? 0.5 * kPi : kPi;
    s.err = {cyclic_diff(m.pose.x, truth.x, opt.grid.period_x), cyclic_diff(m.pose.y, truth.y, opt.grid.period_y),
             cyclic_diff(m.pose.theta, truth.theta, sym)};
  }
  const double tol[3] = {opt.good_x, opt.good_y, opt.good_theta};
  const double bad[3] = {opt.bad_x, opt.bad_y, opt.bad_theta};
  for (int a = 0; a < 3; ++a) {
    s.good[a] = std::abs(s.err[a]) <= tol[a];
    s.bad[a] = std::abs(s.err[a]) > (std::isfinite(bad[a]) ? std::max(bad[a], tol[a]) : tol[a]);
  }
  return s;
}

// ---- threshold search --------------------------------------------------------------------

ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<bool>& good, double margin) {
  struct P {
    double r, m;
  };
  std::vector<P> G, B;
  for (size_t i = 0; i < rms.size(); ++i) {
    if (!std::isfinite(rms[i]) || !std::isfinite(mse[i])) continue;
    (good[i] ? G : B).push_back({rms[i], mse[i]});
  }
  ThresholdChoice c;
  if (G.empty()) return c;  // nothing to trust: 0, 0
  auto by_r = [](const P& a, const P& b) { return a.r < b.r || (a.r == b.r && a.m < b.m); };
  std::sort(G.begin(), G.end(), by_r);
  std::sort(B.begin(), B.end(), by_r);
  // sweep R over the goods' rms values; M = the smallest mse among bads with rms <= R
  size_t best = 0;
  double bestR = -1, bestM = kInf;
  size_t bi = 0;
  double mbad = kInf;
  for (size_t gi = 0; gi < G.size(); ++gi) {
    const double R = G[gi].r;
    if (gi + 1 < G.size() && G[gi + 1].r == R) continue;  // evaluate each distinct R once
    while (bi < B.size() && B[bi].r <= R) mbad = std::min(mbad, B[bi++].m);
    size_t count = 0;
    for (size_t k = 0; k <= gi; ++k)
      if (G[k].m < mbad) ++count;
    if (count > best) {
      best = count;
      bestR = R;
      bestM = mbad;
    }
  }
  if (best == 0) return c;
  // the trusted set's extent
  double Rg = 0, Mg = 0;
  for (const P& g : G)
    if (g.r <= bestR && g.m < bestM) Rg = std::max(Rg, g.r), Mg = std::max(Mg, g.m);
  // Each threshold moves from the trusted goods' extreme into the gap towards the next bad value
  // above it (any bad). Safe: a bad with rms <= R' < Rb has rms <= Rg, so its mse >= bestM > Mg,
  // and every bad mse above Mg is >= Mb > M'.
  double Rb = kInf, Mb = kInf;
  for (const P& b : B) {
    if (b.r > Rg) Rb = std::min(Rb, b.r);
    if (b.m > Mg) Mb = std::min(Mb, b.m);
  }
  // no bad above: the RMS gap ends halfway to a flat function (1), the MSE gap at 4 x Mg
  double R = std::isfinite(Rb) ? Rg + margin * (Rb - Rg) : Rg + margin * 0.5 * std::max(0.0, 1.0 - Rg);
  if (std::isfinite(Rb) && !(R < Rb)) R = Rg;
  double M;
  if (std::isfinite(Mb))
    M = Mg > 0 ? Mg * std::pow(Mb / Mg, margin) : margin * Mb;
  else
    M = Mg > 0 ? Mg * std::pow(4.0, margin) : 0.0;
  if (std::isfinite(Mb) && !(M < Mb)) M = Mg;
  c.rms_max = R;
  c.mse_max = M;
  for (const P& g : G)
    if (g.r <= R && g.m <= M) ++c.trusted_good;
  c.lost_good = G.size() - c.trusted_good;
  return c;
}

ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<double>& contrast, const std::vector<double>& rival,
                                  const std::vector<bool>& good, double margin) {
  return choose_thresholds(rms, mse, contrast, rival, {}, good, margin);
}

ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<double>& contrast, const std::vector<double>& rival,
                                  const std::vector<double>& polarity, const std::vector<bool>& good, double margin,
                                  double polarity_quantile) {
  const size_t n = rms.size();
  auto con = [&](size_t i) { return i < contrast.size() && std::isfinite(contrast[i]) ? contrast[i] : 0.0; };
  auto riv = [&](size_t i) { return i < rival.size() && std::isfinite(rival[i]) ? rival[i] : 1.0; };
  // a NaN polarity passes every bound, as when the thresholds are applied
  auto pol = [&](size_t i) { return i < polarity.size() && std::isfinite(polarity[i]) ? polarity[i] : 1.0; };
  auto within = [&](size_t i, double cmin, double qmax, double pmin) {
    return con(i) >= cmin && riv(i) <= qmax && pol(i) >= pmin;
  };
  auto subset = [&](double cmin, double qmax, double pmin, std::vector<double>& r, std::vector<double>& m,
                    std::vector<bool>& g) {
    r.clear(), m.clear(), g.clear();
    for (size_t i = 0; i < n; ++i)
      if (within(i, cmin, qmax, pmin)) r.push_back(rms[i]), m.push_back(mse[i]), g.push_back(good[i]);
  };
  // candidate bounds: the goods' values, thinned to quantiles (the search is quadratic per
  // triple); the polarity, whose goods crowd near its top, gets fewer
  auto candidates = [&](auto value, double none, bool use, size_t max_count) {
    std::vector<double> v;
    if (use)
      for (size_t i = 0; i < n; ++i)
        if (good[i]) v.push_back(value(i));
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    std::vector<double> out{none};
    for (size_t k = 0; k < std::min(max_count, v.size()); ++k)
      out.push_back(v.size() <= max_count ? v[k] : v[k * (v.size() - 1) / (max_count - 1)]);
    return out;
  };
  const bool use_c = std::any_of(contrast.begin(), contrast.end(), [](double v) { return std::isfinite(v) && v > 0; });
  const bool use_q = std::any_of(rival.begin(), rival.end(), [](double v) { return std::isfinite(v); });
  const bool use_p = std::any_of(polarity.begin(), polarity.end(), [](double v) { return std::isfinite(v); });
  const std::vector<double> cs = candidates(con, 0.0, use_c, 32), qs = candidates(riv, 1.0, use_q, 32);
  const std::vector<double> ps = candidates(pol, -1.0, use_p, 12);
  std::vector<double> r, m;
  std::vector<bool> g;
  size_t best = 0;
  double best_c = 0, best_q = 1, best_p = -1;
  ThresholdChoice c;  // the (rms, mse) thresholds within the best bounds
  for (double pb : ps)
    for (double cb : cs)
      for (double qb : qs) {
        subset(cb, qb, pb, r, m, g);
        const ThresholdChoice t = choose_thresholds(r, m, g, margin);
        if (t.trusted_good == 0) continue;
        // ties: the tighter bounds (contrast, then rival, then polarity)
        const bool tighter = cb > best_c || (cb == best_c && (qb < best_q || (qb == best_q && pb > best_p)));
        if (t.trusted_good > best || (t.trusted_good == best && tighter))
          best = t.trusted_good, best_c = cb, best_q = qb, best_p = pb, c = t;
      }
  double cmin = 0, qmax = 1, pmin = -1;
  if (best > 0 && (best_c > 0 || best_q < 1 || best_p > -1)) {
    // the trusted goods' extremes, and the nearest bad values beyond them
    double Cg = kInf, Qg = 0, Pg = kInf;
    for (size_t i = 0; i < n; ++i)
      if (good[i] && within(i, best_c, best_q, best_p) && rms[i] <= c.rms_max && mse[i] <= c.mse_max)
        Cg = std::min(Cg, con(i)), Qg = std::max(Qg, riv(i)), Pg = std::min(Pg, pol(i));
    double Cb = 0, Qb = kInf, Pb = -kInf;
    for (size_t i = 0; i < n; ++i) {
      if (good[i]) continue;
      if (con(i) < Cg) Cb = std::max(Cb, con(i));
      if (riv(i) > Qg) Qb = std::min(Qb, riv(i));
      if (pol(i) < Pg) Pb = std::max(Pb, pol(i));
    }
    // Safe: no bad lies in (Cb, Cg), (Qg, Qb) or (Pb, Pg), so the bounds may move there; the
    // (rms, mse) search below runs again on the samples within the moved bounds.
    if (best_c > 0) {
      const double floor = Cb > 0 ? Cb : 1.0;  // no bad below: towards a contrast of 1
      cmin = Cg > floor ? Cg * std::pow(floor / Cg, margin) : Cg;
      if (Cb > 0 && !(cmin > Cb)) cmin = Cg;
    }
    if (best_q < 1) {
      const double ceil = std::isfinite(Qb) ? Qb : 1.0;  // no bad above: towards an equal rival
      qmax = Qg < ceil ? Qg + margin * (ceil - Qg) : Qg;
      if (std::isfinite(Qb) && !(qmax < Qb)) qmax = Qg;
    }
    if (best_p > -1) {
      // no bad below: towards 0, the polarity of edges that are clutter rather than lines
      const double floor = std::isfinite(Pb) ? Pb : std::min(0.0, Pg);
      pmin = Pg > floor ? Pg - margin * (Pg - floor) : Pg;
      if (std::isfinite(Pb) && !(pmin > Pb)) pmin = Pg;
    }
  }
  if (use_p && polarity_quantile > 0) {  // the floor: the goods' polarity quantile
    std::vector<double> gp;
    for (size_t i = 0; i < n; ++i)
      if (good[i] && i < polarity.size() && std::isfinite(polarity[i])) gp.push_back(polarity[i]);
    if (!gp.empty()) {
      std::sort(gp.begin(), gp.end());
      const double q = std::min(polarity_quantile, 1.0) * static_cast<double>(gp.size() - 1);
      pmin = std::max(pmin, gp[static_cast<size_t>(q)]);
    }
  }
  subset(cmin, qmax, pmin, r, m, g);
  c = choose_thresholds(r, m, g, margin);
  c.contrast_min = cmin;
  c.rival_max = qmax;
  c.polarity_min = pmin;
  c.trusted_good = 0;
  size_t goods = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!good[i] || !std::isfinite(rms[i]) || !std::isfinite(mse[i])) continue;
    ++goods;
    if (within(i, cmin, qmax, pmin) && rms[i] <= c.rms_max && mse[i] <= c.mse_max) ++c.trusted_good;
  }
  c.lost_good = goods - c.trusted_good;
  return c;
}

// ---- learning ----------------------------------------------------------------------------

namespace {

AxisCredibilityParams& axis_params(CredibilityParams& p, int a) { return a == kAxisX ? p.x : a == kAxisY ? p.y : p.theta; }
const AxisCredibilityParams& axis_params(const CredibilityParams& p, int a) {
  return a == kAxisX ? p.x : a == kAxisY ? p.y : p.theta;
}
AxisCredibility& axis_result(CredibilityResult& r, int a) { return a == kAxisX ? r.x : a == kAxisY ? r.y : r.theta; }
const AxisCredibility& axis_result(const CredibilityResult& r, int a) {
  return a == kAxisX ? r.x : a == kAxisY ? r.y : r.theta;
}

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

struct VarianceModel {
  double scale = 0, sigma_exponent = 2, contrast_exponent = 0, photometric_factor = 1;
  double sigma_rms = 0;  // of the measurements it was fitted to (the report's sigma_rms)
  std::string note;  // why an exponent was kept, if one was
};

// The variance model var = scale * sigma^p * contrast^q (times f where sigma is the photometric
// refinement's), fitted to the errors e of the good trusted measurements by maximum likelihood
// (e ~ N(0, var)): log var is linear in (1, log sigma, log contrast, photometric), the Gaussian
// log-likelihood is concave in those coefficients, and Newton's method (step H^-1 g with
// H = S (e^2 / var) x x^T, g = S x (e^2 / var - 1), the logs taken about their means) converges
// in a few steps. (Fisher scoring, H's expectation S x x^T in its place, zigzagged for 100 steps
// on the heavy-tailed heading errors of a benchmark fold and the fit was discarded.) Why exponents and not only a
// scale of sigma^2: on the tilesim presets the errors grow faster than the fit's sigma between
// floors (noise: squared errors 7-23 times sigma^2, blur 2-4 times), and a low grid-line contrast
// (faint or hidden grout) means larger errors for the same sigma. Learned on seeds 2 and 3 and
// scored on seeds 1, 4 and 5, the log-likelihood per frame (x, y, theta summed) rose by 0.21
// nats over the scale alone, and 42 instead of 31 of the 63 per-run ratios of assigned variance
// to squared error came within 2x. Why a factor for the photometric sigma: it comes from another
// estimator (a least-squares fit of the grout lines' brightness profiles, not of edge points),
// and relates to the errors by another scale. With fit_exponents off, or when sigma (the
// contrast) does not vary over the measurements, its exponent is held at 2 (0); with both held
// the scale is sum e^2 / sum sigma^2 (over the edge fits' measurements when there are both
// kinds, the factor the same ratio's over the photometric ones), the assigned variances adding
// up to the squared errors. The factor is fitted only when both kinds are present. A fit that
// does not converge or leaves +-kMaxVarianceExponent holds both exponents.
VarianceModel fit_variance_model(const std::vector<double>& e, const std::vector<double>& sigma,
                                 const std::vector<double>& contrast, const std::vector<char>& photometric,
                                 bool fit_exponents) {
  VarianceModel m;
  const size_t n = e.size();
  double se[2] = {0, 0}, ss[2] = {0, 0};
  size_t count[2] = {0, 0};
  for (size_t i = 0; i < n; ++i) {
    const int k = photometric[i] ? 1 : 0;
    se[k] += e[i] * e[i], ss[k] += sigma[i] * sigma[i], ++count[k];
  }
  const bool both = count[0] > 0 && count[1] > 0;
  m.scale = both ? se[0] / ss[0] : (se[0] + se[1]) / (ss[0] + ss[1]);
  if (both) m.photometric_factor = (se[1] / ss[1]) / m.scale;
  m.sigma_rms = n ? std::sqrt((ss[0] + ss[1]) / static_cast<double>(n)) : 0.0;
  if (!fit_exponents || n < 3) return m;
  std::vector<double> ls(n), lc(n), lp(n);
  bool contrasts = true;
  for (size_t i = 0; i < n; ++i) {
    ls[i] = std::log(sigma[i]);
    contrasts &= std::isfinite(contrast[i]) && contrast[i] > 0;
    lc[i] = contrasts ? std::log(contrast[i]) : 0.0;
    lp[i] = photometric[i] ? 1.0 : 0.0;
  }
  if (!contrasts) std::fill(lc.begin(), lc.end(), 0.0);
  // The logs about their means, so that the scale's coefficient does not move with the
  // exponents (log sigma is about -7 for a heading in radians: uncentred, the intercept and the
  // exponent are correlated to 1 - 1e-4 and the steps along that direction are long and slow).
  const double ls_mean = std::accumulate(ls.begin(), ls.end(), 0.0) / static_cast<double>(n);
  const double lc_mean = std::accumulate(lc.begin(), lc.end(), 0.0) / static_cast<double>(n);
  for (size_t i = 0; i < n; ++i) ls[i] -= ls_mean, lc[i] -= lc_mean;
  auto spread = [n](const std::vector<double>& v) {
    const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(n);
    double s2 = 0;
    for (double x : v) s2 += (x - mean) * (x - mean);
    return std::sqrt(s2 / static_cast<double>(n));
  };
  const bool free_p = spread(ls) > 1e-3, free_q = contrasts && spread(lc) > 1e-3;  // 0.1% relative
  if (!free_p && !free_q && !both) return m;
  // coefficients b = (log scale at the mean logs, p, q, log f); a held one keeps its value
  using Vec4 = Eigen::Vector4d;
  Vec4 b(std::log(m.scale) + 2.0 * ls_mean, 2.0, 0.0, std::log(m.photometric_factor));
  const std::array<bool, 4> free{true, free_p, free_q, both};
  auto nll = [&](const Vec4& c) {
    double s = 0;
    for (size_t i = 0; i < n; ++i) {
      const double lv = c[0] + c[1] * ls[i] + c[2] * lc[i] + c[3] * lp[i];
      s += lv + e[i] * e[i] * std::exp(-lv);
    }
    return s;
  };
  // a held coefficient's row and column of a matrix: the identity's
  auto hold = [&](Eigen::Matrix4d& M) {
    for (int k = 0; k < 4; ++k)
      if (!free[k]) M.row(k).setZero(), M.col(k).setZero(), M(k, k) = 1;
  };
  // F: the Hessian's expectation S x x^T (Fisher scoring), for when the Hessian is singular; it
  // does not depend on the coefficients
  Eigen::Matrix4d F = Eigen::Matrix4d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Vec4 x(1.0, ls[i], lc[i], lp[i]);
    F += x * x.transpose();
  }
  hold(F);
  const Eigen::LDLT<Eigen::Matrix4d> fisher(F);
  double f = nll(b);
  bool converged = false;
  for (int it = 0; it < 100 && !converged; ++it) {
    // H: the Hessian of the negative log-likelihood (times 2), S (e^2 / var) x x^T
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    Vec4 g = Vec4::Zero();
    for (size_t i = 0; i < n; ++i) {
      const Vec4 x(1.0, ls[i], lc[i], lp[i]);
      const double r = e[i] * e[i] * std::exp(-b.dot(x));
      g += x * (r - 1);
      H += r * x * x.transpose();
    }
    hold(H);
    for (int k = 0; k < 4; ++k)
      if (!free[k]) g[k] = 0;
    const Eigen::LDLT<Eigen::Matrix4d> newton(H);
    const bool use_newton = newton.info() == Eigen::Success && newton.isPositive() && newton.vectorD().minCoeff() > 1e-12 * H.trace();
    const Vec4 step = use_newton ? Vec4(newton.solve(g)) : Vec4(fisher.solve(g));
    if (!step.allFinite()) break;
    // the Newton decrement: about twice the log-likelihood a full step would still gain
    const double decrement = g.dot(step);
    if (decrement < 1e-10) {
      converged = true;
      break;
    }
    double t = 1;  // halve the step until the likelihood rises
    bool moved = false;
    while (t > 1e-6) {
      const double ft = nll(b + t * step);
      if (ft <= f) {
        b += t * step;
        f = ft;
        moved = true;
        break;
      }
      t *= 0.5;
    }
    if (!moved) {  // no step helps: at the optimum to rounding, or a fit that went wrong
      converged = decrement < 1e-6;
      break;
    }
  }
  if (!converged || !b.allFinite() || std::abs(b[1]) > kMaxVarianceExponent || std::abs(b[2]) > kMaxVarianceExponent) {
    m.note = "the variance model's exponents did not fit (sigma " + fmt(b[1]) + ", contrast " + fmt(b[2]) +
             "): kept the scale of sigma^2";
    return m;
  }
  m.scale = std::exp(b[0] - b[1] * ls_mean - b[2] * lc_mean);
  m.sigma_exponent = b[1];
  m.contrast_exponent = b[2];
  m.photometric_factor = std::exp(b[3]);
  return m;
}

}  // namespace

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
      ac.trusted = s.ok && passes_thresholds(s.rms[a], s.mse[a], s.contrast[a], s.rival[a], s.polarity[a],
                                             axis_params(applied, a));
    }
    // the grout-depth tests, as tilecred applies them (the thresholds are searched without them,
    // so they do not lean on them)
    apply_depth_tests(cr, s.depth_evidence(), applied);
    if (!cr.theta.trusted) cr.x.trusted = cr.y.trusted = false;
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
      if (ac.trusted)
        ac.variance = trusted_variance(p, samples[i].sigma[a], samples[i].contrast[a], samples[i].photometric);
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

// ---- pictures ------------------------------------------------------------------------------

namespace {

const char* kGood = "#2ca02c";
const char* kBad = "#d62728";

struct Hist {
  std::vector<double> edges, good, bad;
};

Hist histogram(const std::vector<double>& v, const std::vector<bool>& good, double lo, double hi, int bins) {
  Hist h;
  if (!(hi > lo)) hi = lo + 1;
  bins = std::max(bins, 1);
  h.edges.resize(static_cast<size_t>(bins) + 1);
  for (int i = 0; i <= bins; ++i) h.edges[static_cast<size_t>(i)] = lo + (hi - lo) * i / bins;
  h.good.assign(static_cast<size_t>(bins), 0);
  h.bad.assign(static_cast<size_t>(bins), 0);
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) continue;
    int b = static_cast<int>(std::floor((v[i] - lo) / (hi - lo) * bins));
    b = std::clamp(b, 0, bins - 1);
    (good[i] ? h.good : h.bad)[static_cast<size_t>(b)] += 1;
  }
  return h;
}

SvgChart hist_chart(const std::string& title, const std::string& xlabel, const std::vector<double>& v,
                    const std::vector<bool>& good, double threshold, const std::string& threshold_text, double lo,
                    double hi, int bins) {
  Hist h = histogram(v, good, lo, hi, bins);
  size_t ng = 0, nb = 0;
  for (bool g : good) (g ? ng : nb)++;
  SvgChart c(560, 360);
  c.title(title).x_label(xlabel).y_label("measurements").log_y();
  c.subtitle("good " + std::to_string(ng) + ", bad " + std::to_string(nb) + ", threshold " + threshold_text);
  c.bars(h.edges, h.good, bar_style(kGood, 0.6), "good");
  c.bars(h.edges, h.bad, bar_style(kBad, 0.6), "bad");
  c.vline(threshold, line_style("#000000", 1.5, "5 3"), "threshold");
  c.x_range(lo, hi);
  return c;
}

}  // namespace

void write_learn_plots(const std::filesystem::path& dir, const std::vector<CredSample>& samples,
                       const LearnResult& r, const LearnOptions& opt, int bins) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir.string() + ": cannot create directory: " + ec.message());
  std::vector<SvgChart> all;
  // theta's learn set first, as learned
  std::vector<bool> theta_trusted(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) theta_trusted[i] = r.assessed[i].theta.trusted;
  const char* unit2[3] = {"m^2", "m^2", "rad^2"};
  for (int a = 0; a < 3; ++a) {
    std::vector<double> rv, mv, kv, qv, pv;
    std::vector<bool> gv, kg, qg, pg;
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& s = samples[i];
      if (!s.ok || (a != kAxisTheta && !theta_trusted[i])) continue;
      if (!s.good[a] && !s.bad[a]) continue;  // marginal: not part of the search
      rv.push_back(s.rms[a]);
      mv.push_back(std::log10(std::max(s.mse[a], 1e-15)));
      gv.push_back(s.good[a]);
      if (std::isfinite(s.contrast[a])) kv.push_back(s.contrast[a]), kg.push_back(s.good[a]);
      if (std::isfinite(s.rival[a])) qv.push_back(s.rival[a]), qg.push_back(s.good[a]);
      if (std::isfinite(s.polarity[a])) pv.push_back(s.polarity[a]), pg.push_back(s.good[a]);
    }
    const AxisCredibilityParams& p = axis_params(r.params, a);
    const std::string name = kCredAxisNames[a];
    double rhi = p.rms_max;
    for (double v : rv) rhi = std::max(rhi, v);
    rhi = std::min(1.0, rhi * 1.05 + 1e-3);
    double mlo = kInf, mhi = -kInf;
    for (double v : mv) mlo = std::min(mlo, v), mhi = std::max(mhi, v);
    const double lt = std::log10(std::max(p.mse_max, 1e-15));
    mlo = std::min(mlo, lt), mhi = std::max(mhi, lt);
    if (!std::isfinite(mlo)) mlo = lt - 1, mhi = lt + 1;
    mlo = std::floor(mlo * 2) / 2, mhi = std::ceil(mhi * 2 + 1e-9) / 2;
    const std::string suffix = a == kAxisTheta ? "" : " (theta trusted)";
    SvgChart hr = hist_chart("RMS credibility, " + name + suffix, "rms", rv, gv, p.rms_max, fmt(p.rms_max), 0.0, rhi, bins);
    SvgChart hm = hist_chart("MSE credibility, " + name + suffix, std::string("log10 mse (") + unit2[a] + ")", mv, gv,
                             lt, fmt(p.mse_max) + " " + unit2[a], mlo, mhi, bins);
    hr.save(dir / ("hist_" + name + "_rms.svg"));
    hm.save(dir / ("hist_" + name + "_mse.svg"));
    all.push_back(hr);
    all.push_back(hm);
    if (!kv.empty()) {  // the grid-line contrast, when the records carry it
      double khi = std::max(2.0, p.contrast_min);
      for (double v : kv) khi = std::max(khi, v);
      SvgChart hk = hist_chart("Grid-line contrast, " + name + suffix, "contrast", kv, kg, p.contrast_min,
                               p.contrast_min > 0 ? fmt(p.contrast_min) : "not used", 0.0, khi * 1.05, bins);
      hk.save(dir / ("hist_" + name + "_contrast.svg"));
      all.push_back(hk);
    }
    if (!qv.empty()) {  // the rival peak of the offset functions
      SvgChart hq = hist_chart("Rival peak, " + name + suffix, "rival / peak", qv, qg, p.rival_max,
                               p.rival_max < 1 ? fmt(p.rival_max) : "not used", 0.0, 1.0, bins);
      hq.save(dir / ("hist_" + name + "_rival.svg"));
      all.push_back(hq);
    }
    if (!pv.empty()) {  // the edge polarity, when the records carry it
      SvgChart hp = hist_chart("Edge polarity, " + name + suffix, "polarity (oriented to the grout)", pv, pg,
                               p.polarity_min, p.polarity_min > -1 ? fmt(p.polarity_min) : "not used", -1.0, 1.0,
                               bins);
      hp.save(dir / ("hist_" + name + "_polarity.svg"));
      all.push_back(hp);
    }
  }
  {  // the grout depth each axis's depth test compares (theta: the deeper family), all measured samples
    std::vector<double> dv;
    std::vector<bool> dg;
    double dhi = std::max(1.0, r.params.depth_min);
    for (const CredSample& s : samples) {
      if (!s.ok) continue;
      const std::array<double, 3> d = s.depth_evidence().axis_depths();
      for (size_t a = 0; a < 3; ++a) {
        if (std::isnan(d[a]) || (!s.good[a] && !s.bad[a])) continue;
        dv.push_back(d[a]), dg.push_back(s.good[a]);
        dhi = std::max(dhi, d[a]);
      }
    }
    if (!dv.empty()) {
      SvgChart hd = hist_chart("Grout depth (x, y: the family's; theta: the deeper)", "depth (gray levels x mm)", dv, dg,
                               r.params.depth_min, r.params.depth_min > 0 ? fmt(r.params.depth_min) : "not used", 0.0,
                               dhi * 1.05, bins);
      hd.save(dir / "hist_depth.svg");
      all.push_back(hd);
    }
  }
  save_svg_grid(dir / "histograms.svg", all, all.size() > 6 ? 3 : 2);

  // scatter of the errors coloured by trusted/untrusted
  for (int a = 0; a < 3; ++a) {
    const std::string name = kCredAxisNames[a];
    std::vector<double> tx, ty, ux, uy;
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& s = samples[i];
      if (!s.ok) continue;
      const bool t = axis_result(r.assessed[i], a).trusted;
      double px, py;
      if (a == kAxisTheta) {
        px = static_cast<double>(s.frame >= 0 ? s.frame : static_cast<long long>(i));
        py = rad2deg(s.err[a]);
      } else {
        px = s.err[kAxisX] * 1000;
        py = s.err[kAxisY] * 1000;
      }
      (t ? tx : ux).push_back(px);
      (t ? ty : uy).push_back(py);
    }
    const std::string space = opt.label.world_error ? "world" : "modulo the tile";
    SvgChart c(640, 560);
    if (a == kAxisTheta) {
      c.title("Heading error, coloured by theta credibility").x_label("frame").y_label("heading error (deg, " + space + ")");
      const double g = rad2deg(opt.label.good_theta);
      c.hline(g, line_style("#888888", 1, "3 3"), "tolerance");
      c.hline(-g, line_style("#888888", 1, "3 3"));
    } else {
      c.title("Position error, coloured by " + name + " credibility")
          .x_label("x error (mm, " + space + ")")
          .y_label("y error (mm)")
          .equal_aspect();
    }
    c.subtitle("trusted " + std::to_string(tx.size()) + ", untrusted " + std::to_string(ux.size()) +
               " (no result: " + std::to_string(r.not_ok) + ")");
    c.scatter(ux, uy, point_style(kBad, 2.0, "circle", 0.7), "untrusted");
    c.scatter(tx, ty, point_style(kGood, 2.0, "circle", 0.7), "trusted");
    if (a != kAxisTheta) {
      // zoom on the tolerance box
      const double zx = 2000 * opt.label.good_x, zy = 2000 * opt.label.good_y;
      SvgChart z(200, 200);
      z.title("zoom").x_range(-zx, zx).y_range(-zy, zy).legend(false);
      z.scatter(ux, uy, point_style(kBad, 1.5, "circle", 0.7));
      z.scatter(tx, ty, point_style(kGood, 1.5, "circle", 0.7));
      const double bx = 1000 * opt.label.good_x, by = 1000 * opt.label.good_y;
      z.polyline({-bx, bx, bx, -bx, -bx}, {-by, -by, by, by, -by}, line_style("#888888", 1, "3 3"));
      c.inset(z, 0.02, 0.02, 0.36, 0.36);
    }
    c.save(dir / ("scatter_" + name + ".svg"));
  }
}

void write_estimate_plots(const std::filesystem::path& dir, const std::vector<EstimatePoint>& pts) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir.string() + ": cannot create directory: " + ec.message());
  for (int a = 0; a < 3; ++a) {
    const std::string name = kCredAxisNames[a];
    std::vector<double> tx, ty, ux, uy;
    for (size_t i = 0; i < pts.size(); ++i) {
      const auto& p = pts[i];
      const double px = a == kAxisTheta ? static_cast<double>(i) : p.x;
      const double py = a == kAxisTheta ? rad2deg(p.theta) : p.y;
      (p.trusted[a] ? tx : ux).push_back(px);
      (p.trusted[a] ? ty : uy).push_back(py);
    }
    SvgChart c(640, 560);
    if (a == kAxisTheta)
      c.title("Heading estimates, coloured by theta credibility").x_label("record").y_label("heading (deg)");
    else
      c.title("Position estimates, coloured by " + name + " credibility").x_label("x (m)").y_label("y (m)").equal_aspect();
    c.subtitle("trusted " + std::to_string(tx.size()) + ", untrusted " + std::to_string(ux.size()));
    c.scatter(ux, uy, point_style(kBad, 2.0, "circle", 0.7), "untrusted");
    c.scatter(tx, ty, point_style(kGood, 2.0, "circle", 0.7), "trusted");
    c.save(dir / ("estimates_" + name + ".svg"));
  }
}

}  // namespace tileloc
