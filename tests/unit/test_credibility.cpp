#include <doctest/doctest.h>

#include "approx.hpp"

#include <cmath>
#include <filesystem>
#include <limits>

#include "tileloc/cred/credibility.hpp"
#include "tileloc/core/errors.hpp"

using namespace tileloc;
using tileloc_test::rel;

namespace {
ConfidenceFunction make(size_t n, double start, double step, double period, double fill = 0) {
  ConfidenceFunction f;
  f.start = start;
  f.step = step;
  f.period = period;
  f.values.assign(n, fill);
  return f;
}
}  // namespace

TEST_CASE("credibility: the rival peak is the next local maximum beyond the separation, cyclically") {
  ConfidenceFunction f;
  f.start = 0.0015;
  f.step = 0.003;
  f.period = 0.3;
  f.values.assign(100, 0.0);
  f.values[10] = 10;  // the peak at 31.5 mm
  f.values[11] = 8;   // its shoulder: closer than 30 mm, not a rival
  f.values[50] = 4;   // a rival at 40% of the peak
  CHECK(credibility_rival(f, 10, kRivalSeparation) == doctest::Approx(0.4));
  f.values[97] = 9;   // 42 mm away across the wrap-around
  CHECK(credibility_rival(f, 10, kRivalSeparation) == doctest::Approx(0.9));
  CHECK(credibility_rival(f, 10, 0.05) == doctest::Approx(0.4));  // 42 mm < 50 mm
  f.values[97] = 0;
  f.values[50] = 0;
  CHECK(credibility_rival(f, 10, kRivalSeparation) == doctest::Approx(0.0));
  ConfidenceFunction flat = f;
  flat.values.assign(100, 0.0);
  CHECK(credibility_rival(flat, 0, kRivalSeparation) == 1.0);
  CHECK_THROWS(credibility_rival(f, 100, kRivalSeparation));
  // assess_axis reports it for offset functions (period > 0) and tests it against rival_max
  AxisCredibilityParams p;
  p.rms_max = 1;
  p.mse_max = 1;
  f.values[50] = 6;
  AxisCredibility a = assess_axis(f, 3.0, p);
  CHECK(a.rival == doctest::Approx(0.6));
  CHECK(a.trusted);
  p.rival_max = 0.5;
  CHECK_FALSE(assess_axis(f, 3.0, p).trusted);
  ConfidenceFunction heading = f;
  heading.period = 0;
  CHECK(std::isnan(assess_axis(heading, 3.0, AxisCredibilityParams{}).rival));
}

TEST_CASE("credibility: with a prior covariance and the gate, a rival counts only within the prior's reach") {
  // rival_window = 2 gate sqrt(prior variance + fit sigma^2); the whole period without a gate,
  // a covariance or a sigma
  CHECK(rival_window(0.003 * 0.003, 0.004, 4.0) == doctest::Approx(0.04));
  CHECK(std::isinf(rival_window(1e-6, 0.001, 0.0)));
  CHECK(std::isinf(rival_window(1e-6, std::numeric_limits<double>::quiet_NaN(), 4.0)));
  CHECK(std::isinf(rival_window(std::numeric_limits<double>::quiet_NaN(), 0.001, 4.0)));
  ConfidenceFunction f = make(100, 0.0015, 0.003, 0.3, 1.0);
  f.values[10] = 10;  // the peak at 31.5 mm
  f.values[21] = 9;   // a rival 33 mm away
  f.values[40] = 9.5;  // and one 90 mm away
  CHECK(credibility_rival(f, 10, kRivalSeparation, 0.05) == doctest::Approx(0.9));
  CHECK(credibility_rival(f, 10, kRivalSeparation, 0.02) == 0.0);  // nothing beyond the shoulders
  CHECK(credibility_rival(f, 10, kRivalSeparation) == doctest::Approx(0.95));
  // through assess_credibility: x has both rivals, y is clean; theta a clean spike
  ConfidenceFunction th = make(41, 0.0, 0.001745, 0.0, 1.0);
  th.values[20] = 10;
  ConfidenceFunction y = f;
  y.values[21] = y.values[40] = 1.0;
  CredibilityParams p;
  for (AxisCredibilityParams* a : {&p.x, &p.y, &p.theta}) {
    a->rms_max = a->mse_max = 1, a->rival_max = 0.8, a->contrast_min = 0;
    a->baseline = CredibilityBaseline::min;  // the rivals over the floor of 1: 8 / 9 and 8.5 / 9
  }
  p.theta.rival_max = 1;  // the heading has no rival
  p.prior_gate = 4;
  FitUncertainty fit;
  fit.x = fit.y = 0.001;
  fit.theta = 0.0005;
  CredibilityResult r = assess_credibility(th, f, y, LineEvidence{}, p, fit);  // no prior covariance
  CHECK(r.x.rival == doctest::Approx(8.5 / 9));
  CHECK_FALSE(r.x.trusted);
  CHECK(std::isinf(r.x.rival_window));
  CHECK(r.y.trusted);
  // a tight prior (1 mm): window 2 * 4 * sqrt(1 + 1) mm = 11.3 mm, inside the peak's shoulders
  std::array<double, 9> tight{};
  tight[0] = tight[4] = 1e-6;
  tight[8] = 1e-6;
  r = assess_credibility(th, f, y, LineEvidence{}, p, fit, &tight);
  CHECK(r.x.rival_window == doctest::Approx(0.008 * std::sqrt(2.0)));
  CHECK(r.x.rival == 0.0);
  CHECK(r.x.trusted);
  // a prior of 5 mm: window 40.8 mm, which holds the rival at 33 mm but not the one at 90 mm
  std::array<double, 9> medium = tight;
  medium[0] = 25e-6;
  r = assess_credibility(th, f, y, LineEvidence{}, p, fit, &medium);
  CHECK(r.x.rival_window == doctest::Approx(0.008 * std::sqrt(26.0)));
  CHECK(r.x.rival == doctest::Approx(8.0 / 9));
  CHECK_FALSE(r.x.trusted);
  // the gate off: the whole period again
  p.prior_gate = 0;
  r = assess_credibility(th, f, y, LineEvidence{}, p, fit, &tight);
  CHECK(std::isinf(r.x.rival_window));
  CHECK_FALSE(r.x.trusted);
  // the record says how far the rival was looked for (null: the whole period)
  p.prior_gate = 4;
  r = assess_credibility(th, f, y, LineEvidence{}, p, fit, &tight);
  const Json j = to_json(r);
  CHECK(j["x"]["rival_window"].get<double>() == doctest::Approx(0.008 * std::sqrt(2.0)));
  CHECK(j["theta"]["rival_window"].is_null());
}

TEST_CASE("credibility: spike gives rms 0 and mse 0") {
  auto f = make(100, 0.0, 0.003, 0.3);
  f.values[37] = 5.0;
  CHECK(find_peak(f) == 37);
  CHECK(credibility_rms(f, 37) == doctest::Approx(0.0));
  CHECK(credibility_mse(f, 37) == doctest::Approx(0.0));
}

TEST_CASE("credibility: flat function gives rms near 1") {
  auto f = make(200, -0.03, 0.0003, 0.0, 2.5);
  const double rms = credibility_rms(f, find_peak(f));
  CHECK(rms == doctest::Approx(std::sqrt(199.0 / 200.0)));
  CHECK(rms > 0.99);
  // an all-zero function carries no evidence
  auto z = make(50, 0, 1, 0, 0.0);
  CHECK(credibility_rms(z, 0) == doctest::Approx(1.0));
  // flat MSE (uniform weights, non-cyclic, peak at one end) = mean of squared distances
  auto u = make(11, 0, 1, 0, 1.0);
  CHECK(credibility_mse(u, 0) == doctest::Approx(385.0 / 11.0));
  CHECK(credibility_mse(z, 0) == doctest::Approx(credibility_mse(make(50, 0, 1, 0, 1), 0)));
}

TEST_CASE("credibility: two equal peaks give mse of half the squared separation") {
  auto f = make(100, 0.0, 0.001, 0.0);
  f.values[20] = 3.0;
  f.values[60] = 3.0;
  const double s = 0.040;
  CHECK(find_peak(f) == 20);
  CHECK(credibility_mse(f, 20) == doctest::Approx(s * s / 2).epsilon(1e-9));
  CHECK(credibility_mse(f, 60) == doctest::Approx(s * s / 2).epsilon(1e-9));
  // rms barely notices the second peak: sqrt(1/N)
  CHECK(credibility_rms(f, 20) == doctest::Approx(std::sqrt(1.0 / 100)));
  // an unequal second peak weighs in proportion
  f.values[60] = 1.0;
  CHECK(credibility_mse(f, 20) == doctest::Approx(s * s / 4).epsilon(1e-9));
}

TEST_CASE("credibility: wrap-around peak with a period") {
  // period 0.3 m, 100 samples of 3 mm; peak at the first sample, mass just below the period end
  auto f = make(100, 0.0, 0.003, 0.3);
  f.values[0] = 4.0;
  f.values[99] = 4.0;  // 3 mm away cyclically, 297 mm away linearly
  CHECK(credibility_mse(f, 0) == doctest::Approx(0.003 * 0.003 / 2).epsilon(1e-9));
  auto lin = f;
  lin.period = 0;
  CHECK(credibility_mse(lin, 0) == doctest::Approx(0.297 * 0.297 / 2).epsilon(1e-9));
  // cyclic distances never exceed half a period
  auto flat = make(100, 0.0, 0.003, 0.3, 1.0);
  const double m = credibility_mse(flat, 50);
  CHECK(m == doctest::Approx(0.3 * 0.3 / 12).epsilon(0.01));
  CHECK(nearest_index(f, 0.2995) == 0);
  CHECK(nearest_index(f, -0.001) == 0);
  CHECK(nearest_index(f, 0.1501) == 50);
}

TEST_CASE("credibility: assess gates x and y on theta") {
  CredibilityParams p;  // thesis-like thresholds on the raw functions
  p.x = {{0.5, 2e-3}, 1e-5, CredibilityBaseline::none};
  p.y = {{0.5, 2e-3}, 2.25e-6, CredibilityBaseline::none};
  p.theta.rms_max = 0.5;
  p.theta.mse_max = 3e-5;
  p.theta.baseline = CredibilityBaseline::none;
  auto th = make(41, -0.035, 0.00175, 0);
  th.values[20] = 10;
  th.values[19] = th.values[21] = 3;
  auto x = make(100, 0, 0.003048, 0.3048);
  x.values[10] = 7;
  auto y = make(100, 0, 0.003048, 0.3048);
  y.values[80] = 7;
  const LineEvidence none;  // a match without contrasts: the contrast test is off (contrast_min 0)
  auto r = assess_credibility(th, x, y, none, p);
  CHECK(r.theta.trusted);
  CHECK(r.x.trusted);
  CHECK(r.y.trusted);
  REQUIRE(r.x.variance);
  CHECK(*r.x.variance == rel(1e-5));
  CHECK(*r.y.variance == rel(2.25e-6));
  CHECK(*r.theta.variance == rel(0.0009 * std::pow(kPi / 180, 2)));
  Json j = to_json(r);
  CHECK(j["x"]["trusted"] == true);
  CHECK(j["theta"]["variance"].get<double>() == rel(2.7416e-7, 1e-3));

  // flat theta: nothing trusted, x/y keep their values but have null variance
  auto flat = make(41, -0.035, 0.00175, 0, 1.0);
  r = assess_credibility(flat, x, y, none, p);
  CHECK_FALSE(r.theta.trusted);
  CHECK_FALSE(r.x.trusted);
  CHECK_FALSE(r.y.trusted);
  CHECK_FALSE(r.x.variance);
  j = to_json(r);
  CHECK(j["x"]["variance"].is_null());
  CHECK(j["x"]["rms"].get<double>() == doctest::Approx(0.0));
  CHECK(j["theta"]["rms"].get<double>() > 0.9);
  // field order of the record object
  CHECK(j.begin().key() == "x");
  CHECK(j["x"].begin().key() == "rms");

  // a bimodal x fails its MSE threshold even though its RMS is tiny
  auto bi = x;
  bi.values[60] = 7;
  r = assess_credibility(th, bi, y, none, p);
  CHECK(r.theta.trusted);
  CHECK_FALSE(r.x.trusted);
  CHECK(r.y.trusted);

  // the grid-line contrast as the third test: below contrast_min an axis is untrusted, theta
  // takes the smaller family's contrast (and so x and y fall with it), no contrast at all fails
  p.x.contrast_min = p.y.contrast_min = p.theta.contrast_min = 1.6;
  r = assess_credibility(th, x, y, LineEvidence{2.5, 3.0}, p);
  CHECK(r.theta.trusted);
  CHECK(r.x.trusted);
  CHECK(r.y.trusted);
  CHECK(r.theta.contrast == doctest::Approx(2.5));
  CHECK(to_json(r)["y"]["contrast"].get<double>() == doctest::Approx(3.0));
  r = assess_credibility(th, x, y, LineEvidence{2.5, 1.5}, p);
  CHECK_FALSE(r.theta.trusted);
  CHECK_FALSE(r.x.trusted);  // its own contrast passes, its theta does not
  CHECK_FALSE(r.y.trusted);
  p.theta.contrast_min = 1.4;
  r = assess_credibility(th, x, y, LineEvidence{2.5, 1.5}, p);
  CHECK(r.theta.trusted);
  CHECK(r.x.trusted);
  CHECK_FALSE(r.y.trusted);
  CHECK_FALSE(r.y.variance);
  r = assess_credibility(th, x, y, none, p);
  CHECK_FALSE(r.theta.trusted);
  CHECK(to_json(r)["x"]["contrast"].is_null());

  // the edge polarity as the fourth test: oriented to the grout, theta takes the larger of the
  // two families; a match without polarities is not tested on it
  p.theta.contrast_min = 1.6;
  p.x.polarity_min = p.y.polarity_min = p.theta.polarity_min = 0.3;
  r = assess_credibility(th, x, y, LineEvidence{2.5, 3.0, 0.8, -0.3}, p);  // grout auto: dark here
  CHECK(r.theta.trusted);
  CHECK(r.x.trusted);
  CHECK_FALSE(r.y.trusted);
  CHECK(r.y.polarity == doctest::Approx(-0.3));
  CHECK(r.theta.polarity == doctest::Approx(0.8));
  CHECK(to_json(r)["y"]["polarity"].get<double>() == doctest::Approx(-0.3));
  p.grout = GroutPolarity::light;  // the same values on a floor of light grout: x failed
  r = assess_credibility(th, x, y, LineEvidence{2.5, 3.0, 0.8, -0.3}, p);
  CHECK(r.theta.trusted);  // its y family fits light lines
  CHECK_FALSE(r.x.trusted);
  CHECK(r.y.trusted);
  p.grout = GroutPolarity::automatic;
  r = assess_credibility(th, x, y, LineEvidence{2.5, 3.0, -0.9, 0.2}, p);  // the sum says light
  CHECK(r.x.polarity == doctest::Approx(0.9));
  CHECK(r.y.polarity == doctest::Approx(-0.2));
  CHECK(r.x.trusted);
  CHECK_FALSE(r.y.trusted);
  r = assess_credibility(th, x, y, LineEvidence{2.5, 3.0, 0.1, 0.2}, p);  // neither family's edges
  CHECK_FALSE(r.theta.trusted);
  CHECK_FALSE(r.x.trusted);
  r = assess_credibility(th, x, y, LineEvidence{2.5, 3.0}, p);  // no polarities: not tested
  CHECK(r.x.trusted);
  CHECK(r.y.trusted);
  CHECK(to_json(r)["x"]["polarity"].is_null());
  const auto o = oriented_polarity(LineEvidence{2.5, 3.0, -0.7, -0.4}, GroutPolarity::dark);
  CHECK(o[0] == doctest::Approx(-0.7));
  CHECK(o[2] == doctest::Approx(-0.4));
  CHECK(oriented_polarity(LineEvidence{2.5, 3.0, -0.7, -0.4}, GroutPolarity::automatic)[2] == doctest::Approx(0.7));
  CHECK(std::isnan(oriented_polarity(LineEvidence{2.5, 3.0, 0.5}, GroutPolarity::dark)[0]));

  auto u = to_json(untrusted_credibility());
  CHECK(u["theta"]["rms"].is_null());
  CHECK(u["y"]["trusted"] == false);
}

TEST_CASE("credibility: empty function and bad index are rejected") {
  ConfidenceFunction e;
  CHECK_THROWS_AS(credibility_rms(e, 0), std::invalid_argument);
  CHECK_THROWS_AS(credibility_mse(e, 0), std::invalid_argument);
  CHECK_THROWS_AS(find_peak(e), std::invalid_argument);
  auto f = make(3, 0, 1, 0, 1);
  CHECK_THROWS_AS(credibility_rms(f, 3), std::invalid_argument);
}

TEST_CASE("credibility: params round-trip through JSON and reject bad files") {
  CredibilityParams p;
  p.x.rms_max = 0.31;
  p.theta.mse_max = 1.5e-6;
  p.y.variance = 4e-6;
  p.x.variance_scale = 3.5;
  const Json j = p.to_json();
  CHECK(j.begin().key() == "version");
  auto q = CredibilityParams::from_json(j);
  CHECK(q.x.rms_max == 0.31);
  CHECK(q.theta.mse_max == 1.5e-6);
  CHECK(q.y.variance == 4e-6);
  CHECK(q.x.variance_scale == 3.5);
  CHECK(q.y.variance_scale == 0);
  // missing fields keep defaults
  auto d = CredibilityParams::from_json(Json::parse(R"({"x":{"rms_max":0.2}})"));
  CHECK(d.x.rms_max == 0.2);
  CHECK(d.x.variance == CredibilityParams{}.x.variance);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"x":{"rms_max":"a"}})")), InputError);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"y":{"variance":0}})")), InputError);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"y":{"variance_scale":-1}})")), InputError);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"version":2})")), InputError);
  // the polarity bound and the grout
  p.y.polarity_min = 0.35;
  p.grout = GroutPolarity::dark;
  q = CredibilityParams::from_json(p.to_json());
  CHECK(q.y.polarity_min == 0.35);
  CHECK(q.x.polarity_min == -1);
  CHECK(q.grout == GroutPolarity::dark);
  CHECK(d.grout == GroutPolarity::automatic);
  CHECK(CredibilityParams::from_json(Json::parse(R"({"x":{"polarity_min":-0.5}})")).x.polarity_min == -0.5);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"x":{"polarity_min":1.5}})")), InputError);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"grout":"grey"})")), InputError);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"grout":1})")), InputError);
  CHECK(parse_grout_polarity("light") == GroutPolarity::light);
  CHECK(to_string(GroutPolarity::automatic) == "auto");
  CHECK_THROWS_AS(parse_grout_polarity("Dark"), std::invalid_argument);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse("[1]")), InputError);
  const auto path = std::filesystem::temp_directory_path() / "tileloc_test_cred_params.json";
  p.save(path.string());
  auto r = CredibilityParams::load(path.string());
  CHECK(r.x.rms_max == 0.31);
  std::filesystem::remove(path);
  CHECK_THROWS_AS(CredibilityParams::load("/nonexistent/dir/x.json"), IoError);
}

TEST_CASE("credibility: baseline removal restores the contrast of a function on a floor") {
  // a spike on a high floor looks nearly flat to the raw RMS
  auto f = make(100, 0.0, 0.003, 0.3, 8.0);
  f.values[30] = 10.0;
  const size_t pk = find_peak(f);
  CHECK(credibility_rms(f, pk) > 0.75);
  const auto g = subtract_baseline(f, CredibilityBaseline::min);
  CHECK(g.values[0] == doctest::Approx(0.0));
  CHECK(g.values[30] == doctest::Approx(2.0));
  CHECK(credibility_rms(g, pk) == doctest::Approx(0.0));
  CHECK(credibility_mse(g, pk) == doctest::Approx(0.0));
  // median: values below the median clamp to 0
  ConfidenceFunction h = make(5, 0, 1, 0);
  h.values = {1, 2, 3, 4, 10};
  const auto hm = subtract_baseline(h, CredibilityBaseline::median);
  CHECK(hm.values == std::vector<double>{0, 0, 0, 1, 7});
  CHECK(subtract_baseline(h, CredibilityBaseline::none).values == h.values);
  // assess_axis applies the axis's baseline
  AxisCredibilityParams p;
  p.rms_max = 0.1;
  p.mse_max = 1e-6;
  const double no_contrast = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(assess_axis(f, no_contrast, p).trusted);
  p.baseline = CredibilityBaseline::min;
  CHECK(assess_axis(f, no_contrast, p).trusted);
  CHECK(to_string(CredibilityBaseline::median) == "median");
  CHECK(parse_baseline("min") == CredibilityBaseline::min);
  CHECK_THROWS_AS(parse_baseline("max"), std::invalid_argument);
  // in the params file
  auto q = CredibilityParams::from_json(Json::parse(R"({"theta":{"baseline":"median"}})"));
  CHECK(q.theta.baseline == CredibilityBaseline::median);
  CHECK(CredibilityParams::from_json(q.to_json()).theta.baseline == CredibilityBaseline::median);
  CHECK_THROWS_AS(CredibilityParams::from_json(Json::parse(R"({"x":{"baseline":"mode"}})")), InputError);
}

// Three sharp confidence functions and thresholds that pass them: what is left to decide a
// match's trust is the grout-depth tests.
struct SharpMatch {
  ConfidenceFunction th = make(41, 0.0, 0.001745, 0.0, 1.0);
  ConfidenceFunction x = make(100, 0.0015, 0.003, 0.3, 1.0), y = x;
  CredibilityParams p;
  SharpMatch() {
    th.values[20] = 10;
    x.values[10] = y.values[30] = 10;
    for (AxisCredibilityParams* a : {&p.x, &p.y, &p.theta}) a->rms_max = a->mse_max = 1, a->contrast_min = 0;
  }
};

TEST_CASE("credibility: the grout-depth balance untrusts the family whose photometric dips are shallow") {
  SharpMatch m;
  const ConfidenceFunction &th = m.th, &x = m.x, &y = m.y;
  CredibilityParams& p = m.p;
  const FitUncertainty fit;
  LineEvidence e;
  // no photometric result: nothing to compare, both trusted
  CredibilityResult r = assess_credibility(th, x, y, e, p, fit);
  CHECK(r.x.trusted);
  CHECK(r.y.trusted);
  CHECK(std::isnan(r.x.depth_balance));
  CHECK(to_json(r)["x"]["depth_balance"].is_null());
  // alike (0.85 and its inverse, both above 0.7): both trusted
  e.depth_x = 14.0, e.depth_y = 16.5;
  r = assess_credibility(th, x, y, e, p, fit);
  CHECK(r.x.depth_balance == doctest::Approx(14.0 / 16.5));
  CHECK(r.x.trusted);
  CHECK(r.y.trusted);
  // x's dips under half as deep as y's (the tilesim frame whose x offset a wall's joints took:
  // 4.8 against 10.5): x untrusted, y and theta kept
  e.depth_x = 4.8, e.depth_y = 10.5;
  r = assess_credibility(th, x, y, e, p, fit);
  CHECK_FALSE(r.x.trusted);
  CHECK_FALSE(r.x.variance.has_value());
  CHECK(r.y.trusted);
  CHECK(r.theta.trusted);
  CHECK(to_json(r)["y"]["depth_balance"].get<double>() == doctest::Approx(10.5 / 4.8));
  // the test off
  p.depth_balance_min = 0;
  CHECK(assess_credibility(th, x, y, e, p, fit).x.trusted);
  // the parameter file: read, written, checked
  p.depth_balance_min = 0.6;
  CHECK(CredibilityParams::from_json(p.to_json(), "p.json").depth_balance_min == 0.6);
  Json bad = p.to_json();
  bad["depth_balance_min"] = 1.5;
  CHECK_THROWS_AS(CredibilityParams::from_json(bad, "p.json"), InputError);
}

TEST_CASE("credibility: depth_min untrusts a family whose grout dips are shallow, theta when both are") {
  SharpMatch m;
  const ConfidenceFunction &th = m.th, &x = m.x, &y = m.y;
  CredibilityParams& p = m.p;
  p.depth_balance_min = 0;  // the depth alone
  const FitUncertainty fit;
  LineEvidence e;
  // off by default: the tilesim frame where a wall over 81% of the view took every axis (x, y
  // and theta 123 mm, 108 mm and 0.93 deg off), its two families' dips 6.1 and 7.3 deep
  e.depth_x = 6.1, e.depth_y = 7.3;
  CHECK(p.depth_min == 0);
  CredibilityResult r = assess_credibility(th, x, y, e, p, fit);
  CHECK(r.theta.trusted);
  CHECK(r.x.trusted);
  CHECK(r.x.depth == doctest::Approx(6.1));
  CHECK(r.theta.depth == doctest::Approx(7.3));  // the deeper family
  // half the floor's usual 18: both families shallower, every axis untrusted
  p.depth_min = 9.0;
  r = assess_credibility(th, x, y, e, p, fit);
  CHECK_FALSE(r.theta.trusted);
  CHECK_FALSE(r.x.trusted);
  CHECK_FALSE(r.y.trusted);
  CHECK_FALSE(r.theta.variance.has_value());
  CHECK(to_json(r)["theta"]["depth"].get<double>() == doctest::Approx(7.3));
  // one family on its grout: the heading stands, only the shallow family is untrusted
  e.depth_y = 16.0;
  r = assess_credibility(th, x, y, e, p, fit);
  CHECK(r.theta.trusted);
  CHECK_FALSE(r.x.trusted);
  CHECK(r.y.trusted);
  CHECK(r.y.variance.has_value());
  // both at the floor's depth: all trusted; not measured (no refinement): passes
  e.depth_x = 15.0;
  CHECK(assess_credibility(th, x, y, e, p, fit).x.trusted);
  r = assess_credibility(th, x, y, LineEvidence{}, p, fit);
  CHECK(r.x.trusted);
  CHECK(r.theta.trusted);
  CHECK(std::isnan(r.theta.depth));
  CHECK(to_json(r)["x"]["depth"].is_null());
  // the parameter file: read, written, checked
  CHECK(CredibilityParams::from_json(p.to_json(), "p.json").depth_min == 9.0);
  Json bad = p.to_json();
  bad["depth_min"] = -1;
  try {
    (void)CredibilityParams::from_json(bad, "p.json");
    FAIL("no error");
  } catch (const InputError& err) {
    CHECK(std::string(err.what()).find("depth_min") != std::string::npos);
  }
}
