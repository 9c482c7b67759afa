#include <doctest/doctest.h>

#include <cmath>
#include <random>

#include "tileloc/calib/latency.hpp"

using namespace tileloc;

namespace {
// Normalized LED levels of a counter floor(t / P) seen with exposure E, LEDs `gain` times
// brighter than saturation, plus noise (numerical integration, as a camera sees it).
std::vector<double> levels(double tc, int bits, double P, double E, double gain, double noise, std::mt19937& rng) {
  std::normal_distribution<double> nd(0.0, noise);
  std::vector<double> out;
  for (int i = 0; i < bits; ++i) {
    int on = 0;
    const int N = 400;
    for (int q = 0; q < N; ++q) {
      const double t = tc + E * ((q + 0.5) / N - 0.5);
      const auto c = static_cast<long long>(std::floor(t / P));
      on += (c >> i) & 1;
    }
    out.push_back(std::clamp(std::min(1.0, gain * on / double(N)) + nd(rng), 0.0, 1.0));
  }
  return out;
}
}  // namespace

TEST_CASE("latency: decoding recovers the simulated latency through exposure blur and saturation") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ut(10.0, 200.0);
  std::normal_distribution<double> jitter(0.0, 0.004);
  LedBoard b;
  b.uv.assign(12, cv::Point2d(0, 0));
  b.period = 1e-3;
  b.exposure = 0.008;
  LatencyOptions opt;
  opt.board = b;
  const double latency = 0.030;
  // gain 1: the partly lit bit 3 pins the time to about a millisecond. gain 1.6 (LEDs
  // saturate): a range of up to 6 ms fits equally; its centre is unbiased on average.
  for (double gain : {1.0, 1.6}) {
    double sum = 0, worst = 0;
    int ok = 0;
    for (int k = 0; k < 150; ++k) {
      const double tc = ut(rng);
      const double lat = latency + jitter(rng);
      FrameLatency f;
      decode_counter(levels(tc, 12, b.period, b.exposure, gain, 0.02, rng), tc + lat, b, gain, opt, f);
      if (!f.ok) continue;
      ++ok;
      sum += f.latency - lat;
      worst = std::max(worst, std::abs(f.latency - lat));
      CHECK(f.counter == (static_cast<long long>(std::floor(f.t_counter / b.period)) & 4095));
    }
    MESSAGE("latency gain " << gain << ": " << ok << " decoded, mean error " << 1e3 * sum / ok << " ms, worst "
                            << 1e3 * worst << " ms");
    CHECK(ok >= 140);
    CHECK(worst < (gain == 1.0 ? 0.0012 : 0.0065));
    CHECK(std::abs(sum / ok) < 0.0005);
  }
  // Instantaneous exposure: the counter shows the millisecond; the middle of it is reported.
  b.exposure = 0;
  FrameLatency f;
  decode_counter(levels(5.0004, 12, 1e-3, 0.0, 1.0, 0.0, rng), 5.0204, b, 1.0, opt, f);
  REQUIRE(f.ok);
  CHECK(f.counter == 5000 % 4096);
  CHECK(f.latency == doctest::Approx(0.0199).epsilon(0.01));
}

TEST_CASE("latency: hidden high bits make a frame ambiguous; noise makes it bad") {
  std::mt19937 rng(5);
  LedBoard b;
  b.uv.assign(12, cv::Point2d(0, 0));
  b.exposure = 0.008;
  LatencyOptions opt;
  opt.board = b;
  auto lv = levels(42.1234, 12, 1e-3, 0.008, 1.0, 0.01, rng);
  // Bits 9..11 unreadable: counters 512 ms apart fit equally well within the +-0.5 s window.
  for (int i = 9; i < 12; ++i) lv[i] = NAN;
  FrameLatency f;
  decode_counter(lv, 42.1434, b, 1.0, opt, f);
  CHECK_FALSE(f.ok);
  CHECK(f.reason.find("ambiguous") != std::string::npos);
  // Pure noise: no counter fits.
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<double> noise(12);
  int bad = 0;
  for (int k = 0; k < 20; ++k) {
    for (double& v : noise) v = u01(rng);
    FrameLatency g;
    decode_counter(noise, 10.0 + k, b, 1.0, opt, g);
    bad += !g.ok;
  }
  CHECK(bad >= 18);
}
