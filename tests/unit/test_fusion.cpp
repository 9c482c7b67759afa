#include <doctest/doctest.h>

#include "approx.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <Eigen/Dense>

#include "tileloc/core/errors.hpp"
#include "tileloc/fuse/fusion.hpp"

using namespace tileloc;
using tileloc_test::rel;

namespace {
VisionMeasurement meas(double t, Pose2 p, double vxy, double vth, bool tx = true, bool ty = true, bool tth = true) {
  VisionMeasurement m;
  m.t = t;
  m.ok = true;
  m.pose = p;
  m.trusted = {tx, ty, tth};
  m.variance = {vxy, vxy, vth};
  return m;
}
Eigen::Matrix3d diag(double a, double b, double c) { return Eigen::Vector3d(a, b, c).asDiagonal(); }

// A curved run: truth and odometry (with systematic scale/heading errors when err != 0).
struct Run {
  std::vector<double> t;
  std::vector<Pose2> truth, odom;
};
Run make_run(int n, double dt, double err) {
  Run r;
  Pose2 truth{1.0, 2.0, 3.0};
  Pose2 odom{5.0, -1.0, 0.3};  // an odometry frame unrelated to the world
  for (int i = 0; i < n; ++i) {
    const double t = 10.0 + i * dt;
    r.t.push_back(t);
    r.truth.push_back(truth);
    r.odom.push_back(odom);
    const Pose2 u{0.5 * dt, 0.0, 0.4 * dt * std::sin(0.3 * i * dt)};
    truth = truth.compose(u);
    odom = odom.compose(Pose2{u.x * (1 + err), 0.0, u.theta * (1 + err) + err * 0.01 * dt});
  }
  return r;
}
}  // namespace

TEST_CASE("fusion: a static state with repeated measurements converges to the measurement and its covariance") {
  const double p0 = 0.01, r = 1e-4, rth = 1e-6;
  const Pose2 z{1.0, 2.0, 0.1};
  FusionOptions opt;
  opt.gate = 0;  // the start is far from the measurement
  Fusion f(opt);
  f.set_start({0, 0, 0}, diag(p0, p0, p0));
  const int n = 50;
  for (int i = 0; i <= n; ++i) {
    f.add_odometry({i * 0.1, {3, 4, 0.5}});
    if (i < n) f.add_measurement(meas(i * 0.1 + 0.05, z, r, rth));
  }
  const auto s = f.current();
  const double info = 1 / p0 + n / r, info_th = 1 / p0 + n / rth;
  CHECK(s.cov(0, 0) == doctest::Approx(1 / info).epsilon(1e-9));
  CHECK(s.cov(1, 1) == doctest::Approx(1 / info).epsilon(1e-9));
  CHECK(s.cov(2, 2) == doctest::Approx(1 / info_th).epsilon(1e-9));
  CHECK(std::abs(s.cov(0, 1)) < 1e-15);
  CHECK(s.pose.x == doctest::Approx(z.x * (n / r) / info).epsilon(1e-9));
  CHECK(s.pose.y == doctest::Approx(z.y * (n / r) / info).epsilon(1e-9));
  CHECK(s.pose.theta == doctest::Approx(z.theta * (n / rth) / info_th).epsilon(1e-9));
  CHECK(f.counts().applied == n);
  CHECK(f.counts().measurements == n);

  // Started from the first measurement: the mean is the measurement, the variance r/n.
  Fusion g;
  for (int i = 0; i <= n; ++i) {
    g.add_odometry({i * 0.1, {3, 4, 0.5}});
    if (i < n) g.add_measurement(meas(i * 0.1 + 0.05, z, r, rth));
  }
  const auto q = g.current();
  CHECK(q.pose.x == doctest::Approx(z.x).epsilon(1e-12));
  CHECK(q.pose.theta == doctest::Approx(z.theta).epsilon(1e-12));
  CHECK(q.cov(0, 0) == doctest::Approx(r / n).epsilon(1e-9));
  CHECK(q.cov(2, 2) == doctest::Approx(rth / n).epsilon(1e-9));
  REQUIRE(g.world_from_odom().has_value());
  const Pose2 wo = g.world_from_odom()->compose(Pose2{3, 4, 0.5});
  CHECK(wo.x == doctest::Approx(z.x));
  CHECK(wo.theta == doctest::Approx(z.theta));
}

TEST_CASE("fusion: a run with zero odometry error matches the truth") {
  const Run run = make_run(400, 0.02, 0.0);
  std::vector<FusedState> out;
  Fusion f({}, Fusion::OutputRate::odom, [&](const FusedState& s) { out.push_back(s); });
  for (std::size_t i = 0; i < run.t.size(); ++i) {
    f.add_odometry({run.t[i], run.odom[i]});
    if (i % 5 == 2) f.add_measurement(meas(run.t[i], run.truth[i], 1e-5, 1e-6));
  }
  REQUIRE(out.size() == run.t.size() - 3);  // from the odometry sample after the first measurement on
  double worst = 0;
  for (const auto& s : out) {
    const auto k = static_cast<std::size_t>(std::lround((s.t - 10.0) / 0.02));
    worst = std::max({worst, std::hypot(s.pose.x - run.truth[k].x, s.pose.y - run.truth[k].y),
                      std::abs(angle_diff(s.pose.theta, run.truth[k].theta))});
  }
  CHECK(worst < 1e-9);
  CHECK(f.counts().applied == 80);
  CHECK(f.counts().gated == 0);
  // Covariance grows between updates and stays bounded.
  CHECK(out.back().cov(0, 0) < 1e-5);
  CHECK(out.back().cov(0, 0) > 0);
}

TEST_CASE("fusion: a delayed measurement gives the same result as on time") {
  const Run run = make_run(500, 0.02, 0.02);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  std::vector<VisionMeasurement> ms;
  for (std::size_t i = 3; i < run.t.size(); i += 4) {
    const double tm = run.t[i] + 0.007;  // between odometry samples
    Pose2 tp = run.truth[i].compose({0.5 * 0.007, 0, 0});
    auto m = meas(tm, {tp.x + 0.003 * n01(rng), tp.y + 0.003 * n01(rng), tp.theta + 0.001 * n01(rng)}, 9e-6, 1e-6);
    if (ms.size() % 7 == 3) m.trusted = {false, false, true};
    if (ms.size() % 11 == 5) m.trusted = {false, false, false};
    if (ms.size() == 40) m.pose.x += 0.5;  // an outlier for the gate
    ms.push_back(m);
  }
  auto go = [&](double delay, std::vector<FusedState>& frames) {
    FusionOptions opt;
    opt.history = 1.0;
    Fusion f(opt, Fusion::OutputRate::frames, [&](const FusedState& s) { frames.push_back(s); });
    f.set_start(run.truth[0], diag(1e-4, 1e-4, 1e-4));
    std::size_t j = 0;
    for (std::size_t i = 0; i < run.t.size(); ++i) {
      while (j < ms.size() && ms[j].t + delay <= run.t[i]) f.add_measurement(ms[j++]);
      f.add_odometry({run.t[i], run.odom[i]});
    }
    while (j < ms.size()) f.add_measurement(ms[j++]);
    f.finish();
    return std::make_pair(f.current(), f.counts());
  };
  std::vector<FusedState> a, b;
  const auto [sa, ca] = go(0.0, a);
  const auto [sb, cb] = go(0.31, b);
  CHECK(cb.rewinds > 100);
  CHECK(ca.rewinds == 0);
  CHECK(ca.gated == 1);
  CHECK(cb.gated == 1);
  CHECK(ca.applied == cb.applied);
  CHECK(ca.untrusted == cb.untrusted);
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].t == b[i].t);
    worst = std::max({worst, std::abs(a[i].pose.x - b[i].pose.x), std::abs(a[i].pose.y - b[i].pose.y),
                      std::abs(angle_diff(a[i].pose.theta, b[i].pose.theta)), (a[i].cov - b[i].cov).cwiseAbs().maxCoeff()});
  }
  CHECK(worst < 1e-9);
  CHECK(std::abs(sa.pose.x - sb.pose.x) < 1e-9);
  CHECK(std::abs(angle_diff(sa.pose.theta, sb.pose.theta)) < 1e-9);

  // Older than the history: dropped and counted.
  std::vector<FusedState> c;
  FusionOptions opt;
  opt.history = 0.2;
  Fusion f(opt, Fusion::OutputRate::frames, [&](const FusedState& s) { c.push_back(s); });
  f.set_start(run.truth[0], diag(1e-4, 1e-4, 1e-4));
  for (std::size_t i = 0; i < 100; ++i) f.add_odometry({run.t[i], run.odom[i]});
  f.add_measurement(meas(run.t[50], run.truth[50], 1e-5, 1e-6));
  f.add_measurement(meas(run.t[95], run.truth[95], 1e-5, 1e-6));
  CHECK(f.counts().too_old == 1);
  CHECK(f.counts().applied == 1);
  CHECK(f.counts().rewinds == 1);
  CHECK(c.size() == 1);
  f.add_measurement(meas(run.t[0] - 1, run.truth[0], 1e-5, 1e-6));
  CHECK(f.counts().outside_odometry == 1);
}

TEST_CASE("fusion: heading arithmetic across +-pi") {
  // Driving a circle through theta = +-pi; measurements on both sides of the cut.
  Fusion f;
  f.set_start({0, 0, kPi - 0.05}, diag(1e-4, 1e-4, 1e-4));
  std::vector<FusedState> out;
  Fusion g({}, Fusion::OutputRate::odom, [&](const FusedState& s) { out.push_back(s); });
  g.set_start({0, 0, kPi - 0.05}, diag(1e-4, 1e-4, 1e-4));
  Pose2 truth{0, 0, kPi - 0.05};
  for (int i = 0; i < 100; ++i) {
    const double t = i * 0.02;
    g.add_odometry({t, truth}, {});
    // measurements that sit 0.002 rad to the other side of the truth, alternating
    g.add_measurement(meas(t, {truth.x, truth.y, wrap_angle(truth.theta + (i % 2 ? 0.002 : -0.002))}, 1e-5, 1e-6));
    truth = truth.compose({0.01, 0, 0.001});
  }
  double worst = 0, jump = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    worst = std::max(worst, std::abs(angle_diff(out[i].pose.theta, kPi - 0.05 + 0.001 * static_cast<double>(i))));
    if (i) jump = std::max(jump, std::abs(angle_diff(out[i].pose.theta, out[i - 1].pose.theta)));
    CHECK(out[i].pose.theta >= -kPi);
    CHECK(out[i].pose.theta < kPi);
    if (i) CHECK(out[i].cov(2, 2) < 2e-6);
  }
  CHECK(worst < 0.003);
  CHECK(jump < 0.01);
  CHECK(g.counts().gated == 0);
  // The update itself: state just below +pi, measurement just above -pi.
  Eigen::Vector3d x(0, 0, kPi - 0.01);
  Eigen::Matrix3d P = diag(1, 1, 1e-4);
  REQUIRE(Fusion::update(x, P, meas(0, {0, 0, -kPi + 0.01}, 1, 1e-4, false, false, true), 5.0));
  CHECK(std::abs(angle_diff(x(2), kPi)) < 1e-12);
  CHECK(P(2, 2) == rel(0.5e-4));
}

TEST_CASE("fusion: process noise grows with distance and turning, not with time") {
  Eigen::Vector3d x(0, 0, 0);
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  ProcessNoise q;
  Fusion::predict(x, P, {0, 0, 0}, q);
  CHECK(P.cwiseAbs().maxCoeff() == 0);
  Fusion::predict(x, P, {2.0, 0, 0}, q);
  CHECK(x(0) == doctest::Approx(2.0));
  CHECK(P(0, 0) == rel(2 * q.forward));
  CHECK(P(1, 1) == rel(2 * q.lateral));
  CHECK(P(2, 2) == rel(2 * q.heading_drift));
  Eigen::Matrix3d P2 = Eigen::Matrix3d::Zero();
  x = {0, 0, kPi / 2};
  Fusion::predict(x, P2, {0, 0, 1.0}, q);
  CHECK(P2(2, 2) == doctest::Approx(q.turn));
  CHECK(x(2) == doctest::Approx(kPi / 2 + 1.0));
  // Heading uncertainty turns into lateral position uncertainty when driving on.
  Eigen::Matrix3d P3 = diag(0, 0, 1e-4);
  x = {0, 0, 0};
  Fusion::predict(x, P3, {1.0, 0, 0}, ProcessNoise{0, 0, 0, 0});
  CHECK(P3(1, 1) == rel(1e-4));
  CHECK(P3(0, 0) == doctest::Approx(0).scale(1));
}

TEST_CASE("fusion: measurement records and malformed or out-of-order odometry") {
  const Where w{"m.jsonl", 3};
  auto m = parse_measurement(Json::parse(R"({"version":1,"frame":4,"t":1.5,"match":{"ok":true,"pose":{"x":1,"y":2,"theta":0.5}},
    "cred":{"x":{"trusted":true,"variance":1e-5},"y":{"trusted":false,"variance":null},"theta":{"trusted":true,"variance":2e-7}}})"),
                             w, 0.1);
  CHECK(m.t == doctest::Approx(1.4));
  CHECK(m.frame == 4);
  CHECK(m.trusted[0]);
  CHECK_FALSE(m.trusted[1]);
  CHECK(m.variance[2] == 2e-7);
  m = parse_measurement(Json::parse(R"({"t":1.5,"match":{"ok":false,"reason":"no lines"}})"), w);
  CHECK_FALSE(m.ok);
  CHECK_FALSE(m.any_trusted());
  CHECK_THROWS_WITH_AS(parse_measurement(Json::parse(R"({"t":1.5})"), w), doctest::Contains("m.jsonl:3: match"), InputError);
  CHECK_THROWS_WITH_AS(parse_measurement(Json::parse(R"({"t":1,"match":{"ok":true,"pose":{"x":1,"y":2,"theta":0}}})"), w),
                       doctest::Contains("m.jsonl:3: cred"), InputError);
  CHECK_THROWS_WITH_AS(
      parse_measurement(Json::parse(R"({"t":1,"match":{"ok":true,"pose":{"x":1,"y":2,"theta":0}},"cred":{"x":{"trusted":true,"variance":null},"y":{"trusted":false},"theta":{"trusted":false}}})"), w),
      doctest::Contains("m.jsonl:3: cred.x.variance"), InputError);

  const auto dir = std::filesystem::temp_directory_path() / "tileloc_test_fusion";
  std::filesystem::create_directories(dir);
  const auto odom = (dir / "odom.jsonl").string();
  {
    std::ofstream o(odom);
    o << R"({"version":1,"t":0,"x":0,"y":0,"theta":0})" "\n"
      << R"({"version":1,"t":0.02,"x":0.01,"y":0,"theta":0})" "\n"
      << R"({"version":1,"t":0.01,"x":0.02,"y":0,"theta":0})" "\n"
      << R"({"version":1,"t":0.04,"x":0.03,"y":0,"theta":0})" "\n";
  }
  std::ostringstream out;
  RecordWriter wr(out);
  FuseStreamsOptions opt;
  opt.start = Pose2{1, 1, 0};
  CHECK_THROWS_WITH_AS(fuse_streams(odom, "", wr, opt), doctest::Contains((odom + ":3: t: odometry out of order").c_str()),
                       InputError);
  CHECK(out.str().find("\"t\":0.04") == std::string::npos);  // nothing after the bad sample
  std::ostringstream out2;
  RecordWriter wr2(out2);
  opt.skip_invalid = true;
  const auto run = fuse_streams(odom, "", wr2, opt);
  CHECK(run.skipped == 1);
  CHECK(run.written == 3);
  CHECK(run.counts.odometry == 3);
  {
    std::ofstream o(odom);
    o << R"({"version":1,"t":0,"x":0,"y":0,"theta":0})" "\n" << R"({"version":1,"t":0.02,"x":"a","y":0,"theta":0})" "\n";
  }
  std::ostringstream out3;
  RecordWriter wr3(out3);
  opt.skip_invalid = false;
  CHECK_THROWS_WITH_AS(fuse_streams(odom, "", wr3, opt), doctest::Contains((odom + ":2: x").c_str()), InputError);
  std::filesystem::remove_all(dir);
}

TEST_CASE("fusion: correlated measurement errors enter the update as a full covariance") {
  // The update of a prior N(x0, P) by z with covariance R is the information-form mean
  // (P^-1 + R^-1)^-1 (P^-1 x0 + R^-1 z). With y and theta errors correlated at -0.85 (the lever
  // arm of offsets extrapolated from lines ahead of the robot), a measurement whose heading sits
  // above the prior says that its y reads low: the update moves y up, where the diagonal update
  // leaves it alone.
  VisionMeasurement m = meas(0, Pose2{1.0, 2.0, 0.01}, 4e-6, 1e-6);
  m.correlation = {0.1, 0.2, -0.85};
  Eigen::Matrix3d R;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) R(a, b) = m.covariance(a, b);
  CHECK(R(1, 2) == rel(-0.85 * std::sqrt(4e-6 * 1e-6)));
  CHECK(R(2, 1) == R(1, 2));
  CHECK(R(0, 0) == 4e-6);
  const Eigen::Vector3d x0(1.0, 2.0, 0.0);
  const Eigen::Matrix3d P = diag(1e-5, 1e-5, 1e-5);
  Eigen::Vector3d x = x0;
  Eigen::Matrix3d Pn = P;
  REQUIRE(Fusion::update(x, Pn, m, 0, nullptr));
  const Eigen::Vector3d z(1.0, 2.0, 0.01);
  const Eigen::Matrix3d info = P.inverse() + R.inverse();
  const Eigen::Vector3d expect = info.inverse() * (P.inverse() * x0 + R.inverse() * z);
  for (int a = 0; a < 3; ++a) CHECK(x(a) == doctest::Approx(expect(a)).epsilon(1e-9));
  CHECK((Pn - info.inverse()).cwiseAbs().maxCoeff() < 1e-15);
  CHECK(x(1) > 2.0 + 1e-4);  // moved by the correlated heading
  VisionMeasurement d = m;
  d.correlation = {0, 0, 0};
  Eigen::Vector3d xd = x0;
  Eigen::Matrix3d Pd = P;
  REQUIRE(Fusion::update(xd, Pd, d, 0, nullptr));
  CHECK(xd(1) == doctest::Approx(2.0).epsilon(1e-12));
  // only x and y trusted: their own 2x2 block
  VisionMeasurement two = m;
  two.trusted = {true, true, false};
  Eigen::Vector3d x2 = x0;
  Eigen::Matrix3d P2 = P;
  REQUIRE(Fusion::update(x2, P2, two, 0, nullptr));
  CHECK(x2(2) == doctest::Approx(0.0));
}

TEST_CASE("fusion: cred.correlation is read and checked") {
  auto rec = [](const std::string& corr) {
    return Json::parse(R"({"version":1,"t":1,"match":{"ok":true,"pose":{"x":1,"y":2,"theta":0}},"cred":{)"
                       R"("x":{"trusted":true,"variance":1e-6},"y":{"trusted":true,"variance":1e-6},)"
                       R"("theta":{"trusted":true,"variance":1e-6},"correlation":)" +
                       corr + "}}");
  };
  const Where w{"m.jsonl", 4};
  CHECK(parse_measurement(rec("null"), w).correlation[2] == 0);
  const VisionMeasurement m = parse_measurement(rec(R"({"xy":0.1,"xtheta":-0.2,"ytheta":-0.8})"), w);
  CHECK(m.correlation[0] == 0.1);
  CHECK(m.correlation[2] == -0.8);
  for (const std::string bad : {R"({"xy":1.0,"xtheta":0,"ytheta":0})", R"({"xy":0,"xtheta":0})", R"([0.1])",
                                R"({"xy":0.9,"xtheta":0.9,"ytheta":-0.9})"}) {
    CAPTURE(bad);
    try {
      (void)parse_measurement(rec(bad), w);
      FAIL("expected an InputError");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find("m.jsonl:4: cred.correlation") != std::string::npos);
    }
  }
}
