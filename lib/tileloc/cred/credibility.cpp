#include "tileloc/cred/credibility.hpp"

#include "tileloc/core/tile_lengths.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/order_stats.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/motion/pose_update.hpp"

namespace tileloc {

namespace {

void check_index(const ConfidenceFunction& f, size_t peak_index, const char* who) {
  if (f.values.empty()) throw std::invalid_argument(std::string(who) + ": empty confidence function");
  if (peak_index >= f.values.size()) throw std::invalid_argument(std::string(who) + ": peak index out of range");
}

double finite_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }

}  // namespace

double credibility_rms(const ConfidenceFunction& f, size_t peak_index) {
  check_index(f, peak_index, "credibility_rms");
  double mx = -std::numeric_limits<double>::infinity();
  for (double v : f.values) mx = std::max(mx, finite_or_zero(v));
  if (!(mx > 0)) return 1.0;
  const size_t n = f.values.size();
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    if (i == peak_index) continue;  // f - g = 0 at the peak
    const double d = finite_or_zero(f.values[i]) / mx;
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(n));
}

double credibility_mse(const ConfidenceFunction& f, size_t peak_index) {
  check_index(f, peak_index, "credibility_mse");
  const size_t n = f.values.size();
  const double r0 = f.at(peak_index);
  double total = 0;
  for (double v : f.values) total += std::max(0.0, finite_or_zero(v));
  const bool uniform = !(total > 0);
  double num = 0, den = 0;
  for (size_t i = 0; i < n; ++i) {
    const double w = uniform ? 1.0 : std::max(0.0, finite_or_zero(f.values[i]));
    if (w == 0) continue;
    const double r = f.at(i);
    const double d = f.period > 0 ? cyclic_diff(r, r0, f.period) : r - r0;
    num += w * d * d;
    den += w;
  }
  return den > 0 ? num / den : 0.0;
}

double credibility_rival(const ConfidenceFunction& f, size_t peak_index, double min_separation,
                         double max_separation) {
  if (f.values.empty()) throw std::invalid_argument("credibility_rival: empty confidence function");
  if (peak_index >= f.values.size()) throw std::invalid_argument("credibility_rival: peak index out of range");
  const auto& v = f.values;
  const size_t n = v.size();
  const double top = finite_or_zero(v[peak_index]);
  if (!(top > 0)) return 1.0;
  const bool cyclic = f.period > 0;
  auto value = [&](long i) {
    if (cyclic) return finite_or_zero(v[static_cast<size_t>((i % long(n) + long(n)) % long(n))]);
    return i < 0 || i >= long(n) ? -std::numeric_limits<double>::infinity() : finite_or_zero(v[static_cast<size_t>(i)]);
  };
  double best = 0;
  for (size_t i = 0; i < n; ++i) {
    double d = std::abs(f.at(i) - f.at(peak_index));
    if (cyclic) d = std::min(d, f.period - d);
    if (d < min_separation || d > max_separation) continue;
    const double x = finite_or_zero(v[i]);
    if (x >= value(long(i) - 1) && x >= value(long(i) + 1)) best = std::max(best, x);
  }
  return std::min(1.0, best / top);
}

double rival_window(double prior_variance, double fit_sigma, double gate) {
  if (!(gate > 0) || !(prior_variance >= 0) || !std::isfinite(prior_variance) || !std::isfinite(fit_sigma))
    return std::numeric_limits<double>::infinity();
  return 2 * gate * std::sqrt(prior_variance + fit_sigma * fit_sigma);
}

std::array<double, 3> rival_windows(const std::array<double, 9>* prior_cov, const FitUncertainty& fit, double gate) {
  const double inf = std::numeric_limits<double>::infinity();
  if (!prior_cov) return {inf, inf, inf};
  return {rival_window((*prior_cov)[0], fit.x, gate), rival_window((*prior_cov)[4], fit.y, gate), inf};
}

size_t find_peak(const ConfidenceFunction& f) {
  if (f.values.empty()) throw std::invalid_argument("find_peak: empty confidence function");
  size_t best = 0;
  double bv = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < f.values.size(); ++i) {
    const double v = f.values[i];
    if (std::isfinite(v) && v > bv) {
      bv = v;
      best = i;
    }
  }
  return best;
}

size_t nearest_index(const ConfidenceFunction& f, double r) {
  if (f.values.empty()) throw std::invalid_argument("nearest_index: empty confidence function");
  size_t best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < f.values.size(); ++i) {
    const double d = std::abs(f.period > 0 ? cyclic_diff(f.at(i), r, f.period) : f.at(i) - r);
    if (d < bd) {
      bd = d;
      best = i;
    }
  }
  return best;
}

// ---- baseline ----------------------------------------------------------------------------

std::string to_string(CredibilityBaseline b) {
  switch (b) {
    case CredibilityBaseline::min: return "min";
    case CredibilityBaseline::median: return "median";
    default: return "none";
  }
}

CredibilityBaseline parse_baseline(const std::string& s) {
  if (s == "none") return CredibilityBaseline::none;
  if (s == "min") return CredibilityBaseline::min;
  if (s == "median") return CredibilityBaseline::median;
  throw std::invalid_argument("baseline must be none, min or median, got '" + s + "'");
}

ConfidenceFunction subtract_baseline(const ConfidenceFunction& f, CredibilityBaseline b) {
  if (b == CredibilityBaseline::none || f.values.empty()) return f;
  ConfidenceFunction g = f;
  std::vector<double> v;
  v.reserve(f.values.size());
  for (double x : f.values)
    if (std::isfinite(x)) v.push_back(x);
  if (v.empty()) return g;
  double base;
  if (b == CredibilityBaseline::min) {
    base = *std::min_element(v.begin(), v.end());
  } else {
    base = median(std::move(v));
  }
  for (double& x : g.values) x = std::isfinite(x) ? std::max(0.0, x - base) : x;
  return g;
}

// ---- params -------------------------------------------------------------------------------

namespace {

// obj[key] as a finite number for which ok(v) holds, or target is left as it is (absent, null);
// errors name the field as <prefix>.<key>.
template <class Ok>
void read_number(const Json& obj, const char* key, const std::string& prefix, const std::string& name,
                 double& target, Ok ok, const char* must) {
  auto k = obj.find(key);
  if (k == obj.end() || k->is_null()) return;
  const std::string field = prefix + "." + key;
  if (!k->is_number()) throw InputError(name, 0, field, "expected a number");
  const double v = k->get<double>();
  if (!std::isfinite(v) || !ok(v)) throw InputError(name, 0, field, must);
  target = v;
}

// obj[key], a string, as parse(string) gives it (parse throws std::invalid_argument for a bad
// one), or target is left as it is (absent, null); errors name the field.
template <class T, class Parse>
void read_choice(const Json& obj, const char* key, const std::string& field, const std::string& name, T& target,
                 Parse parse, const char* expected) {
  auto k = obj.find(key);
  if (k == obj.end() || k->is_null()) return;
  if (!k->is_string()) throw InputError(name, 0, field, expected);
  try {
    target = parse(k->get<std::string>());
  } catch (const std::invalid_argument& e) {
    throw InputError(name, 0, field, e.what());
  }
}

// The five thresholds of an axis object (polarity_min in [-1, 1], the others non-negative);
// absent ones keep their value.
void read_thresholds(const Json& obj, const std::string& prefix, const std::string& name, AxisThresholds& t) {
  for (auto [key, target] : {std::pair{"rms_max", &t.rms_max}, std::pair{"mse_max", &t.mse_max},
                             std::pair{"contrast_min", &t.contrast_min}, std::pair{"rival_max", &t.rival_max}})
    read_number(obj, key, prefix, name, *target, [](double v) { return v >= 0; }, "must be a non-negative number");
  read_number(obj, "polarity_min", prefix, name, t.polarity_min, [](double v) { return v >= -1 && v <= 1; },
              "must be a number in [-1, 1]");
}

AxisCredibilityParams axis_from_json(const Json& doc, const char* axis, const std::string& name,
                                     AxisCredibilityParams def) {
  auto it = doc.find(axis);
  if (it == doc.end()) return def;
  if (!it->is_object()) throw InputError(name, 0, axis, "expected an object");
  auto number = [&](const char* key, double& target, auto ok, const char* must) {
    read_number(*it, key, axis, name, target, ok, must);
  };
  auto num = [&](const char* key, double& target, bool positive) {
    number(
        key, target, [positive](double v) { return v > 0 || (!positive && v == 0); },
        positive ? "must be a positive number" : "must be a non-negative number");
  };
  // beyond +-8 a factor of 2 in sigma or contrast would change the variance 256-fold
  auto exponent = [&](const char* key, double& target) {
    number(
        key, target, [](double v) { return std::abs(v) <= kMaxVarianceExponent; }, "must be a number in [-8, 8]");
  };
  AxisThresholds t = thresholds_of(def);
  read_thresholds(*it, axis, name, t);
  set_thresholds(def, t);
  num("variance", def.variance, true);
  num("variance_scale", def.variance_scale, false);
  exponent("variance_sigma_exponent", def.variance_sigma_exponent);
  exponent("variance_contrast_exponent", def.variance_contrast_exponent);
  num("variance_photometric_factor", def.variance_photometric_factor, true);
  read_choice(*it, "baseline", std::string(axis) + ".baseline", name, def.baseline, parse_baseline,
              "expected \"none\", \"min\" or \"median\"");
  return def;
}

// "tracked": {"x": {four thresholds}, ...}; a field that is absent keeps the axis's own value.
std::array<AxisThresholds, 3> tracked_from_json(const Json& t, const std::string& name, const CredibilityParams& p) {
  if (!t.is_object()) throw InputError(name, 0, "tracked", "expected an object");
  std::array<AxisThresholds, 3> out{thresholds_of(p.x), thresholds_of(p.y), thresholds_of(p.theta)};
  const char* axes[3] = {"x", "y", "theta"};
  for (size_t a = 0; a < 3; ++a) {
    auto it = t.find(axes[a]);
    if (it == t.end() || it->is_null()) continue;
    if (!it->is_object()) throw InputError(name, 0, std::string("tracked.") + axes[a], "expected an object");
    read_thresholds(*it, std::string("tracked.") + axes[a], name, out[a]);
  }
  return out;
}

Json axis_to_json(const AxisCredibilityParams& p) {
  Json j = to_json(thresholds_of(p));
  j["variance"] = p.variance;
  j["variance_scale"] = p.variance_scale;
  j["variance_sigma_exponent"] = p.variance_sigma_exponent;
  j["variance_contrast_exponent"] = p.variance_contrast_exponent;
  j["variance_photometric_factor"] = p.variance_photometric_factor;
  j["baseline"] = to_string(p.baseline);
  return j;
}

}  // namespace

CredibilityParams CredibilityParams::from_json(const Json& doc, const std::string& name) {
  if (!doc.is_object()) throw InputError(name, 0, "", "a credibility parameter file must be a JSON object");
  if (auto v = doc.find("version"); v != doc.end()) {
    if (!v->is_number_integer() || v->get<long long>() != kRecordVersion)
      throw InputError(name, 0, "version", "unsupported version (expected " + std::to_string(kRecordVersion) + ")");
  }
  CredibilityParams def, p;
  p.x = axis_from_json(doc, "x", name, def.x);
  p.y = axis_from_json(doc, "y", name, def.y);
  p.theta = axis_from_json(doc, "theta", name, def.theta);
  for (auto [key, target] : {std::pair{"prior_gate", &p.prior_gate}, std::pair{"gate_variance_cap", &p.gate_variance_cap}}) {
    auto g = doc.find(key);
    if (g == doc.end() || g->is_null()) continue;
    if (!g->is_number() || !std::isfinite(g->get<double>()) || g->get<double>() < 0)
      throw InputError(name, 0, key, "must be a finite number >= 0");
    *target = g->get<double>();
  }
  if (auto g = doc.find("depth_balance_min"); g != doc.end() && !g->is_null()) {
    if (!g->is_number() || !(g->get<double>() >= 0 && g->get<double>() <= 1))
      throw InputError(name, 0, "depth_balance_min", "must be a number in [0, 1]");
    p.depth_balance_min = g->get<double>();
  }
  if (auto g = doc.find("depth_min"); g != doc.end() && !g->is_null()) {
    if (!g->is_number() || !std::isfinite(g->get<double>()) || g->get<double>() < 0)
      throw InputError(name, 0, "depth_min", "must be a finite number >= 0");
    p.depth_min = g->get<double>();
  }
  read_choice(doc, "grout", "grout", name, p.grout, parse_grout_polarity, "expected \"auto\", \"dark\" or \"light\"");
  if (auto t = doc.find("tracked"); t != doc.end() && !t->is_null()) {
    p.tracked = tracked_from_json(*t, name, p);
    for (auto [key, target] : {std::pair{"position_std_max", &p.tracked_position_std_max},
                               std::pair{"heading_std_max", &p.tracked_heading_std_max}}) {
      auto k = t->find(key);
      if (k == t->end() || k->is_null()) continue;
      const std::string field = std::string("tracked.") + key;
      if (!k->is_number() || !(k->get<double>() >= 0)) throw InputError(name, 0, field, "must be a number >= 0");
      *target = k->get<double>();
    }
  }
  return p;
}

AxisThresholds thresholds_of(const AxisCredibilityParams& p) {
  return p;  // the base: the five thresholds
}

void set_thresholds(AxisCredibilityParams& p, const AxisThresholds& t) { static_cast<AxisThresholds&>(p) = t; }

Json to_json(const AxisThresholds& t) {
  return Json{{"rms_max", t.rms_max},
              {"mse_max", t.mse_max},
              {"contrast_min", t.contrast_min},
              {"rival_max", t.rival_max},
              {"polarity_min", t.polarity_min}};
}

std::array<bool, 3> CredibilityParams::tight_prior(const std::array<double, 9>& c) const {
  const bool position = std::sqrt(std::max(c[0], 0.0)) <= tracked_position_std_max &&
                        std::sqrt(std::max(c[4], 0.0)) <= tracked_position_std_max;
  return {position, position, std::sqrt(std::max(c[8], 0.0)) <= tracked_heading_std_max};
}

std::array<bool, 3> CredibilityParams::tracked_thresholds_apply(const std::array<double, 9>* prior_cov) const {
  if (!prior_cov || !tracked) return {false, false, false};
  return tight_prior(*prior_cov);
}

CredibilityParams CredibilityParams::for_match(const std::array<double, 9>* prior_cov) const {
  CredibilityParams q = *this;
  const std::array<bool, 3> use = tracked_thresholds_apply(prior_cov);
  AxisCredibilityParams* axes[3] = {&q.x, &q.y, &q.theta};
  for (size_t a = 0; a < 3; ++a)
    if (use[a]) set_thresholds(*axes[a], (*tracked)[a]);
  return q;
}

CredibilityParams CredibilityParams::load(const std::string& path) { return from_json(read_json_file(path), path); }

Json CredibilityParams::to_json() const {
  Json j;
  j["version"] = kRecordVersion;
  j["x"] = axis_to_json(x);
  j["y"] = axis_to_json(y);
  j["theta"] = axis_to_json(theta);
  j["prior_gate"] = prior_gate;
  j["gate_variance_cap"] = gate_variance_cap;
  j["depth_balance_min"] = depth_balance_min;
  j["depth_min"] = depth_min;
  j["grout"] = tileloc::to_string(grout);
  if (tracked) {
    Json t;
    const char* axes[3] = {"x", "y", "theta"};
    for (size_t a = 0; a < 3; ++a) t[axes[a]] = tileloc::to_json((*tracked)[a]);
    if (std::isfinite(tracked_position_std_max)) t["position_std_max"] = tracked_position_std_max;
    if (std::isfinite(tracked_heading_std_max)) t["heading_std_max"] = tracked_heading_std_max;
    j["tracked"] = t;
  }
  return j;
}

void CredibilityParams::save(const std::string& path) const { write_json_file(path, to_json()); }

// ---- assessment ---------------------------------------------------------------------------

bool passes_thresholds(double rms, double mse, double contrast, double rival, double polarity,
                       const AxisThresholds& p) {
  return rms <= p.rms_max && mse <= p.mse_max && (p.contrast_min <= 0 || contrast >= p.contrast_min) &&
         (p.rival_max >= 1 || rival <= p.rival_max) && !(polarity < p.polarity_min);
}

AxisCredibility assess_axis(const ConfidenceFunction& f, size_t peak_index, double contrast,
                            const AxisCredibilityParams& p, double rival_window, double polarity) {
  AxisCredibility a;
  a.contrast = contrast;
  a.polarity = polarity;
  a.rival_window = rival_window;
  // scored after the baseline is removed (without one, f itself: no copy)
  ConfidenceFunction without_baseline;
  const ConfidenceFunction* g = &f;
  if (p.baseline != CredibilityBaseline::none) g = &(without_baseline = subtract_baseline(f, p.baseline));
  a.rms = credibility_rms(*g, peak_index);
  a.mse = credibility_mse(*g, peak_index);
  // A position function's MSE is a spread over its period (m^2): it is measured in the 12 in
  // tile's units, so that the thresholds hold for any tile (0.6 m tiles: 3.9 times the m^2).
  if (g->period > 0) {
    const double k = g->period / kReferenceTile;
    a.mse /= k * k;
  }
  if (g->period > 0) a.rival = credibility_rival(*g, peak_index, tile_length(kRivalSeparation, g->period), rival_window);
  a.trusted = passes_thresholds(a.rms, a.mse, contrast, a.rival, polarity, p);
  if (a.trusted) a.variance = p.variance;
  return a;
}

AxisCredibility assess_axis(const ConfidenceFunction& f, double contrast, const AxisCredibilityParams& p,
                            double rival_window, double polarity) {
  return assess_axis(f, find_peak(f), contrast, p, rival_window, polarity);
}

double trusted_variance(const AxisCredibilityParams& p, double sigma, double contrast, bool photometric) {
  const bool use_contrast = p.variance_contrast_exponent != 0;
  if (!(p.variance_scale > 0 && std::isfinite(sigma) && sigma > 0)) return p.variance;
  if (use_contrast && !(std::isfinite(contrast) && contrast > 0)) return p.variance;
  const double v = p.variance_scale * std::pow(sigma, p.variance_sigma_exponent) *
                   (use_contrast ? std::pow(contrast, p.variance_contrast_exponent) : 1.0) *
                   (photometric ? p.variance_photometric_factor : 1.0);
  if (!std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();  // a sigma of 1e215: no information
  return v > 0 ? v : p.variance;
}

void apply_depth_tests(CredibilityResult& r, const LineEvidence& evidence, const CredibilityParams& params) {
  const std::array<double, 2> balance = evidence.depth_balance();
  const std::array<double, 3> depth = evidence.axis_depths();
  r.x.depth_balance = balance[0], r.y.depth_balance = balance[1];
  AxisCredibility* axes[3] = {&r.x, &r.y, &r.theta};
  for (size_t a = 0; a < 3; ++a) {
    AxisCredibility& ac = *axes[a];
    ac.depth = depth[a];
    // NaN (not measured) passes both
    const bool unbalanced = a < 2 && ac.depth_balance < params.depth_balance_min;
    const bool shallow = params.depth_min > 0 && ac.depth < params.depth_min;
    if (unbalanced || shallow) {
      ac.trusted = false;
      ac.variance.reset();
    }
  }
}

CredibilityResult assess_credibility(const ConfidenceFunction& theta, const ConfidenceFunction& x,
                                     const ConfidenceFunction& y, const LineEvidence& evidence,
                                     const CredibilityParams& params, const FitUncertainty& fit,
                                     const std::array<double, 9>* prior_cov) {
  CredibilityResult r;
  const std::array<double, 3> window = rival_windows(prior_cov, fit, params.prior_gate);
  const std::array<double, 3> pol = oriented_polarity(evidence, params.grout);
  const double inf = std::numeric_limits<double>::infinity();
  r.theta = assess_axis(theta, evidence.contrast_theta(), params.theta, inf, pol[2]);
  r.x = assess_axis(x, evidence.contrast_x, params.x, window[0], pol[0]);
  r.y = assess_axis(y, evidence.contrast_y, params.y, window[1], pol[1]);
  apply_trust_rule(r, evidence, params);
  for (auto [a, p, s, c] : {std::tuple{&r.x, &params.x, fit.x, evidence.contrast_x},
                            std::tuple{&r.y, &params.y, fit.y, evidence.contrast_y},
                            std::tuple{&r.theta, &params.theta, fit.theta, evidence.contrast_theta()}})
    if (a->trusted) {
      const double v = trusted_variance(*p, s, c, fit.photometric);
      a->trusted = std::isfinite(v);
      if (a->trusted) a->variance = v; else a->variance.reset();
    }
  if (std::isfinite(fit.xy) && std::isfinite(fit.xtheta) && std::isfinite(fit.ytheta))
    r.correlation = std::array<double, 3>{fit.xy, fit.xtheta, fit.ytheta};
  return r;
}

void apply_trust_rule(CredibilityResult& r, const LineEvidence& evidence, const CredibilityParams& params, bool ok) {
  for (auto [a, p] : {std::pair{&r.x, &params.x}, std::pair{&r.y, &params.y}, std::pair{&r.theta, &params.theta}})
    a->trusted = ok && passes_thresholds(a->rms, a->mse, a->contrast, a->rival, a->polarity, *p);
  apply_depth_tests(r, evidence, params);
  if (!r.theta.trusted) r.x.trusted = r.y.trusted = false;
  for (AxisCredibility* a : {&r.x, &r.y, &r.theta})
    if (!a->trusted) a->variance.reset();
}

CredibilityResult untrusted_credibility() { return CredibilityResult{}; }

double axis_covariance(const std::array<double, 3>& variance, const std::array<double, 3>& correlation, int a, int b) {
  if (a == b) return variance[static_cast<size_t>(a)];
  const size_t k = (a + b == 1) ? 0 : (a + b == 2) ? 1 : 2;  // (0,1) xy, (0,2) xtheta, (1,2) ytheta
  return correlation[k] * std::sqrt(variance[static_cast<size_t>(a)] * variance[static_cast<size_t>(b)]);
}

namespace {
// measurement_covariance() with each variance at most max_variance[axis]
std::array<double, 9> bounded_measurement_covariance(const CredibilityResult& r, const std::array<double, 3>& max_variance) {
  const AxisCredibility* axes[3] = {&r.x, &r.y, &r.theta};
  std::array<double, 3> var{};
  for (size_t a = 0; a < 3; ++a)
    var[a] = axes[a]->trusted && axes[a]->variance ? std::min(*axes[a]->variance, max_variance[a]) : 0.0;
  const std::array<double, 3> corr = r.correlation.value_or(std::array<double, 3>{0, 0, 0});
  std::array<double, 9> c{};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) c[static_cast<size_t>(3 * a + b)] = axis_covariance(var, corr, a, b);
  return c;
}
}  // namespace

std::array<double, 9> measurement_covariance(const CredibilityResult& r) {
  const double inf = std::numeric_limits<double>::infinity();
  return bounded_measurement_covariance(r, {inf, inf, inf});
}

std::array<double, 3> CredibilityParams::gate_variance_bounds() const {
  const double inf = std::numeric_limits<double>::infinity();
  if (!(gate_variance_cap > 0)) return {inf, inf, inf};
  return {gate_variance_cap * x.variance, gate_variance_cap * y.variance, gate_variance_cap * theta.variance};
}

void apply_prior_gate(CredibilityResult& r, const Pose2& measured, const PriorWithCovariance& prior,
                      const CredibilityParams& params) {
  apply_prior_gate(r, measured, prior, params.prior_gate, params.gate_variance_bounds());
}

void apply_prior_gate(CredibilityResult& r, const Pose2& measured, const PriorWithCovariance& prior, double gate,
                      const std::array<double, 3>& max_variance) {
  const double innov[3] = {measured.x - prior.pose.x, measured.y - prior.pose.y,
                           angle_diff(measured.theta, prior.pose.theta)};
  AxisCredibility* axes[3] = {&r.x, &r.y, &r.theta};
  const std::array<double, 9> R = bounded_measurement_covariance(r, max_variance);
  std::array<bool, 3> use{};  // the axes that passed the other tests
  for (int a = 0; a < 3; ++a) {
    AxisCredibility& ac = *axes[a];
    if (!ac.trusted || !ac.variance) continue;
    const double var = prior.cov[static_cast<size_t>(4 * a)] + R[static_cast<size_t>(4 * a)];  // bounded
    if (!(var > 0)) continue;
    ac.innovation = std::abs(innov[a]) / std::sqrt(var);
    use[static_cast<size_t>(a)] = true;
  }
  // their innovations' joint Mahalanobis distance (prior + measurement covariance); NaN when
  // there is none
  const double d2 = pose_innovation_distance2(Eigen::Vector3d(prior.pose.x, prior.pose.y, prior.pose.theta),
                                              Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(prior.cov.data()),
                                              measured, use,
                                              Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R.data()));
  if (std::isnan(d2)) return;
  r.prior_distance = std::sqrt(std::max(0.0, d2));
  r.prior_gated = gate > 0 && r.prior_distance > gate;
  if (r.prior_gated)
    for (AxisCredibility* a : axes) {
      a->trusted = false;
      a->variance.reset();
    }
}

CredibilityResult assess_against_prior(const ConfidenceFunction& theta, const ConfidenceFunction& x,
                                       const ConfidenceFunction& y, const LineEvidence& evidence,
                                       const FitUncertainty& fit, const CredibilityParams& params,
                                       const std::optional<PriorWithCovariance>& prior, const Pose2* measured) {
  const std::array<double, 9>* cov = prior ? &prior->cov : nullptr;
  CredibilityResult r = assess_credibility(theta, x, y, evidence, params.for_match(cov), fit, cov);
  if (measured && prior) apply_prior_gate(r, *measured, *prior, params);
  return r;
}

Json to_json(const AxisCredibility& a) {
  Json j;
  j["rms"] = std::isfinite(a.rms) ? Json(a.rms) : Json(nullptr);
  j["mse"] = std::isfinite(a.mse) ? Json(a.mse) : Json(nullptr);
  j["contrast"] = std::isfinite(a.contrast) ? Json(a.contrast) : Json(nullptr);
  j["polarity"] = std::isfinite(a.polarity) ? Json(a.polarity) : Json(nullptr);
  j["rival"] = std::isfinite(a.rival) ? Json(a.rival) : Json(nullptr);
  j["rival_window"] = std::isfinite(a.rival) && std::isfinite(a.rival_window) ? Json(a.rival_window) : Json(nullptr);
  j["depth_balance"] = std::isfinite(a.depth_balance) ? Json(a.depth_balance) : Json(nullptr);
  j["depth"] = std::isfinite(a.depth) ? Json(a.depth) : Json(nullptr);
  j["trusted"] = a.trusted;
  j["variance"] = (a.trusted && a.variance) ? Json(*a.variance) : Json(nullptr);
  j["innovation"] = std::isfinite(a.innovation) ? Json(a.innovation) : Json(nullptr);
  return j;
}

Json to_json(const CredibilityResult& r) {
  Json j;
  j["x"] = to_json(r.x);
  j["y"] = to_json(r.y);
  j["theta"] = to_json(r.theta);
  j["prior_distance"] = std::isfinite(r.prior_distance) ? Json(r.prior_distance) : Json(nullptr);
  j["correlation"] = r.correlation ? Json{{"xy", (*r.correlation)[0]}, {"xtheta", (*r.correlation)[1]},
                                          {"ytheta", (*r.correlation)[2]}}
                                   : Json(nullptr);
  return j;
}

// ---- one match ----------------------------------------------------------------------------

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

bool match_trusted(const CredibilityResult& c) { return c.theta.trusted && c.x.trusted && c.y.trusted; }

}  // namespace tileloc
