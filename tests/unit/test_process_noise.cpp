#include <doctest/doctest.h>

#include "approx.hpp"

#include <cmath>
#include <filesystem>
#include <random>

#include "tileloc/cred/credibility.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/match/pose.hpp"
#include "tileloc/track/tracker.hpp"
#include "tileloc/motion/process_noise.hpp"

using namespace tileloc;
using tileloc_test::rel;

namespace {
// A path of 0.1 s steps: 0.5 m/s, turning at w(t) rad/s (turns both ways).
double turn_rate(int i) { return 0.6 * std::sin(0.013 * i); }
}  // namespace

TEST_CASE("process noise: propagation along the odometry accrues distance and the whole turn") {
  OdometryTrack odom;
  // 1 m straight along odom x in 10 samples, then a turn of +0.5 rad and back on the spot
  for (int i = 0; i <= 10; ++i) odom.push({0.1 * i, Pose2{0.1 * i, 0.0, 0.0}});
  odom.push({1.1, Pose2{1.0, 0.0, 0.5}});
  odom.push({1.2, Pose2{1.0, 0.0, 0.0}});
  ProcessNoise q{1e-4, 2.5e-5, 1e-3, 0};
  const Pose2 start{5, 5, kPi / 2};  // world heading +y: forward noise lands on world y
  Eigen::Matrix3d P = propagate_along(odom, 0.0, 1.0, start, Eigen::Matrix3d::Zero(), q);
  CHECK(P(1, 1) == rel(1e-4));    // forward * 1 m
  CHECK(P(0, 0) == rel(2.5e-5));  // lateral * 1 m
  CHECK(P(2, 2) == 0.0);
  // between samples (interpolated ends): half of the first metre
  P = propagate_along(odom, 0.25, 0.75, start, Eigen::Matrix3d::Zero(), q);
  CHECK(P(1, 1) == rel(0.5e-4));
  // turning out and back: the net heading change is 0, the turned angle 1 rad
  P = propagate_along(odom, 1.0, 1.2, start, Eigen::Matrix3d::Zero(), q);
  CHECK(P(2, 2) == rel(1e-3));
  // no time, no noise
  CHECK(propagate_along(odom, 0.5, 0.5, start, Eigen::Matrix3d::Identity(), q).isApprox(Eigen::Matrix3d::Identity()));
}

TEST_CASE("process noise: learned from odometry with a known random walk") {
  // Truth: a wandering path. Odometry: the true increments plus independent noise of the model's
  // variances per step; the estimate must come back within 15% (3000 stretches).
  const ProcessNoise want{4e-5, 1e-5, 2e-4, 1e-4};  // both heading terms of like size
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  OdometryTrack truth, odom;
  Pose2 t{0, 0, 0}, o{0, 0, 0};
  truth.push({0, t});
  odom.push({0, o});
  const int steps = 30000;
  for (int i = 1; i <= steps; ++i) {
    const Pose2 u{0.05, 0.0, turn_rate(i) * 0.1};
    const double d = 0.05;
    const Pose2 un{u.x + std::sqrt(want.forward * d) * n01(rng), u.y + std::sqrt(want.lateral * d) * n01(rng),
                   u.theta + std::sqrt(want.turn * std::abs(u.theta) + want.heading_drift * d) * n01(rng)};
    t = t.compose(u);
    o = o.compose(un);
    truth.push({0.1 * i, t});
    odom.push({0.1 * i, o});
  }
  NoiseLearnOptions lo;
  lo.segment = 0.1;  // one step per stretch: the increments' errors are the injected noise
  const NoiseLearnResult r = learn_process_noise(odom, truth, lo);
  CHECK(r.segments == rel(steps, 0.001));
  CHECK(r.distance == rel(0.05 * steps, 1e-3));
  CHECK(r.noise.forward == rel(want.forward, 0.15));
  CHECK(r.noise.lateral == rel(want.lateral, 0.15));
  CHECK(r.noise.turn == rel(want.turn, 0.15));
  CHECK(r.noise.heading_drift == rel(want.heading_drift, 0.15));
  // exact odometry: nothing to learn
  const NoiseLearnResult z = learn_process_noise(truth, truth, lo);
  CHECK(z.noise.forward == 0);
  CHECK(z.noise.turn == 0);
  // too little overlap
  OdometryTrack shortt;
  shortt.push({0, t});
  shortt.push({0.15, t});
  CHECK_THROWS_AS(learn_process_noise(shortt, truth, lo), InputError);
}

TEST_CASE("process noise: the file round-trips and bad values name the field") {
  ProcessNoise q{1e-6, 2e-6, 3e-5, 4e-7};
  const ProcessNoise back = ProcessNoise::from_json(q.to_json());
  CHECK(back.forward == q.forward);
  CHECK(back.heading_drift == q.heading_drift);
  CHECK(ProcessNoise::from_json(Json::object()).forward == ProcessNoise{}.forward);
  try {
    ProcessNoise::from_json(Json{{"lateral", -1.0}}, "n.json");
    FAIL("negative variance accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("n.json") != std::string::npos);
    CHECK(std::string(e.what()).find("lateral") != std::string::npos);
  }
  CHECK_THROWS_AS(ProcessNoise::from_json(Json{{"turn", "a lot"}}), InputError);
  CHECK_THROWS_AS(ProcessNoise::from_json(Json{{"version", 2}}), InputError);
}

TEST_CASE("prior gate: the joint Mahalanobis distance of the trusted axes decides") {
  CredibilityResult r;
  for (AxisCredibility* a : {&r.x, &r.y, &r.theta}) a->trusted = true;
  r.x.variance = 4e-6;  // 2 mm
  r.y.variance = 4e-6;
  r.theta.variance = 1e-6;  // 1 mrad
  PriorWithCovariance prior;
  prior.pose = {1.0, 2.0, 0.5};
  prior.cov = {5e-6, 0, 0, 0, 5e-6, 0, 0, 0, 3e-6};  // diagonal: S = diag(9e-6, 9e-6, 4e-6)
  CredibilityResult ok = r;
  apply_prior_gate(ok, Pose2{1.003, 2.0, 0.5 + 0.002}, prior, 4.0);
  // 3 mm against an x sd of 3 mm, 2 mrad against a heading sd of 2 mrad: d^2 = 1 + 0 + 1
  CHECK(ok.prior_distance == rel(std::sqrt(2.0)));
  CHECK(ok.x.innovation == rel(1.0));
  CHECK(ok.theta.innovation == rel(1.0));
  CHECK(ok.x.trusted);
  CHECK(ok.theta.trusted);
  CHECK(ok.x.variance);
  // 12 mm off in x (4 sd, not beyond the gate alone) and 4 mrad in heading (2 sd): d = sqrt(20)
  // > 4 -> nothing is trusted
  CredibilityResult bad = r;
  apply_prior_gate(bad, Pose2{1.012, 2.0, 0.5 + 0.004}, prior, 4.0);
  CHECK(bad.prior_distance == rel(std::sqrt(16.0 + 4.0)));
  CHECK_FALSE(bad.x.trusted);
  CHECK_FALSE(bad.y.trusted);
  CHECK_FALSE(bad.theta.trusted);
  CHECK_FALSE(bad.x.variance);
  // gate 0: the distance is reported, nothing is gated
  CredibilityResult off = r;
  apply_prior_gate(off, Pose2{1.012, 2.0, 0.5 + 0.004}, prior, 0.0);
  CHECK(off.prior_distance > 4);
  CHECK(off.x.trusted);
  // the heading wraps: -pi + e against pi - e is 2e apart
  CredibilityResult wrap = r;
  prior.pose.theta = kPi - 0.001;
  apply_prior_gate(wrap, Pose2{1.0, 2.0, -kPi + 0.001}, prior, 4.0);
  CHECK(wrap.theta.innovation == rel(1.0));
  // an untrusted axis is left out of the test (y off by a metre)
  CredibilityResult part = r;
  part.y.trusted = false;
  part.y.variance.reset();
  prior.pose.theta = 0.5;
  apply_prior_gate(part, Pose2{1.0, 3.0, 0.5}, prior, 4.0);
  CHECK(part.prior_distance == 0.0);
  CHECK(part.x.trusted);
  CHECK(std::isnan(part.y.innovation));
}

TEST_CASE("prior gate: a frame's large assigned variance widens the gate only up to the cap") {
  // x assigned 8 mm (a weak-looking frame) and 15 mm off a 1 mm prior: 1.9 sd with the frame's
  // own variance, passed; with the variance counted as at most 2 x the axis's constant variance
  // (4e-6: at most 8e-6, 2.8 mm), 5 sd: gated
  CredibilityResult r;
  for (AxisCredibility* a : {&r.x, &r.y, &r.theta}) a->trusted = true;
  r.x.variance = 64e-6;
  r.y.variance = 4e-6;
  r.theta.variance = 1e-6;
  PriorWithCovariance prior;
  prior.pose = {1.0, 2.0, 0.5};
  prior.cov = {1e-6, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6};
  CredibilityParams p;
  p.x.variance = 4e-6;
  p.y.variance = 4e-6;
  p.theta.variance = 1e-6;
  p.prior_gate = 4;
  p.gate_variance_cap = 0;  // no bound: the frame's own variance
  CredibilityResult loose = r;
  apply_prior_gate(loose, Pose2{1.015, 2.0, 0.5}, prior, p);
  CHECK(loose.x.innovation == rel(0.015 / std::sqrt(65e-6)));
  CHECK_FALSE(loose.prior_gated);
  CHECK(loose.x.trusted);
  CHECK(*loose.x.variance == 64e-6);
  p.gate_variance_cap = 2;
  CHECK(p.gate_variance_bounds()[0] == rel(8e-6));
  CredibilityResult capped = r;
  apply_prior_gate(capped, Pose2{1.015, 2.0, 0.5}, prior, p);
  CHECK(capped.x.innovation == rel(5.0));
  CHECK(capped.prior_distance == rel(5.0));
  CHECK(capped.prior_gated);
  CHECK_FALSE(capped.x.trusted);
  // a small innovation passes with the frame's own (large) variance handed on to the filter
  CredibilityResult near = r;
  apply_prior_gate(near, Pose2{1.003, 2.0, 0.5}, prior, p);
  CHECK(near.x.trusted);
  CHECK(*near.x.variance == 64e-6);
  // the file keeps the cap; a bad one names its field
  CHECK(CredibilityParams::from_json(p.to_json()).gate_variance_cap == 2);
  Json bad = p.to_json();
  bad["gate_variance_cap"] = -1;
  CHECK_THROWS_AS(CredibilityParams::from_json(bad, "c.json"), InputError);
}

TEST_CASE("prior gate: the tracker's prior covariance grows along the odometry and after gated runs") {
  OdometryTrack odom;
  for (int i = 0; i <= 100; ++i) odom.push({0.1 * i, Pose2{0.05 * i, 0.0, 0.0}});
  const ProcessNoise q{1e-4, 0, 0, 0};
  const Eigen::Matrix3d start = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.035 * 0.035).asDiagonal();
  PoseTracker tr(odom, Pose2{0, 0, 0}, 0.0, q, start);
  tr.prior_at(1.0);  // 0.5 m
  CHECK(tr.prior_cov()(0, 0) == rel(0.0025 + 0.5e-4));
  const Eigen::Matrix3d meas = Eigen::Vector3d(4e-6, 4e-6, 1e-6).asDiagonal();
  tr.update(1.0, Pose2{0.5, 0, 0}, true, meas);
  tr.prior_at(2.0);  // 0.5 m more from the new anchor
  // the anchor: the prior (start + 0.5 m) updated with the measurement, then 0.5 m more
  auto fused = [](double a, double b) { return 1.0 / (1.0 / a + 1.0 / b); };
  CHECK(tr.prior_cov()(0, 0) == rel(fused(0.0025 + 0.5e-4, 4e-6) + 0.5e-4));
  // (the heading also gains a little from y: driving with an uncertain heading correlates them)
  CHECK(tr.prior_cov()(2, 2) == rel(fused(0.035 * 0.035, 1e-6), 1e-3));
  tr.set_gate_reset(3);
  tr.update(2.0, Pose2{9, 9, 0}, false, meas, true);
  tr.update(2.1, Pose2{9, 9, 0}, false, meas, true);
  tr.prior_at(2.2);
  CHECK(tr.prior_cov()(0, 0) < 1e-4);  // two gated: still the anchor's
  tr.update(2.2, Pose2{9, 9, 0}, false, meas, true);
  CHECK(tr.gate_resets() == 1);
  tr.prior_at(2.3);
  CHECK(tr.prior_cov()(0, 0) > 0.0025);  // lost: widened by the start covariance
  CHECK(tr.prior_cov()(2, 2) == rel(fused(0.035 * 0.035, 1e-6) + 0.035 * 0.035, 1e-6));
  // an untrusted measurement that was not gated does not count towards a reset
  PoseTracker tr2(odom, Pose2{0, 0, 0}, 0.0, q, start);
  tr2.set_gate_reset(1);
  tr2.update(0.5, Pose2{9, 9, 0}, false, meas, false);
  CHECK(tr2.gate_resets() == 0);
  // with a minimum span: three gated frames 0.1 s apart are not enough, the run goes on until
  // it spans 0.5 s; a trusted frame ends the run
  PoseTracker tr3(odom, Pose2{0, 0, 0}, 0.0, q, start);
  tr3.set_gate_reset(3, 0.5);
  for (double t : {1.0, 1.1, 1.2, 1.3, 1.4}) tr3.update(t, Pose2{9, 9, 0}, false, meas, true);
  CHECK(tr3.gate_resets() == 0);
  tr3.update(1.5, Pose2{9, 9, 0}, false, meas, true);
  CHECK(tr3.gate_resets() == 1);
  tr3.update(2.0, Pose2{9, 9, 0}, false, meas, true);
  tr3.update(2.6, Pose2{9, 9, 0}, false, meas, true);
  tr3.update(2.7, Pose2{1.35, 0, 0}, true, meas);  // trusted: the run is over
  tr3.update(3.0, Pose2{9, 9, 0}, false, meas, true);
  CHECK(tr3.gate_resets() == 1);
}

TEST_CASE("prior gate: the parameter file's prior_gate and a record's prior covariance are checked") {
  CHECK(CredibilityParams{}.prior_gate == 4.0);
  CHECK(CredibilityParams::from_json(Json{{"prior_gate", 3.5}}).prior_gate == 3.5);
  CHECK(CredibilityParams::from_json(CredibilityParams::from_json(Json{{"prior_gate", 0}}).to_json()).prior_gate == 0);
  try {
    CredibilityParams::from_json(Json{{"prior_gate", -1}}, "p.json");
    FAIL("negative gate accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("prior_gate") != std::string::npos);
  }
}

TEST_CASE("prior gate: the tracker re-anchors on the prior updated with the measurement") {
  OdometryTrack odom;
  for (int i = 0; i <= 20; ++i) odom.push({0.1 * i, Pose2{0.0, 0.0, 0.0}});  // standing still
  const Eigen::Matrix3d P0 = Eigen::Vector3d(4e-6, 4e-6, 1e-6).asDiagonal();
  PoseTracker tr(odom, Pose2{1.0, 2.0, 0.1}, 0.0, ProcessNoise{0, 0, 0, 0}, P0);
  tr.prior_at(1.0);
  // a measurement as uncertain as the prior: the anchor lands half way, with half the variance
  tr.update(1.0, Pose2{1.004, 2.0, 0.102}, true, P0);
  const Pose2 p = tr.prior_at(1.5);
  CHECK(p.x == rel(1.002));
  CHECK(p.y == rel(2.0));
  CHECK(p.theta == rel(0.101));
  CHECK(tr.prior_cov()(0, 0) == rel(2e-6));
  CHECK(tr.prior_cov()(2, 2) == rel(0.5e-6));
  CHECK(tr.anchors() == 1);
}

TEST_CASE("prior gate: the tracker carries the covariance on from its last prior, as from the anchor") {
  OdometryTrack odom;
  for (int i = 0; i <= 200; ++i) odom.push({0.05 * i, Pose2{0.02 * i, 0.01 * std::sin(0.1 * i), 0.3 * std::sin(0.05 * i)}});
  const ProcessNoise q{1e-4, 2e-5, 3e-4, 1e-5};
  const Eigen::Matrix3d P0 = Eigen::Vector3d(1e-6, 2e-6, 1e-7).asDiagonal();
  PoseTracker stepped(odom, Pose2{1, 2, 0.5}, 0.0, q, P0);
  for (double t = 0.13; t < 9.0; t += 0.37) stepped.prior_at(t);  // between samples, no anchor
  const Pose2 p = stepped.prior_at(9.0);
  PoseTracker direct(odom, Pose2{1, 2, 0.5}, 0.0, q, P0);
  const Pose2 d = direct.prior_at(9.0);
  CHECK(p.x == rel(d.x));
  // the same to the discretization: carried on, an odometry step is cut where a prior fell, and
  // its two parts turn their noise by slightly different headings (measured: 3e-4 relative)
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) CHECK(stepped.prior_cov()(a, b) == rel(direct.prior_cov()(a, b), 1e-3));
  // an earlier time than the last prior is carried from the anchor again
  stepped.prior_at(4.0);
  direct.prior_at(4.0);
  CHECK(stepped.prior_cov()(0, 0) == rel(direct.prior_cov()(0, 0), 1e-9));
}
