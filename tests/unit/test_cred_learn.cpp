#include <doctest/doctest.h>

#include "approx.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>

#include "tileloc/cred/learn.hpp"
#include "tileloc/core/errors.hpp"

using namespace tileloc;
using tileloc_test::rel;

namespace {

ConfidenceFunction spike(double start, double step, size_t n, double period, size_t at, double floor_v,
                         std::optional<size_t> second = std::nullopt) {
  ConfidenceFunction f;
  f.start = start;
  f.step = step;
  f.period = period;
  f.values.assign(n, floor_v);
  f.values[at] = 10;
  if (at > 0) f.values[at - 1] = 4;
  if (at + 1 < n) f.values[at + 1] = 4;
  if (second) f.values[*second] = 9;
  return f;
}

Json match_record(long long frame, const Pose2& pose, const ConfidenceFunction& th, const ConfidenceFunction& x,
                  const ConfidenceFunction& y, bool ok = true) {
  Json r;
  r["version"] = 1;
  r["frame"] = frame;
  Json m;
  m["ok"] = ok;
  if (ok) m["pose"] = Json{{"x", pose.x}, {"y", pose.y}, {"theta", pose.theta}};
  m["conf"] = Json{{"theta", th.to_json()}, {"x", x.to_json()}, {"y", y.to_json()}};
  r["match"] = m;
  return r;
}

// A tracked match's prior: the pose, with a covariance of var on the diagonal (1 mm, 0.06 deg).
void set_prior(Json& rec, const Pose2& p, double var = 1e-6) {
  rec["match"]["prior"] =
      Json{{"x", p.x}, {"y", p.y}, {"theta", p.theta}, {"cov", {var, 0, 0, 0, var, 0, 0, 0, var}}};
}

}  // namespace

TEST_CASE("cred_learn: threshold search on a separable set") {
  // goods: rms 0.10..0.19, mse 1e-5..1.9e-5; bads: rms 0.30.. or mse 1e-3..
  std::vector<double> r, m;
  std::vector<bool> g;
  for (int i = 0; i < 10; ++i) r.push_back(0.10 + 0.01 * i), m.push_back(1e-5 * (1 + 0.1 * i)), g.push_back(true);
  for (int i = 0; i < 5; ++i) r.push_back(0.30 + 0.05 * i), m.push_back(1.5e-5), g.push_back(false);  // rms keeps out
  for (int i = 0; i < 5; ++i) r.push_back(0.12), m.push_back(1e-3 * (1 + i)), g.push_back(false);    // mse keeps out
  const auto c = choose_thresholds(r, m, g, 0.5);
  CHECK(c.trusted_good == 10);
  CHECK(c.lost_good == 0);
  CHECK(c.rms_max == doctest::Approx(0.19 + 0.5 * (0.30 - 0.19)));
  CHECK(c.mse_max == rel(std::sqrt(1.9e-5 * 1e-3)));
  // margin 0: tight on the goods
  const auto t = choose_thresholds(r, m, g, 0.0);
  CHECK(t.rms_max == doctest::Approx(0.19));
  CHECK(t.mse_max == rel(1.9e-5));
  // no bad passes, every good passes
  for (size_t i = 0; i < r.size(); ++i) CHECK((r[i] <= c.rms_max && m[i] <= c.mse_max) == g[i]);
}

TEST_CASE("cred_learn: overlapping set trusts no bad and as many goods as possible") {
  std::vector<double> r{0.1, 0.2, 0.3, 0.4, 0.25, 0.5};
  std::vector<double> m{1, 1, 1, 1, 1, 1};
  std::vector<bool> g{true, true, true, true, false, false};
  const auto c = choose_thresholds(r, m, g, 0.5);
  CHECK(c.trusted_good == 2);
  CHECK(c.lost_good == 2);
  CHECK(c.rms_max < 0.25);
  CHECK(c.rms_max >= 0.2);
  // no goods: nothing trusted
  const auto n = choose_thresholds({0.1}, {1.0}, {false}, 0.5);
  CHECK(n.trusted_good == 0);
  CHECK(n.rms_max == 0);
}

TEST_CASE("cred_learn: a contrast bound keeps out bads that look good to rms and mse") {
  // goods: rms 0.10..0.48, mse 1e-5, contrast 2.0..3.9; bad A sits inside the goods' rms and mse
  // (a wrong peak as clear as a right one) but at contrast 1.3; bad B has rms 0.6.
  std::vector<double> r, m, k;
  std::vector<bool> g;
  for (int i = 0; i < 20; ++i)
    r.push_back(0.10 + 0.02 * i), m.push_back(1e-5), k.push_back(2.0 + 0.1 * i), g.push_back(true);
  r.push_back(0.30), m.push_back(1e-5), k.push_back(1.3), g.push_back(false);
  r.push_back(0.60), m.push_back(1e-5), k.push_back(3.0), g.push_back(false);
  // rms and mse alone must stop below bad A: the ten goods from rms 0.30 on are lost
  const auto two = choose_thresholds(r, m, g, 0.5);
  CHECK(two.trusted_good == 10);
  CHECK(two.rms_max < 0.30);
  // with the contrast: every good, the bound geometrically halfway from 2.0 down to 1.3
  const auto three = choose_thresholds(r, m, k, {}, g, 0.5);
  CHECK(three.trusted_good == 20);
  CHECK(three.lost_good == 0);
  CHECK(three.contrast_min == doctest::Approx(2.0 * std::sqrt(1.3 / 2.0)));
  CHECK(three.rms_max == doctest::Approx(0.48 + 0.5 * (0.60 - 0.48)));
  for (size_t i = 0; i < r.size(); ++i)
    CHECK((r[i] <= three.rms_max && m[i] <= three.mse_max && k[i] >= three.contrast_min) == g[i]);
  // a contrast that separates nothing: the bound still sits below the goods (towards 1), and
  // the search is the two-value one
  std::vector<double> k2(k.size(), 2.5);
  const auto flat = choose_thresholds(r, m, k2, {}, g, 0.5);
  CHECK(flat.trusted_good == two.trusted_good);
  CHECK(flat.rms_max == doctest::Approx(two.rms_max));
  CHECK(flat.contrast_min == doctest::Approx(2.5 * std::sqrt(1.0 / 2.5)));
  // no contrasts at all (NaN): no bound
  std::vector<double> none(k.size(), std::numeric_limits<double>::quiet_NaN());
  const auto off = choose_thresholds(r, m, none, none, g, 0.5);
  CHECK(off.contrast_min == 0);
  CHECK(off.trusted_good == two.trusted_good);
}

TEST_CASE("cred_learn: a rival-peak bound keeps out a distracter that won") {
  // goods: rival 0.05..0.62; bad A looks good to rms, mse and contrast but has a rival of 0.95
  // (the grid's own peak, nearly as high as the distracter's that won); bad B has rms 0.6.
  std::vector<double> r, m, k, q;
  std::vector<bool> g;
  for (int i = 0; i < 20; ++i)
    r.push_back(0.10 + 0.02 * i), m.push_back(1e-5), k.push_back(3.0), q.push_back(0.05 + 0.03 * i), g.push_back(true);
  r.push_back(0.30), m.push_back(1e-5), k.push_back(3.0), q.push_back(0.95), g.push_back(false);
  r.push_back(0.60), m.push_back(1e-5), k.push_back(3.0), q.push_back(0.10), g.push_back(false);
  const auto c = choose_thresholds(r, m, k, q, g, 0.5);
  CHECK(c.trusted_good == 20);
  CHECK(c.rival_max == doctest::Approx(0.62 + 0.5 * (0.95 - 0.62)));
  CHECK(c.rms_max == doctest::Approx(0.48 + 0.5 * (0.60 - 0.48)));
  for (size_t i = 0; i < r.size(); ++i)
    CHECK((r[i] <= c.rms_max && m[i] <= c.mse_max && k[i] >= c.contrast_min && q[i] <= c.rival_max) == g[i]);
  // without rivals the rms threshold has to stop below bad A
  const auto no_rival = choose_thresholds(r, m, k, {}, g, 0.5);
  CHECK(no_rival.trusted_good == 10);
  CHECK(no_rival.rival_max == 1);
}

TEST_CASE("cred_learn: a polarity bound keeps out fits one edge off") {
  // goods: polarity 0.45..0.93; bad A looks good to rms, mse, contrast and rival but has a
  // polarity of -0.3 (a fit on the wrong edges); bad B has rms 0.6 and a good polarity.
  std::vector<double> r, m, k, q, s;
  std::vector<bool> g;
  for (int i = 0; i < 20; ++i)
    r.push_back(0.10 + 0.02 * i), m.push_back(1e-5), k.push_back(3.0), q.push_back(0.2), s.push_back(0.45 + 0.025 * i),
        g.push_back(true);
  r.push_back(0.30), m.push_back(1e-5), k.push_back(3.0), q.push_back(0.2), s.push_back(-0.3), g.push_back(false);
  r.push_back(0.60), m.push_back(1e-5), k.push_back(3.0), q.push_back(0.2), s.push_back(0.8), g.push_back(false);
  const auto c = choose_thresholds(r, m, k, q, s, g, 0.5);
  CHECK(c.trusted_good == 20);
  CHECK(c.polarity_min == doctest::Approx(0.45 - 0.5 * (0.45 + 0.3)));
  CHECK(c.rms_max == doctest::Approx(0.48 + 0.5 * (0.60 - 0.48)));
  for (size_t i = 0; i < r.size(); ++i)
    CHECK((r[i] <= c.rms_max && m[i] <= c.mse_max && s[i] >= c.polarity_min) == g[i]);
  // without polarities the rms threshold has to stop below bad A
  const auto none = choose_thresholds(r, m, k, q, {}, g, 0.5);
  CHECK(none.trusted_good == 10);
  CHECK(none.polarity_min == -1);
  // a NaN polarity (a match from a plan-view image) passes any bound
  s[20] = std::numeric_limits<double>::quiet_NaN();
  const auto nan = choose_thresholds(r, m, k, q, s, g, 0.5);
  CHECK(nan.trusted_good == 10);
  // no bad below the goods: the bound moves towards 0
  r[20] = 0.9;
  s[20] = -0.3;
  const auto free = choose_thresholds(r, m, k, q, s, g, 0.5);
  CHECK(free.trusted_good == 20);
  CHECK(free.polarity_min < 0.45);
  // the quantile floor: at least the goods' 10% quantile (index floor(0.1 * 19) = 1 of the 20
  // sorted goods: 0.475), whatever the gap rule gives; the good below it (0.45) is no longer
  // trusted, nor would a bad be that no training bad resembled (an unseen failure)
  const auto floored = choose_thresholds(r, m, k, q, s, g, 0.5, 0.1);
  CHECK(floored.polarity_min == doctest::Approx(0.475));
  CHECK(floored.trusted_good == 19);
  // a quantile below the gap rule's bound changes nothing
  const auto low = choose_thresholds(r, m, k, q, s, g, 0.5, 0.0);
  CHECK(low.polarity_min == free.polarity_min);
  CHECK(low.trusted_good == free.trusted_good);
}

TEST_CASE("cred_learn: learn on constructed records with a known failure mode") {
  const double P = 12 * kInch;
  LearnOptions opt;
  std::vector<CredSample> samples;
  for (int f = 0; f < 40; ++f) {
    const bool bad = f % 4 == 3;  // a distracter: second strong x peak, and the estimate took it
    const Pose2 truth{1.0 + 0.01 * f, 0.5, 0.02};
    const double ex = bad ? 0.05 : 0.002 * ((f % 3) - 1);
    const Pose2 est{truth.x + ex, truth.y, truth.theta};
    auto th = spike(-0.015, 0.00175, 21, 0, 11, 0.3);
    auto x = spike(0, P / 100, 100, P, 20, 0.05, bad ? std::optional<size_t>(70) : std::nullopt);
    auto y = spike(0, P / 100, 100, P, 60, 0.3);
    Json rec = match_record(f, est, th, x, y);
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label));
  }
  // one frame without a result
  {
    auto th = spike(-0.015, 0.00175, 21, 0, 11, 0.3);
    auto x = spike(0, P / 100, 100, P, 20, 0.3);
    Json rec = match_record(99, {}, th, x, x, false);
    samples.push_back(make_sample(rec, Where{"t.jsonl", 99}, {}, opt.label));
  }
  CHECK(samples[3].good[kAxisX] == false);
  CHECK(samples[0].good[kAxisX] == true);
  CHECK(samples[0].err[kAxisX] == doctest::Approx(-0.002));
  const LearnResult r = learn_credibility(samples, opt);
  CHECK(r.samples == 41);
  CHECK(r.not_ok == 1);
  const auto& sx = r.axes[kAxisX];
  CHECK(sx.good == 30);
  CHECK(sx.bad == 10);
  CHECK(sx.trusted_bad == 0);
  CHECK(sx.trusted_good == 30);
  CHECK(sx.separable);
  CHECK(sx.mse_separates);
  CHECK(sx.variance_estimated);
  // errors are -2, 0, 2 mm: mean square = 8/3 mm^2 (approximately, by the mix of frames)
  CHECK(r.params.x.variance == rel(2.7e-6, 0.1));
  CHECK(r.axes[kAxisTheta].bad == 0);
  CHECK_FALSE(r.axes[kAxisTheta].notes.empty());  // "no bad measurements"
  // learned params applied to the records give the same flags
  for (size_t i = 0; i < 40; ++i) CHECK(r.assessed[i].x.trusted == samples[i].good[kAxisX]);
  CHECK_FALSE(r.assessed[40].theta.trusted);
  const Json rep = learn_report(r, opt);
  CHECK(rep["axes"]["x"]["confusion"]["trusted_bad"] == 0);
  CHECK(rep["axes"]["x"]["confusion"]["untrusted_bad"] == 10);
  CHECK(rep["no_result"] == 1);
  const Json pj = learned_params_json(r, opt);
  const auto back = CredibilityParams::from_json(pj);
  CHECK(back.x.mse_max == doctest::Approx(r.params.x.mse_max));

  const auto dir = std::filesystem::temp_directory_path() / "tileloc_test_cred_learn";
  write_learn_plots(dir, samples, r, opt, 20);
  CHECK(std::filesystem::exists(dir / "hist_x_mse.svg"));
  CHECK(std::filesystem::exists(dir / "histograms.svg"));
  CHECK(std::filesystem::exists(dir / "scatter_theta.svg"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("cred_learn: mod-space and world labels, alias errors") {
  const double P = 12 * kInch;
  LabelOptions lo;
  auto th = spike(-0.015, 0.00175, 21, 0, 11, 0);
  auto x = spike(0, P / 100, 100, P, 20, 0);
  const Pose2 truth{1.0, 0.5, 0.0};
  Json rec = match_record(1, {1.0 + P + 0.001, 0.5, deg2rad(90.2)}, th, x, x);
  auto s = make_sample(rec, Where{"a", 1}, truth, lo);
  CHECK(s.good[kAxisX]);  // right modulo the tile
  CHECK(s.err[kAxisX] == doctest::Approx(0.001));
  CHECK(s.world_err[kAxisX] == doctest::Approx(P + 0.001));
  CHECK(s.good[kAxisTheta]);  // 90 deg symmetry of square tiles
  lo.world_error = true;
  s = make_sample(rec, Where{"a", 1}, truth, lo);
  CHECK_FALSE(s.good[kAxisX]);
  CHECK_FALSE(s.good[kAxisTheta]);
}

TEST_CASE("cred_learn: bad input is reported with its position") {
  const Where w{"m.jsonl", 7};
  Json no_match = Json{{"version", 1}, {"frame", 1}};
  CHECK_THROWS_AS(read_match(no_match, w), InputError);
  try {
    read_match(no_match, w);
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("m.jsonl:7") != std::string::npos);
    CHECK(e.field() == "match");
  }
  Json empty = Json::parse(R"({"match":{"ok":true,"pose":{"x":0,"y":0,"theta":0},
     "conf":{"theta":{"start":0,"step":0.1,"period":0,"values":[]},
             "x":{"start":0,"step":0.1,"period":0,"values":[1]},"y":{"start":0,"step":0.1,"period":0,"values":[1]}}}})");
  CHECK_THROWS_AS(read_match(empty, w), InputError);
  Json no_conf = Json::parse(R"({"match":{"ok":true,"pose":{"x":0,"y":0,"theta":0}}})");
  CHECK_THROWS_AS(read_match(no_conf, w), InputError);
  // not ok without conf: fine, all untrusted, null values
  Json not_ok = Json::parse(R"({"match":{"ok":false,"reason":"too few edge points"}})");
  CredibilityParams p;
  const auto r = add_cred(not_ok, w, p);
  CHECK_FALSE(r.theta.trusted);
  CHECK(not_ok["cred"]["x"]["rms"].is_null());
  CHECK(not_ok["cred"]["theta"]["variance"].is_null());
  // not ok with conf: values reported, still untrusted
  const double P = 0.3048;
  Json nc = match_record(2, {}, spike(-0.015, 0.00175, 21, 0, 11, 0), spike(0, P / 100, 100, P, 20, 0),
                         spike(0, P / 100, 100, P, 20, 0), false);
  const auto r2 = add_cred(nc, w, p);
  CHECK_FALSE(r2.x.trusted);
  CHECK(nc["cred"]["x"]["rms"].is_number());
  // existing fields keep their order, cred appended last
  CHECK((--nc.end()).key() == "cred");
}

TEST_CASE("cred_learn: marginal errors are left out of the threshold search") {
  const double P = 12 * kInch;
  LearnOptions opt;
  opt.label.bad_x = 1.0 * kInch;  // good <= 0.5 in, bad > 1 in
  std::vector<CredSample> samples;
  for (int f = 0; f < 20; ++f) {
    const Pose2 truth{1.0, 0.5, 0.0};
    // frames 0-9 clean and right; 10-14 a marginal 0.7 in error with a second peak (would force
    // the thresholds down if it counted as bad); 15-19 gross errors with a flat function
    const double ex = f < 10 ? 0.001 : f < 15 ? 0.7 * kInch : 3 * kInch;
    auto th = spike(-0.015, 0.00175, 21, 0, 11, 0.0);
    auto x = f < 15 ? spike(0, P / 100, 100, P, 20, 0.0, f >= 10 ? std::optional<size_t>(26) : std::nullopt)
                    : spike(0, P / 100, 100, P, 20, 8.0);
    auto y = spike(0, P / 100, 100, P, 60, 0.0);
    samples.push_back(make_sample(match_record(f, {truth.x + ex, truth.y, 0}, th, x, y), Where{"m", f + 1}, truth,
                                  opt.label));
  }
  CHECK(samples[12].good[kAxisX] == false);
  CHECK(samples[12].bad[kAxisX] == false);
  CHECK(samples[17].bad[kAxisX] == true);
  const LearnResult r = learn_credibility(samples, opt);
  const auto& sx = r.axes[kAxisX];
  CHECK(sx.marginal == 5);
  CHECK(sx.good == 10);
  CHECK(sx.bad == 5);
  CHECK(sx.trusted_bad == 0);
  CHECK(sx.trusted_good == 10);
  CHECK(sx.trusted_marginal + sx.untrusted_marginal == 5);
  const Json rep = learn_report(r, opt);
  CHECK(rep["axes"]["x"]["marginal"]["n"] == 5);
}

TEST_CASE("cred_learn: the variance model's exponents of sigma and contrast are fitted to the errors") {
  // x errors drawn from N(0, var) with var = 2e-3 * sigma^1.5 * contrast^-1 (sigma 0.2-1.6 mm,
  // contrast 1.2-4.8: errors of 0.3-1.8 mm): the fit recovers the exponents within about three
  // of their standard errors (0.09 for sigma, 0.1 for the contrast over 600 samples).
  const double P = 12 * kInch;
  LearnOptions opt;
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<CredSample> samples;
  for (int f = 0; f < 600; ++f) {
    const Pose2 truth{1.0 + 0.001 * f, 0.5, 0.02};
    const double sigma = 0.0002 * std::pow(8.0, unit(rng)), contrast = 1.2 * std::pow(4.0, unit(rng));
    const double var = 2e-3 * std::pow(sigma, 1.5) / contrast;
    const Pose2 est{truth.x + std::sqrt(var) * normal(rng), truth.y, truth.theta};
    Json rec = match_record(f, est, spike(-0.015, 0.00175, 21, 0, 11, 0.3), spike(0, P / 100, 100, P, 20, 0.05),
                            spike(0, P / 100, 100, P, 60, 0.3));
    rec["match"]["refine"] = Json{{"sigma_x", sigma}, {"sigma_y", 0.0005}, {"sigma_theta", 1e-4},
                                  {"contrast_x", contrast}, {"contrast_y", 3.0}};
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label));
  }
  const LearnResult r = learn_credibility(samples, opt);
  REQUIRE(r.axes[kAxisX].trusted_good + r.axes[kAxisX].trusted_marginal == 600);
  const AxisCredibilityParams& x = r.params.x;
  CHECK(x.variance_sigma_exponent == doctest::Approx(1.5).epsilon(0.2));
  CHECK(x.variance_contrast_exponent == doctest::Approx(-1.0).epsilon(0.3));
  // the model's variance at the middle of the sample (sigma 0.57 mm, contrast 2.4) within 25% (its
  // standard error there is about 6%, and the exponents' errors add a little)
  const double s = 0.0002 * std::sqrt(8.0), c = 2.4;
  CHECK(trusted_variance(x, s, c) == doctest::Approx(2e-3 * std::pow(s, 1.5) / c).epsilon(0.25));
  // y: sigma and contrast the same in every sample: both exponents held (2 and 0)
  CHECK(r.params.y.variance_sigma_exponent == 2);
  CHECK(r.params.y.variance_contrast_exponent == 0);
  // held exponents (tilecred learn --fixed-exponents): the scale of sigma^2 alone
  LearnOptions fixed = opt;
  fixed.fit_variance_exponents = false;
  const LearnResult q = learn_credibility(samples, fixed);
  CHECK(q.params.x.variance_sigma_exponent == 2);
  CHECK(q.params.x.variance_contrast_exponent == 0);
  double se = 0, ss = 0;
  for (const auto& smp : samples) se += smp.err[kAxisX] * smp.err[kAxisX], ss += smp.sigma[kAxisX] * smp.sigma[kAxisX];
  CHECK(q.params.x.variance_scale == doctest::Approx(se / ss));
  // a contrast exponent makes a frame without a contrast fall back to the constant variance
  CHECK(trusted_variance(x, s, std::numeric_limits<double>::quiet_NaN()) == x.variance);
}

TEST_CASE("cred_learn: the variance model fits heavy-tailed heading errors whose sigmas are small numbers") {
  // theta errors from a Student t (4 degrees of freedom, scaled to unit variance) with
  // var = 0.05 * sigma^1.4 * contrast^-0.6, sigma 0.3-2 mrad: log sigma about -7 (the fit takes
  // the logs about their means), the errors' tails long; the fit must converge (no "did not
  // fit" note, which would hold the exponents at 2 and 0) and recover the model.
  const double P = 12 * kInch;
  LearnOptions opt;
  std::mt19937 rng(5);
  std::student_t_distribution<double> t4(4.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<CredSample> samples;
  for (int f = 0; f < 800; ++f) {
    const Pose2 truth{1.0 + 0.001 * f, 0.5, 0.02};
    const double sigma = 3e-4 * std::pow(6.6, unit(rng)), contrast = 1.2 * std::pow(3.0, unit(rng));
    const double var = 0.05 * std::pow(sigma, 1.4) * std::pow(contrast, -0.6);
    const double e = std::clamp(std::sqrt(var / 2.0) * t4(rng), -0.008, 0.008);  // t4's variance is 2
    const Pose2 est{truth.x, truth.y, truth.theta + e};
    Json rec = match_record(f, est, spike(-0.015, 0.00175, 21, 0, 11, 0.3), spike(0, P / 100, 100, P, 20, 0.05),
                            spike(0, P / 100, 100, P, 60, 0.3));
    rec["match"]["refine"] = Json{{"sigma_x", 0.0005}, {"sigma_y", 0.0005}, {"sigma_theta", sigma},
                                  {"contrast_x", contrast}, {"contrast_y", contrast}};
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label));
  }
  const LearnResult r = learn_credibility(samples, opt);
  const AxisCredibilityParams& th = r.params.theta;
  for (const std::string& note : r.axes[kAxisTheta].notes) CHECK(note.find("did not fit") == std::string::npos);
  CHECK(th.variance_sigma_exponent == doctest::Approx(1.4).epsilon(0.25));
  CHECK(th.variance_contrast_exponent == doctest::Approx(-0.6).epsilon(0.6));
  const double s = 3e-4 * std::sqrt(6.6), c = 1.2 * std::sqrt(3.0);
  CHECK(trusted_variance(th, s, c) == doctest::Approx(0.05 * std::pow(s, 1.4) * std::pow(c, -0.6)).epsilon(0.3));
}

TEST_CASE("cred_learn: the variance scale of the sigmas makes the assigned variances add up to the squared errors") {
  // Every error is twice its frame's sigma (sigmas 1, 2 and 3 mm): the scale is 4, a trusted
  // frame gets 4 sigma^2, and the constant variance stays the mean squared error.
  const double P = 12 * kInch;
  LearnOptions opt;
  auto make = [&](bool all_sigmas, double error_factor = 2) {
    std::vector<CredSample> samples;
    for (int f = 0; f < 30; ++f) {
      const Pose2 truth{1.0 + 0.01 * f, 0.5, 0.02};
      const double sigma = 0.001 * (1 + f % 3), ex = (f % 2 ? error_factor : -error_factor) * sigma;
      const Pose2 est{truth.x + ex, truth.y, truth.theta};
      Json rec = match_record(f, est, spike(-0.015, 0.00175, 21, 0, 11, 0.3), spike(0, P / 100, 100, P, 20, 0.05),
                              spike(0, P / 100, 100, P, 60, 0.3));
      if (all_sigmas || f != 7) {
        rec["match"]["refine"]["sigma_x"] = sigma;
        rec["match"]["refine"]["sigma_y"] = 0.0005;
        rec["match"]["refine"]["sigma_theta"] = 1e-4;
      }
      samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label));
    }
    return samples;
  };
  const auto samples = make(true);
  CHECK(samples[4].sigma[kAxisX] == doctest::Approx(0.002));
  const LearnResult r = learn_credibility(samples, opt);
  REQUIRE(r.axes[kAxisX].trusted_good == 30);
  CHECK(r.params.x.variance_scale == doctest::Approx(4.0));
  CHECK(r.params.x.variance == rel(4 * (1 + 4 + 9) / 3.0 * 1e-6));
  REQUIRE(r.assessed[5].x.variance);
  CHECK(*r.assessed[5].x.variance == rel(4 * 0.003 * 0.003));
  CHECK(*r.assessed[6].x.variance == rel(4 * 0.001 * 0.001));
  // applied from the params file to a record: the same variance
  CHECK(r.params.x.variance_sigma_exponent == doctest::Approx(2.0));
  CHECK(r.params.x.variance_contrast_exponent == 0);  // every sample has the same contrast
  CHECK(trusted_variance(r.params.x, 0.003, 1.5) == rel(4 * 0.003 * 0.003));
  CHECK(trusted_variance(r.params.x, std::numeric_limits<double>::quiet_NaN(), 1.5) == r.params.x.variance);
  // one frame without sigmas: constant variance only, and a note says so
  const LearnResult c = learn_credibility(make(false), opt);
  CHECK(c.params.x.variance_scale == 0);
  bool noted = false;
  for (const auto& n : c.axes[kAxisX].notes) noted |= n.find("no fit sigma") != std::string::npos;
  CHECK(noted);
  // --constant-variance
  LearnOptions constant = opt;
  constant.scaled_variance = false;
  CHECK(learn_credibility(samples, constant).params.x.variance_scale == 0);
  // too few samples for a variance, or no error at all: no scale either, and one note says why
  LearnOptions few = opt;
  few.min_variance_samples = 1000;
  for (const LearnResult& f : {learn_credibility(samples, few), learn_credibility(make(true, 0), opt)}) {
    CHECK(f.params.x.variance_scale == 0);
    int variance_notes = 0;
    for (const auto& n : f.axes[kAxisX].notes)
      variance_notes += n.find("variance") != std::string::npos || n.find("sigma") != std::string::npos;
    CHECK(variance_notes == 1);
  }
}

TEST_CASE("cred apply: a prior with a covariance gates the match; a malformed one names the field") {
  // a spike-shaped match, trusted by the default thresholds, 30 mm from a prior of 1 mm
  Json rec = Json::parse(R"({"frame": 1, "match": {"ok": true, "pose": {"x": 1.03, "y": 2.0, "theta": 0.1},
    "prior": {"x": 1.0, "y": 2.0, "theta": 0.1, "cov": [1e-6, 0, 0, 0, 1e-6, 0, 0, 0, 1e-8]},
    "conf": {"theta": {"start": 0.0, "step": 0.001, "period": 0, "values": [0, 0, 5, 0, 0]},
             "x": {"start": 0.0, "step": 0.003, "period": 0.3048, "values": [0, 0, 5, 0, 0]},
             "y": {"start": 0.0, "step": 0.003, "period": 0.3048, "values": [0, 0, 5, 0, 0]}}}})");
  CredibilityParams p;
  p.x.mse_max = p.y.mse_max = 1;
  p.theta.mse_max = 1;
  const Where w{"m.jsonl", 7};
  p.prior_gate = 0;
  CredibilityResult r = assess_match(read_match(rec, w), p);
  REQUIRE(r.theta.trusted);
  REQUIRE(r.x.trusted);
  CHECK(r.prior_distance > 4);
  p.prior_gate = 4;
  r = assess_match(read_match(rec, w), p);
  CHECK_FALSE(r.x.trusted);
  CHECK_FALSE(r.theta.trusted);
  const Json j = to_json(r);
  CHECK(j["prior_distance"].get<double>() > 4);
  // without the covariance the record's prior is not a test
  Json plain = rec;
  plain["match"]["prior"].erase("cov");
  CHECK(assess_match(read_match(plain, w), p).x.trusted);
  CHECK(to_json(assess_match(read_match(plain, w), p))["prior_distance"].is_null());
  Json bad = rec;
  bad["match"]["prior"]["cov"] = Json::array({1, 2, 3});
  try {
    read_match(bad, w);
    FAIL("short covariance accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("m.jsonl:7") != std::string::npos);
    CHECK(std::string(e.what()).find("match.prior.cov") != std::string::npos);
  }
  bad["match"]["prior"]["cov"] = Json::array({-1, 0, 0, 0, 1, 0, 0, 0, 1});
  CHECK_THROWS_AS(read_match(bad, w), InputError);
}

namespace {
// 40 tracked and 20 untracked good x measurements whose x confidence functions sit on floors of
// 0 to 1 (rms and mse growing with it), and 5 untracked and 5 tracked bad ones 3 in off that look
// like the goods of floor 0.5: the untracked bads force the thresholds below the goods above
// 0.5. The tracked bads' priors lie at the truth (prior_at_truth: the gate sees the 3 in jump)
// or at their own wrong pose (the gate sees nothing).
std::vector<CredSample> tracked_set(const LearnOptions& opt, bool prior_at_truth, std::vector<size_t>& tracked_bads) {
  const double P = 12 * kInch;
  std::vector<CredSample> samples;
  auto add = [&](long long f, double floor_v, double ex, bool tracked, bool prior_at_estimate) {
    const Pose2 truth{1.0 + 0.01 * static_cast<double>(f), 0.5, 0.0};
    const Pose2 est{truth.x + ex, truth.y, 0.0};
    Json rec = match_record(f, est, spike(-0.015, 0.00175, 21, 0, 11, 0.0), spike(0, P / 100, 100, P, 20, floor_v),
                            spike(0, P / 100, 100, P, 60, 0.0));
    if (tracked) {
      const Pose2 pr = prior_at_estimate ? est : truth;
      set_prior(rec, pr);
    }
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label));
  };
  long long f = 0;
  for (int i = 0; i < 40; ++i, ++f) add(f, 0.025 * i, (i % 5 - 2) * 0.0005, true, false);
  for (int i = 0; i < 20; ++i, ++f) add(f, 0.05 * i, (i % 5 - 2) * 0.0005, false, false);
  for (int i = 0; i < 5; ++i, ++f) add(f, 0.5, 3 * kInch, false, false);
  for (int i = 0; i < 5; ++i, ++f) tracked_bads.push_back(samples.size()), add(f, 0.5, 3 * kInch, true, !prior_at_truth);
  return samples;
}
}  // namespace

TEST_CASE("cred_learn: tracked thresholds leave to the prior gate the failures it rejects") {
  LearnOptions opt;
  std::vector<size_t> bads;
  const std::vector<CredSample> samples = tracked_set(opt, true, bads);
  const LearnResult r = learn_credibility(samples, opt);
  REQUIRE(r.tracked_learned);
  REQUIRE(r.params.tracked);
  CHECK(r.tracked_samples == 45);
  const AxisThresholds& tx = (*r.params.tracked)[kAxisX];
  // the untracked bads hold the axes' own x thresholds below them; the tracked ones do not
  const double bad_rms = samples[bads[0]].rms[kAxisX];
  CHECK(r.params.x.rms_max < bad_rms);
  CHECK(tx.rms_max > bad_rms);
  CHECK(r.left_to_gate[kAxisX] == 5);
  // every tracked good is trusted; the tracked bads pass the thresholds and the gate rejects them
  const AxisLearnStats& st = r.tracked_axes[kAxisX];
  CHECK(st.good == 40);
  CHECK(st.trusted_good == 40);
  CHECK(st.trusted_bad == 0);
  CHECK(st.untrusted_bad == 5);
  CHECK(r.gated == 5);
  for (size_t i : bads) {
    CHECK(r.assessed[i].prior_gated);
    CHECK_FALSE(r.assessed[i].x.trusted);
  }
  // over all: no bad trusted, and more goods than the axes' own thresholds alone would trust
  CHECK(r.axes[kAxisX].trusted_bad == 0);
  CHECK(r.axes[kAxisX].trusted_good > 40);
  CHECK(r.axes[kAxisX].trusted_good < 60);
  // the same params, applied as tilecred does: a tracked record with a tight prior gets the
  // tracked thresholds; one whose prior is wider than the gate can use (the bad tolerance, 1/2 in
  // or 0.5 deg, over the gate 4) and one without a covariance get the axes' own
  CHECK(r.params.tracked_position_std_max == doctest::Approx(0.5 * kInch / 4));
  CHECK(r.params.tracked_heading_std_max == doctest::Approx(deg2rad(0.5) / 4));
  const std::array<double, 9> tight{1e-6, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6};
  std::array<double, 9> wide = tight;
  wide[4] = 0.004 * 0.004;  // y: 4 mm
  const CredibilityParams tp = r.params.for_match(&tight), up = r.params.for_match(nullptr),
                          wp = r.params.for_match(&wide);
  CHECK(tp.x.rms_max == tx.rms_max);
  CHECK(up.x.rms_max == r.params.x.rms_max);
  CHECK(wp.x.rms_max == r.params.x.rms_max);
  CHECK(tp.x.variance_scale == r.params.x.variance_scale);
  // the file keeps them
  const CredibilityParams back = CredibilityParams::from_json(learned_params_json(r, opt), "p.json");
  REQUIRE(back.tracked);
  CHECK((*back.tracked)[kAxisX].rms_max == tx.rms_max);
  CHECK(back.tracked_position_std_max == r.params.tracked_position_std_max);
  CHECK(back.tracked_heading_std_max == r.params.tracked_heading_std_max);
  CHECK((*back.tracked)[kAxisTheta].mse_max == (*r.params.tracked)[kAxisTheta].mse_max);
  const Json rep = learn_report(r, opt);
  CHECK(rep["tracked"]["axes"]["x"]["left_to_gate"] == 5);
  CHECK(rep["tracked"]["axes"]["x"]["confusion"]["trusted_bad"] == 0);
  // without tracked learning, one set for all
  LearnOptions one = opt;
  one.learn_tracked = false;
  const LearnResult r1 = learn_credibility(samples, one);
  CHECK_FALSE(r1.params.tracked);
  CHECK(r1.axes[kAxisX].trusted_bad == 0);
  CHECK(r1.axes[kAxisX].trusted_good < r.axes[kAxisX].trusted_good);
  // a good measurement whose prior is 3 in off passes the thresholds and is gated: counted apart
  std::vector<CredSample> more = samples;
  {
    CredSample g = samples[0];
    g.prior->pose.x -= 3 * kInch;
    more.push_back(g);
  }
  {
    CredSample w = samples[1];
    w.prior->cov[0] = w.prior->cov[4] = 0.05 * 0.05;  // a lost tracker's prior: not a tracked sample
    w.prior->cov[8] = 0.035 * 0.035;
    more.push_back(w);
  }
  const LearnResult rg = learn_credibility(more, opt);
  CHECK(rg.tracked_samples == 46);
  CHECK(rg.axes[kAxisX].gated_good == 1);
  CHECK(rg.axes[kAxisTheta].gated_good == 6);  // and the good headings of the 5 frames gated for their x
  CHECK(rg.tracked_axes[kAxisX].gated_good == 1);
  CHECK(rg.gated == 6);
  CHECK(learn_report(rg, opt)["axes"]["x"]["gated_good"] == 1);
  // too few tracked samples for thresholds of their own
  LearnOptions few = opt;
  few.min_tracked_samples = 46;
  CHECK_FALSE(learn_credibility(samples, few).params.tracked);
}

TEST_CASE("cred_learn: a tracked failure that the gate lets through constrains the tracked thresholds") {
  LearnOptions opt;
  std::vector<size_t> bads;
  const std::vector<CredSample> samples = tracked_set(opt, false, bads);
  const LearnResult r = learn_credibility(samples, opt);
  REQUIRE(r.params.tracked);
  const double bad_rms = samples[bads[0]].rms[kAxisX];
  CHECK((*r.params.tracked)[kAxisX].rms_max < bad_rms);
  CHECK(r.left_to_gate[kAxisX] == 0);
  const AxisLearnStats& st = r.tracked_axes[kAxisX];
  CHECK(st.trusted_bad == 0);
  CHECK(st.untrusted_bad == 5);
  CHECK(st.trusted_good < 40);
  CHECK(st.trusted_good > 10);
  CHECK(r.gated == 0);
}

TEST_CASE("cred_learn: tracked thresholds are no tighter than the axes' own") {
  // no failure anywhere; the tracked goods' x functions all sit on low floors (0 to 0.2), the
  // untracked ones on floors up to 1: the tracked search alone would extrapolate from the
  // narrow set and untrust tracked matches that the axes' own thresholds trust
  const double P = 12 * kInch;
  LearnOptions opt;
  std::vector<CredSample> samples;
  for (int f = 0; f < 80; ++f) {
    const bool tracked = f < 40;
    const double floor_v = tracked ? 0.005 * f : 0.025 * (f - 40);
    const Pose2 truth{1.0, 0.5, 0.0}, est{1.0005, 0.5, 0.0};
    ConfidenceFunction x = spike(0, P / 100, 100, P, 20, 0.0);
    for (size_t j = 30; j < 100; j += 2) x.values[j] = 5 * floor_v;  // clutter the baseline does not remove
    Json rec = match_record(f, est, spike(-0.015, 0.00175, 21, 0, 11, 0.0), x, spike(0, P / 100, 100, P, 60, 0.0));
    if (tracked)
      set_prior(rec, truth);
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label));
  }
  const LearnResult r = learn_credibility(samples, opt);
  REQUIRE(r.params.tracked);
  CHECK(r.tracked_loosened);
  const AxisThresholds& tx = (*r.params.tracked)[kAxisX];
  CHECK(tx.rms_max == r.params.x.rms_max);
  CHECK(tx.mse_max >= r.params.x.mse_max);
  CHECK(r.tracked_axes[kAxisX].trusted_good == 40);
  CHECK(r.axes[kAxisX].trusted_good == 80);
  CHECK(learn_report(r, opt)["tracked"]["loosened"] == true);
}

TEST_CASE("cred params: tracked thresholds in the file; a bad one names its field") {
  const Json doc = Json::parse(R"({"version": 1, "x": {"rms_max": 0.4}, "tracked": {"x": {"rms_max": 0.6}, "y": {}}})");
  const CredibilityParams p = CredibilityParams::from_json(doc, "c.json");
  REQUIRE(p.tracked);
  CHECK((*p.tracked)[kAxisX].rms_max == 0.6);
  CHECK((*p.tracked)[kAxisX].mse_max == p.x.mse_max);  // absent: the axis's own
  CHECK((*p.tracked)[kAxisY].rms_max == p.y.rms_max);
  CHECK(std::isinf(p.tracked_position_std_max));  // absent: no bound
  const CredibilityParams b = CredibilityParams::from_json(
      Json::parse(R"({"tracked": {"position_std_max": 0.003, "heading_std_max": 0.002}})"), "c.json");
  CHECK(b.tracked_position_std_max == 0.003);
  CHECK(b.tracked_heading_std_max == 0.002);
  CHECK(CredibilityParams::from_json(b.to_json(), "c.json").tracked_heading_std_max == 0.002);
  // per axis: a prior tight in position but not in heading (after a turn) relaxes x and y only
  CredibilityParams c = b;
  c.theta.rms_max = 0.1;
  c.tracked = std::array<AxisThresholds, 3>{AxisThresholds{0.9, 1, 0, 1}, AxisThresholds{0.9, 1, 0, 1},
                                            AxisThresholds{0.9, 1, 0, 1}};
  const std::array<double, 9> turn{1e-6, 0, 0, 0, 1e-6, 0, 0, 0, 0.004 * 0.004};
  CHECK(c.tight_prior(turn) == std::array<bool, 3>{true, true, false});
  const CredibilityParams ct = c.for_match(&turn);
  CHECK(ct.x.rms_max == 0.9);
  CHECK(ct.y.rms_max == 0.9);
  CHECK(ct.theta.rms_max == 0.1);
  CHECK(CredibilityParams::from_json(p.to_json(), "c.json").tracked.has_value());
  CHECK_FALSE(CredibilityParams::from_json(Json::parse(R"({"version": 1})"), "c.json").tracked.has_value());
  for (const char* bad : {R"({"tracked": {"y": {"rms_max": -1}}})", R"({"tracked": {"y": {"mse_max": "a"}}})",
                          R"({"tracked": [1]})", R"({"tracked": {"heading_std_max": -1}})"}) {
    try {
      CredibilityParams::from_json(Json::parse(bad), "c.json");
      FAIL("accepted " << bad);
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find("c.json") != std::string::npos);
      CHECK(std::string(e.what()).find("tracked") != std::string::npos);
    }
  }
}

TEST_CASE("cred apply: a tracked record is tested against the tracked thresholds") {
  Json rec = Json::parse(R"({"frame": 1, "match": {"ok": true, "pose": {"x": 1.0, "y": 2.0, "theta": 0.1},
    "prior": {"x": 1.0, "y": 2.0, "theta": 0.1, "cov": [1e-6, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6]},
    "conf": {"theta": {"start": 0.0, "step": 0.001, "period": 0, "values": [0, 0, 5, 0, 0]},
             "x": {"start": 0.0, "step": 0.003, "period": 0.3048, "values": [0, 1, 5, 1, 0]},
             "y": {"start": 0.0, "step": 0.003, "period": 0.3048, "values": [0, 0, 5, 0, 0]}}}})");
  CredibilityParams p;
  p.x.mse_max = p.y.mse_max = p.theta.mse_max = 1;
  p.x.rms_max = 0.01;  // x untrusted by the axis's own threshold
  const Where w{"m.jsonl", 1};
  CHECK_FALSE(assess_match(read_match(rec, w), p).x.trusted);
  p.tracked = std::array<AxisThresholds, 3>{thresholds_of(p.x), thresholds_of(p.y), thresholds_of(p.theta)};
  (*p.tracked)[kAxisX].rms_max = 0.9;
  CHECK(assess_match(read_match(rec, w), p).x.trusted);
  // a prior too wide for the gate to protect: the axis's own threshold
  p.tracked_position_std_max = 0.0005;  // the prior's 1 mm is wider
  CHECK_FALSE(assess_match(read_match(rec, w), p).x.trusted);
  p.tracked_position_std_max = 0.002;
  CHECK(assess_match(read_match(rec, w), p).x.trusted);
  // without the prior's covariance the record is not tracked: the axis's own threshold
  Json plain = rec;
  plain["match"]["prior"].erase("cov");
  CHECK_FALSE(assess_match(read_match(plain, w), p).x.trusted);
}

TEST_CASE("cred_learn: a sample's rival is the one tilecred tests, and the whole period's beside it") {
  // x: the peak at index 10 and a rival of 90% at index 50 (120 mm away); a tracked prior of
  // 1 mm and a fit sigma of 1 mm put the rival's window at 2 * 4 * sqrt(2) mm = 11.3 mm
  const ConfidenceFunction th = spike(-0.035, 0.00175, 41, 0, 20, 1);
  const ConfidenceFunction x = spike(0.0015, 0.003, 100, 0.3, 10, 1, 50);
  const ConfidenceFunction y = spike(0.0015, 0.003, 100, 0.3, 30, 1);
  const Pose2 truth{1.0, 2.0, 0.1};
  Json rec = match_record(0, truth, th, x, y);
  rec["match"]["refine"] = Json{{"sigma_x", 0.001}, {"sigma_y", 0.001}, {"sigma_theta", 0.0002}};
  LabelOptions lo;
  CredibilityParams scoring;
  scoring.prior_gate = 4;
  CredSample s = make_sample(rec, Where{"a", 1}, truth, lo, scoring);
  CHECK(s.rival[0] > 0.8);  // no prior: the whole period
  CHECK(s.rival_full[0] == s.rival[0]);
  set_prior(rec, truth);
  s = make_sample(rec, Where{"a", 1}, truth, lo, scoring);
  CHECK(s.rival[0] == 0.0);  // nothing within 11.3 mm beyond the shoulders
  CHECK(s.rival_full[0] > 0.8);
  CHECK(std::isnan(s.rival[2]));
  // what tilecred writes for the same record
  const CredibilityResult r = assess_match(read_match(rec, Where{"a", 1}), scoring);
  CHECK(r.x.rival == s.rival[0]);
  CHECK(r.x.rival_window == doctest::Approx(0.008 * std::sqrt(2.0)));
  // the gate off: the whole period again
  scoring.prior_gate = 0;
  s = make_sample(rec, Where{"a", 1}, truth, lo, scoring);
  CHECK(s.rival[0] > 0.8);
}

TEST_CASE("cred_learn: the axes' own thresholds learn from a tracked failure with its whole-period rival") {
  // Untracked goods whose x functions carry clutter from none to heavy (rms spread wide) and a
  // low rival (0.3, 122 mm away); tracked failures (5 cm off a tight prior) whose x functions
  // look like a mid-range good one but for a rival of 0.9 at 122 mm. Within the tight prior's
  // reach (11 mm) the failures have no rival, so only their whole-period rival tells them from
  // the goods without the rms bound cutting into the cluttered goods; the gate rejects them.
  const double P = 12 * kInch;
  LearnOptions opt;
  opt.base.prior_gate = 4;
  std::vector<CredSample> samples;
  auto x_function = [&](double floor_v, double rival) {
    ConfidenceFunction x = spike(0, P / 100, 100, P, 20, 0.0);
    for (size_t j = 30; j < 100; j += 2) x.values[j] = 5 * floor_v;
    x.values[60] = rival;
    return x;
  };
  auto record = [&](int f, const Pose2& est, const ConfidenceFunction& x) {
    Json rec = match_record(f, est, spike(-0.015, 0.00175, 21, 0, 11, 0.0), x, spike(0, P / 100, 100, P, 60, 0.0));
    rec["match"]["refine"] = Json{{"sigma_x", 0.001}, {"sigma_y", 0.001}, {"sigma_theta", 0.0002}};
    return rec;
  };
  const Pose2 truth{1.0, 0.5, 0.0};
  for (int f = 0; f < 40; ++f)
    samples.push_back(make_sample(record(f, {1.0005, 0.5, 0.0}, x_function(0.025 * f, 3)), Where{"t.jsonl", f + 1},
                                  truth, opt.label, opt.base));
  for (int f = 40; f < 80; ++f) {  // tracked goods, enough for tracked thresholds
    Json rec = record(f, {1.0005, 0.5, 0.0}, x_function(0.005 * (f - 40), 0));
    set_prior(rec, truth);
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label, opt.base));
  }
  std::vector<size_t> bads;
  for (int f = 80; f < 85; ++f) {
    Json rec = record(f, {1.05, 0.5, 0.0}, x_function(0.5, 9));
    set_prior(rec, truth);
    bads.push_back(samples.size());
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label, opt.base));
  }
  REQUIRE(samples[bads[0]].rival[kAxisX] == 0.0);
  REQUIRE(samples[bads[0]].rival_full[kAxisX] == doctest::Approx(0.9));
  const LearnResult r = learn_credibility(samples, opt);
  REQUIRE(r.params.tracked);
  // the own x thresholds: the rival bound between the goods' 0.3 and the failures' 0.9, every
  // good kept
  CHECK(r.params.x.rival_max > 0.3);
  CHECK(r.params.x.rival_max < 0.9);
  CHECK(r.axes[kAxisX].lost_good == 0);
  CHECK(r.params.x.rms_max >= samples[39].rms[kAxisX]);
  // applied: every good trusted, the failures gated
  CHECK(r.axes[kAxisX].trusted_good == 80);
  CHECK(r.axes[kAxisX].trusted_bad == 0);
  for (size_t i : bads) CHECK(r.assessed[i].prior_gated);
}

TEST_CASE("cred_learn: depth_min is learned as a fraction of the good measurements' median grout depth") {
  const double P = 12 * kInch;
  LearnOptions opt;
  std::mt19937 gen(7);
  std::normal_distribution<double> depth(18.0, 1.5);
  std::vector<CredSample> samples;
  // 40 good frames refined with dips about 18 deep, and two that a wall took on every axis (30 mm
  // and 1 deg off) whose confidence functions have a rival peak and whose dips are 6 and 7 deep
  std::vector<double> good_depths;
  for (int f = 0; f < 42; ++f) {
    const bool bad = f >= 40;
    const Pose2 truth{1.0 + 0.01 * f, 0.5, 0.02};
    const double e = bad ? 0.03 : 0.001 * ((f % 3) - 1);
    const Pose2 est{truth.x + e, truth.y + e, truth.theta + (bad ? deg2rad(1.0) : 0.0)};
    const auto second = [bad](size_t at) { return bad ? std::optional<size_t>(at) : std::nullopt; };
    Json rec = match_record(f, est, spike(-0.015, 0.00175, 21, 0, 11, 0.3, second(3)),
                            spike(0, P / 100, 100, P, 20, 0.3, second(70)), spike(0, P / 100, 100, P, 60, 0.3, second(10)));
    const double dx = bad ? 6.0 : depth(gen), dy = bad ? 7.0 : depth(gen);
    if (!bad) good_depths.push_back(dx), good_depths.push_back(dy);
    rec["match"]["photometric"] = Json{{"ok", true}, {"depth_x", dx}, {"depth_y", dy}};
    samples.push_back(make_sample(rec, Where{"t.jsonl", f + 1}, truth, opt.label));
  }
  CHECK(samples[0].depth[0] == doctest::Approx(good_depths[0]));
  std::sort(good_depths.begin(), good_depths.end());
  const double median = 0.5 * (good_depths[39] + good_depths[40]);
  const LearnResult r = learn_credibility(samples, opt);
  CHECK(r.depth.learned);
  CHECK(r.depth.good_samples == 80);
  CHECK(r.depth.good_median == doctest::Approx(median));
  CHECK(opt.depth_fraction == 0.65);
  CHECK(r.params.depth_min == doctest::Approx(0.65 * median));
  CHECK(r.depth.good_below == 0);
  CHECK(r.depth.bad_samples == 6);  // two frames, three axes each
  CHECK(r.depth.bad_below == 6);
  CHECK(r.axes[kAxisTheta].trusted_good == 40);
  CHECK(r.axes[kAxisTheta].trusted_bad == 0);
  // the learned file carries it, and tilecred applies it: a frame whose confidence functions look
  // like the goods' but whose dips are as shallow as the wall's is untrusted on every axis
  const CredibilityParams back = CredibilityParams::from_json(learned_params_json(r, opt), "learned.json");
  CHECK(back.depth_min == doctest::Approx(r.params.depth_min));
  Json wall = match_record(50, {}, spike(-0.015, 0.00175, 21, 0, 11, 0.3), spike(0, P / 100, 100, P, 20, 0.3),
                           spike(0, P / 100, 100, P, 60, 0.3));
  Json floor = wall;
  CHECK(add_cred(floor, Where{"m.jsonl", 1}, back).theta.trusted);  // not refined: passes
  wall["match"]["photometric"] = Json{{"ok", true}, {"depth_x", 6.5}, {"depth_y", 7.5}};
  floor["match"]["photometric"] = Json{{"ok", true}, {"depth_x", 17.0}, {"depth_y", 19.0}};
  const CredibilityResult cw = add_cred(wall, Where{"m.jsonl", 1}, back);
  const CredibilityResult cf = add_cred(floor, Where{"m.jsonl", 2}, back);
  CHECK_FALSE(cw.theta.trusted);
  CHECK_FALSE(cw.x.trusted);
  CHECK(wall["cred"]["theta"]["depth"].get<double>() == doctest::Approx(7.5));
  CHECK(cf.theta.trusted == r.assessed[0].theta.trusted);
  CHECK(cf.x.trusted == r.assessed[0].x.trusted);
  CHECK(cf.theta.trusted);
  const Json rep = learn_report(r, opt);
  CHECK(rep["depth"]["bad_below"] == 6);
  const auto dir = std::filesystem::temp_directory_path() / "tileloc_test_cred_learn_depth";
  write_learn_plots(dir, samples, r, opt, 20);
  CHECK(std::filesystem::file_size(dir / "hist_depth.svg") > 500);
  std::filesystem::remove_all(dir);
  CHECK(rep["depth"]["depth_min"].get<double>() == doctest::Approx(0.65 * median));
  // depth_fraction 0, or too few good depths: the base's depth_min is kept
  LearnOptions off = opt;
  off.depth_fraction = 0;
  off.base.depth_min = 3.0;
  CHECK(learn_credibility(samples, off).params.depth_min == 3.0);
  LearnOptions few = off;
  few.depth_fraction = 0.65;
  few.min_depth_samples = 81;
  const LearnResult rf = learn_credibility(samples, few);
  CHECK_FALSE(rf.depth.learned);
  CHECK(rf.params.depth_min == 3.0);
  CHECK(rf.depth.bad_below == 0);  // 6 and 7 are not below 3
  // a fraction of 1: the median itself, which half the good depths lie below
  LearnOptions all = opt;
  all.depth_fraction = 1;
  CHECK(learn_credibility(samples, all).depth.good_below == 40);
  off.depth_fraction = 1.5;
  CHECK_THROWS_AS(learn_credibility(samples, off), UsageError);
}
