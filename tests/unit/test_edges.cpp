#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include <opencv2/core.hpp>

#include "tileloc/plan/auto_threshold.hpp"
#include "tileloc/plan/edges.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/units.hpp"

using namespace tileloc;

namespace {
// Vertical step: value a left of column c, b from column c on.
cv::Mat step_image(int a, int b, int c = 50, int w = 100, int h = 40) {
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(a));
  img.colRange(c, w).setTo(b);
  return img;
}
// One-pixel dark vertical line of the given depth at column c on a flat background.
cv::Mat line_image(int depth, int c = 50, int w = 100, int h = 40, int bg = 150) {
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(bg));
  img.col(c).setTo(bg - depth);
  return img;
}
// Columns holding edges in row v.
std::vector<int> edge_cols(const EdgeMap& e, int v) {
  std::vector<int> cols;
  for (int u = 0; u < e.strength.cols; ++u)
    if (e.strength.at<float>(v, u) > 0) cols.push_back(u);
  return cols;
}
// The detectors on their own: no pre-smoothing, fixed thresholds (for the unsmoothed test
// images: sobel/canny 40..250/100, the others their defaults).
EdgeOptions raw(EdgeDetector d = EdgeDetector::sobel) {
  EdgeOptions o;
  o.detector = d;
  o.smooth = 0;
  o.auto_threshold = false;
  if (d == EdgeDetector::sobel) o.low = 40, o.high = 250;
  if (d == EdgeDetector::canny) o.low = 40, o.high = 100;
  return o;
}
}  // namespace

TEST_CASE("edges: sobel dual threshold keeps medium steps, drops faint and strong ones") {
  EdgeOptions o = raw();
  CHECK(resolve_thresholds(step_image(100, 120), o).low == 40);
  CHECK(resolve_thresholds(step_image(100, 120), o).high == 250);
  // a step of 20 gray levels: magnitude 4 * 20 = 80 at the two columns around the step
  EdgeMap e = detect_edges(step_image(100, 120), o);
  CHECK(edge_cols(e, 20) == std::vector<int>{49, 50});
  CHECK(e.strength.at<float>(20, 49) == doctest::Approx(80));
  CHECK(e.count == 2 * 38);  // border rows are never edges
  // a step of 100: magnitude 400 > high (clutter), a step of 5: 20 < low (speckle)
  CHECK(detect_edges(step_image(100, 200), o).count == 0);
  CHECK(detect_edges(step_image(100, 105), o).count == 0);
  // explicit thresholds override the defaults
  o.high = 1000;
  CHECK(detect_edges(step_image(100, 200), o).count == 2 * 38);
}

TEST_CASE("edges: sobel on a thin grout line gives one edge on each side, none on the line") {
  EdgeMap e = detect_edges(line_image(20), raw());
  CHECK(edge_cols(e, 10) == std::vector<int>{49, 51});
  CHECK(e.gx.at<short>(10, 49) == -80);  // darker to the right
  CHECK(e.gx.at<short>(10, 51) == 80);
}

TEST_CASE("edges: canny thins a step to one pixel per row") {
  EdgeOptions o = raw(EdgeDetector::canny);
  EdgeMap e = detect_edges(step_image(100, 130), o);
  for (int v = 2; v < 38; ++v) {
    const auto cols = edge_cols(e, v);
    REQUIRE(cols.size() == 1);
    CHECK((cols[0] == 49 || cols[0] == 50));
  }
  CHECK(detect_edges(step_image(100, 105), o).count == 0);
}

TEST_CASE("edges: laplace marks the zero crossing of a step and both sides of a line") {
  EdgeOptions o = raw(EdgeDetector::laplace);
  // Laplacian +20 at column 49, -20 at column 50: one crossing (jump 40), marked at 49 (tie)
  EdgeMap e = detect_edges(step_image(100, 120), o);
  CHECK(edge_cols(e, 20) == std::vector<int>{49});
  CHECK(e.strength.at<float>(20, 49) == doctest::Approx(40));
  // a line of depth 20: Laplacian -20, +40, -20: crossings on both sides (jump 60)
  e = detect_edges(line_image(20), o);
  const auto cols = edge_cols(e, 20);
  REQUIRE(cols.size() == 2);
  CHECK(cols[0] == 49);
  CHECK(cols[1] == 51);
  // a faint step (jump 2*4 = 8 < low) gives nothing
  CHECK(detect_edges(step_image(100, 104), o).count == 0);
}

TEST_CASE("edges: weighted local variance responds in a band around the step only") {
  EdgeOptions o = raw(EdgeDetector::wlv);
  EdgeMap e = detect_edges(step_image(100, 130), o);
  const auto cols = edge_cols(e, 20);
  REQUIRE(!cols.empty());
  CHECK(cols.front() >= 47);
  CHECK(cols.back() <= 52);
  CHECK(e.strength.at<float>(20, 49) > e.strength.at<float>(20, 47));
  CHECK(detect_edges(step_image(100, 100), o).count == 0);
}

TEST_CASE("edges: the static mask removes edges") {
  EdgeOptions o = raw();
  o.mask = cv::Mat::zeros(40, 100, CV_8UC1);
  o.mask.rowRange(0, 20).setTo(255);
  EdgeMap e = detect_edges(step_image(100, 120), o);
  CHECK(e.count == 2 * 19);  // rows 20..38
  CHECK(edge_cols(e, 10).empty());
  o.mask = cv::Mat::zeros(10, 10, CV_8UC1);
  CHECK_THROWS_AS(detect_edges(step_image(100, 120), o), InputError);
}

TEST_CASE("edges: automatic thresholds follow the speckle level") {
  cv::RNG rng(7);
  cv::Mat quiet(120, 160, CV_8UC1), loud(120, 160, CV_8UC1);
  rng.fill(quiet, cv::RNG::NORMAL, 128, 2);
  rng.fill(loud, cv::RNG::NORMAL, 128, 8);
  EdgeOptions o = raw();
  o.auto_threshold = true;
  o.low = o.high = std::numeric_limits<double>::quiet_NaN();
  const EdgeThresholds tq = resolve_thresholds(quiet, o), tl = resolve_thresholds(loud, o);
  // Sobel of white noise: each derivative has sd sqrt(12) sigma; magnitude median ~ 1.18 * that
  CHECK(tl.low == doctest::Approx(auto_factors(EdgeDetector::sobel).low * 1.1774 * std::sqrt(12.0) * 8).epsilon(0.1));
  CHECK(tl.low > 3 * tq.low);
  CHECK(tl.high > tl.low);
  // on the loud image the automatic low threshold keeps few pure-noise pixels
  EdgeMap e = detect_edges(loud, o);
  CHECK(e.count < 0.1 * 118 * 158);
  o.low = 10;  // explicit bound wins
  CHECK(resolve_thresholds(loud, o).low == 10);
}

TEST_CASE("edges: automatic thresholds equal those of the plain per-sample histogram") {
  // The frame histogram written out as the clear loop: every fourth pixel of every second row,
  // outside the mask, bin = floor(|Sobel|).
  auto plain = [](const cv::Mat& g, const cv::Mat& mask) {
    std::vector<long> hist(1450, 0);
    for (int v = 1; v < g.rows - 1; v += 2)
      for (int u = 1; u < g.cols - 1; u += 4) {
        if (!mask.empty() && mask.at<uchar>(v, u)) continue;
        auto p = [&](int dv, int du) { return int(g.at<uchar>(v + dv, u + du)); };
        const int gx = (p(-1, 1) - p(-1, -1)) + 2 * (p(0, 1) - p(0, -1)) + (p(1, 1) - p(1, -1));
        const int gy = (p(1, -1) + 2 * p(1, 0) + p(1, 1)) - (p(-1, -1) + 2 * p(-1, 0) + p(-1, 1));
        ++hist[static_cast<size_t>(std::sqrt(double(gx * gx + gy * gy)))];
      }
    return hist;
  };
  cv::RNG rng(11);
  for (const cv::Size sz : {cv::Size(640, 480), cv::Size(611, 37), cv::Size(18, 9), cv::Size(5, 5), cv::Size(33, 3)}) {
    for (int k = 0; k < 3; ++k) {
      cv::Mat g(sz, CV_8UC1);
      // speckle of three levels, and a full-range image (the largest magnitudes and bins)
      if (k < 2) rng.fill(g, cv::RNG::NORMAL, 128, k == 0 ? 3 : 20);
      else rng.fill(g, cv::RNG::UNIFORM, 0, 256);
      EdgeOptions o = raw();
      o.auto_threshold = true;
      o.low = o.high = std::numeric_limits<double>::quiet_NaN();
      if (k == 1) {
        o.mask = cv::Mat::zeros(sz, CV_8UC1);
        o.mask.colRange(0, sz.width / 3).setTo(1);
      }
      const EdgeThresholds fast = resolve_thresholds_smoothed(g, o);
      const EdgeThresholds ref = auto_thresholds(plain(g, o.mask), o);
      INFO(sz.width << "x" << sz.height << " case " << k);
      CHECK(fast.low == ref.low);
      CHECK(fast.high == ref.high);
    }
  }
}

TEST_CASE("edges: direction filter keeps gradients near the grid normals") {
  const DirectionFilter off;
  CHECK(off.keep(1, 1));
  const DirectionFilter f0(0.0, deg2rad(10));
  CHECK(f0.keep(1, 0));
  CHECK(f0.keep(0, -3));
  CHECK(f0.keep(std::cos(deg2rad(8)), std::sin(deg2rad(8))));
  CHECK_FALSE(f0.keep(std::cos(deg2rad(12)), std::sin(deg2rad(12))));
  CHECK_FALSE(f0.keep(1, 1));
  // heading 30 deg: world x is at -30 deg in the robot frame
  const DirectionFilter f30(deg2rad(30), deg2rad(5));
  CHECK(f30.keep(std::cos(deg2rad(-30)), std::sin(deg2rad(-30))));
  CHECK(f30.keep(std::cos(deg2rad(60)), std::sin(deg2rad(60))));
  CHECK_FALSE(f30.keep(1, 0));
  // image gradient through a Jacobian: a floor that is the image rotated by 90 deg
  // (x = -v, y = -u): image gradient (1, 0) is floor gradient along -y
  CHECK(f0.keep_image_gradient(1, 0, 0, -1, -1, 0));
  CHECK_FALSE(f30.keep_image_gradient(1, 0, 0, -1, -1, 0));
}

TEST_CASE("edges: pre-smoothing and the fixed defaults") {
  EdgeOptions o;  // the tool's defaults: smooth 2, automatic thresholds
  CHECK(o.smooth == 2.0);
  CHECK(o.auto_threshold);
  o.auto_threshold = false;
  const EdgeThresholds d = default_thresholds(EdgeDetector::sobel);
  // smoothed (sigma 2) step of 20: peak magnitude ~ 4 * 20 * 0.4 = 32 lies inside the defaults
  EdgeMap e = detect_edges(step_image(100, 120), o);
  const auto cols = edge_cols(e, 20);
  REQUIRE(!cols.empty());
  CHECK(cols.front() >= 45);
  CHECK(cols.back() <= 54);
  double peak = 0;
  for (int u = 40; u < 60; ++u) peak = std::max<double>(peak, std::hypot(e.gx.at<short>(20, u), e.gy.at<short>(20, u)));
  CHECK(peak > d.low);
  CHECK(peak < d.high);
  CHECK(peak == doctest::Approx(32).epsilon(0.15));
  // smoothing removes pixel-scale noise: fewer edges than unsmoothed at the same thresholds
  cv::RNG rng(3);
  cv::Mat noisy(120, 160, CV_8UC1);
  rng.fill(noisy, cv::RNG::NORMAL, 128, 6);
  EdgeOptions r = o;
  r.smooth = 0;
  CHECK(detect_edges(noisy, o).count * 5 < detect_edges(noisy, r).count);
}

TEST_CASE("edges: detector names") {
  CHECK(parse_edge_detector("wlv") == EdgeDetector::wlv);
  CHECK(to_string(EdgeDetector::laplace) == "laplace");
  CHECK_THROWS_AS(parse_edge_detector("prewitt"), UsageError);
}

namespace {
// A blurred vertical step of height 60 whose edge is at column position x0 (pixel centres at
// integers): value = 100 + 60 * Phi((u - x0) / sigma), Phi the normal CDF.
cv::Mat soft_step(double x0, double sigma, int w = 80, int h = 30) {
  cv::Mat img(h, w, CV_8UC1);
  for (int u = 0; u < w; ++u) {
    const double phi = 0.5 * std::erfc(-(u - x0) / (sigma * std::sqrt(2.0)));
    img.col(u).setTo(cv::saturate_cast<uchar>(100 + 60 * phi));
  }
  return img;
}
}  // namespace

TEST_CASE("edges: thin sobel edges keep one pixel per crossing, at the edge's sub-pixel position") {
  EdgeOptions o;
  o.smooth = 0;
  o.auto_threshold = false;
  o.low = 10, o.high = 1000;
  for (const double x0 : {40.0, 40.3, 40.5, 39.8}) {
    CAPTURE(x0);
    const cv::Mat img = soft_step(x0, 1.5);
    const EdgeMap band = detect_edges(img, o);
    o.thin = true;
    const EdgeMap thin = detect_edges(img, o);
    o.thin = false;
    CHECK(!band.thin);
    CHECK(band.offset.empty());
    REQUIRE(thin.thin);
    REQUIRE(thin.offset.size() == static_cast<size_t>(thin.count));
    // the band is several pixels wide, the thin map one pixel per row (rows 1 .. h-2)
    CHECK(edge_cols(band, 15).size() >= 3);
    size_t k = 0;
    for (int v = 1; v < img.rows - 1; ++v) {
      const std::vector<int> cols = edge_cols(thin, v);
      REQUIRE(cols.size() == 1);
      const cv::Vec2f d = thin.offset[k++];
      CHECK(d[1] == 0.0f);  // a horizontal gradient: displaced along u only
      // the 8-bit rounding of the ramp leaves a few hundredths of a pixel
      CHECK(std::abs(cols[0] + d[0] - x0) < 0.08);
    }
  }
  // Only the sobel detector has it.
  o.thin = true;
  o.detector = EdgeDetector::canny;
  CHECK_THROWS_AS(detect_edges(soft_step(40, 1.5), o), UsageError);
}
