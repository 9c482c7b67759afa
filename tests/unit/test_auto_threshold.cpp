#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "tileloc/plan/auto_threshold.hpp"
#include "tileloc/plan/edges.hpp"

using namespace tileloc;

namespace {
// A checkerboard of s-pixel squares (gray levels 40 and 200) with Gaussian noise of sd 2.
cv::Mat checkerboard(int s, int w = 320, int h = 240) {
  cv::Mat img(h, w, CV_8UC1);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) img.at<uchar>(v, u) = ((u / s + v / s) % 2) ? 200 : 40;
  cv::Mat noise(h, w, CV_16SC1);
  cv::RNG(5).fill(noise, cv::RNG::NORMAL, 0, 2);
  cv::Mat out;
  img.convertTo(out, CV_16SC1);
  out += noise;
  out.convertTo(img, CV_8UC1);
  return img;
}
cv::Mat speckle(double sd, int seed = 7) {
  cv::Mat img(240, 320, CV_8UC1);
  cv::RNG(seed).fill(img, cv::RNG::NORMAL, 128, sd);
  return img;
}
EdgeOptions automatic(EdgeDetector d) {
  EdgeOptions o;
  o.detector = d;
  return o;
}
}  // namespace

TEST_CASE("auto thresholds: histogram quantiles") {
  ResponseHistogram h{0.5, {0, 4, 4, 2}};  // samples in [0.5, 1), [1, 1.5), [1.5, 2)
  CHECK(h.total() == 10);
  CHECK(h.quantile(0.5) == doctest::Approx(1.125));
  CHECK(h.quantile(0.2) == doctest::Approx(0.75));
  CHECK(h.quantile(1.0) == doctest::Approx(2.0));
  CHECK(ResponseHistogram{}.quantile(0.5) == 0);
}

TEST_CASE("auto thresholds: every detector's follow the noise level, in its own units") {
  for (EdgeDetector d : {EdgeDetector::sobel, EdgeDetector::canny, EdgeDetector::laplace, EdgeDetector::wlv}) {
    INFO(to_string(d));
    // smoothing of 1 pixel: at 2 the Laplacian of white noise on 8-bit data is at its quantization
    EdgeOptions o = automatic(d);
    o.smooth = 1;
    const EdgeThresholds tq = resolve_thresholds(speckle(3), o), tl = resolve_thresholds(speckle(12), o);
    CHECK(tl.low > 1.5 * tq.low);
    CHECK(tl.high > tl.low);
    CHECK(std::isfinite(tl.high));
    CHECK_FALSE(tl.strong);
    CHECK_FALSE(tq.strong);
    // the factors are of the detector's own median: low / high is their ratio
    const EdgeThresholds f = auto_factors(d);
    if (d != EdgeDetector::canny) CHECK(tl.low / tl.high == doctest::Approx(f.low / f.high).epsilon(0.02));
    // fixed mode: the detector's defaults
    EdgeOptions fx = o;
    fx.auto_threshold = false;
    CHECK(resolve_thresholds(speckle(12), fx).low == default_thresholds(d).low);
  }
}

TEST_CASE("auto thresholds: a checkerboard is a strong-edged floor, speckle is not") {
  // (squares of 12 pixels, whose edges cover most of the frame, are not recognised: the median
  // is then itself an edge strength)
  for (int s : {25, 40}) {
    INFO("square " << s);
    const cv::Mat board = checkerboard(s);
    for (EdgeDetector d : {EdgeDetector::sobel, EdgeDetector::canny, EdgeDetector::laplace, EdgeDetector::wlv}) {
      INFO(to_string(d));
      const EdgeThresholds t = resolve_thresholds(board, automatic(d));
      CHECK(t.strong);
      CHECK(std::isinf(t.high) == (d != EdgeDetector::canny));
      // the board's edges survive (canny, on the uniform edges of a synthetic board, keeps a
      // few per cent of them: its lower threshold, a quantile of its ridges, is near their
      // common strength)
      const EdgeMap e = detect_edges(board, automatic(d));
      // laplace marks one pixel per zero crossing, and only above the 0.9 quantile of its jumps)
      const double perimeter = (240 + 320) / s * 240;
      if (d == EdgeDetector::canny) CHECK(e.count > 0);
      else CHECK(e.count > (d == EdgeDetector::laplace ? 0.2 : 0.5) * perimeter);
    }
  }
  // with the rule off, the upper threshold and the guard drop the board's edges
  EdgeOptions off = automatic(EdgeDetector::sobel);
  off.strong_edge_ratio = 0;
  CHECK_FALSE(resolve_thresholds(checkerboard(40), off).strong);
  CHECK(detect_edges(checkerboard(40), off).count < 0.1 * detect_edges(checkerboard(40), automatic(EdgeDetector::sobel)).count);
  // speckle with two strong lines (a wall's foot, tape) stays an ordinary floor
  cv::Mat cluttered = speckle(12);
  for (int k = 0; k < 2; ++k) cv::line(cluttered, {0, 60 + 100 * k}, {319, 90 + 100 * k}, cv::Scalar(250), 1);
  CHECK_FALSE(resolve_thresholds(cluttered, automatic(EdgeDetector::sobel)).strong);
}
