#include "tileloc/plan/auto_threshold.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <opencv2/imgproc.hpp>

namespace tileloc {

long ResponseHistogram::total() const {
  long n = 0;
  for (long c : count) n += c;
  return n;
}

double ResponseHistogram::quantile(double q) const {
  const long n = total();
  if (n == 0) return 0;
  const double want = q * static_cast<double>(n);
  double acc = 0;
  for (size_t k = 0; k < count.size(); ++k) {
    const double c = static_cast<double>(count[k]);
    if (c > 0 && acc + c >= want) return bin * (static_cast<double>(k) + (want - acc) / c);
    acc += c;
  }
  return bin * static_cast<double>(count.size());
}

EdgeThresholds auto_factors(EdgeDetector d) {
  switch (d) {
    case EdgeDetector::sobel: return {2.0, 5.0};
    case EdgeDetector::canny: return {1.0, 2.0};
    case EdgeDetector::laplace: return {2.0, 8.0};
    case EdgeDetector::wlv: return {2.0, 6.0};
  }
  return {2.0, 5.0};
}

double strong_edge_low_quantile(EdgeDetector d) { return d == EdgeDetector::canny ? 0.85 : 0.9; }

bool strong_edged_floor(const ResponseHistogram& sobel, double ratio) {
  if (!(ratio > 0) || sobel.total() == 0) return false;
  // A median below 4, the magnitude of a one-gray-level step, is the 8-bit quantization of a
  // flat image rather than its speckle: there the ratio says nothing.
  const double median = std::max(sobel.quantile(0.5), 4.0);
  return sobel.quantile(kStrongEdgeQuantile) > ratio * median;
}

EdgeThresholds thresholds_from_histogram(const ResponseHistogram& hist, const EdgeOptions& o) {
  EdgeThresholds t = default_thresholds(o.detector);
  if (hist.total() == 0) return t;
  const EdgeThresholds f = auto_factors(o.detector);
  const double lf = std::isnan(o.auto_low_factor) ? f.low : o.auto_low_factor;
  const double hf = std::isnan(o.auto_high_factor) ? f.high : o.auto_high_factor;
  const double median = std::max(hist.quantile(0.5), hist.bin);
  t.low = lf * median;
  t.high = std::max(hf * median, t.low + hist.bin);
  return t;
}

namespace {

// Samples: every fourth pixel of every second row, inside the one-pixel border (two pixels for
// the detectors that look at a neighbour's response), outside the mask.
template <class F>
void for_each_sample(const cv::Mat& g, const cv::Mat& mask, int border, F f) {
  for (int v = border; v < g.rows - border; v += 2) {
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(v);
    for (int u = border; u < g.cols - border; u += 4)
      if (!m || !m[u]) f(u, v);
  }
}

void add(ResponseHistogram& h, double x) {
  const size_t k = static_cast<size_t>(std::max(0.0, x / h.bin));
  if (k >= h.count.size()) h.count.resize(k + 1, 0);
  ++h.count[k];
}

int sobel_x(const cv::Mat& g, int u, int v) {
  const uchar *r0 = g.ptr<uchar>(v - 1), *r1 = g.ptr<uchar>(v), *r2 = g.ptr<uchar>(v + 1);
  return (r0[u + 1] - r0[u - 1]) + 2 * (r1[u + 1] - r1[u - 1]) + (r2[u + 1] - r2[u - 1]);
}
int sobel_y(const cv::Mat& g, int u, int v) {
  const uchar *r0 = g.ptr<uchar>(v - 1), *r2 = g.ptr<uchar>(v + 1);
  return (r2[u - 1] + 2 * r2[u] + r2[u + 1]) - (r0[u - 1] + 2 * r0[u] + r0[u + 1]);
}
int laplacian(const cv::Mat& g, int u, int v) {
  const uchar *r0 = g.ptr<uchar>(v - 1), *r1 = g.ptr<uchar>(v), *r2 = g.ptr<uchar>(v + 1);
  return r0[u] + r2[u] + r1[u - 1] + r1[u + 1] - 4 * r1[u];
}

}  // namespace

ResponseHistogram response_histogram(const cv::Mat& g, const EdgeOptions& o) {
  ResponseHistogram h;
  switch (o.detector) {
    case EdgeDetector::sobel:
      for_each_sample(g, o.mask, 1, [&](int u, int v) { add(h, std::hypot(sobel_x(g, u, v), sobel_y(g, u, v))); });
      break;
    case EdgeDetector::canny: {
      auto mag = [&](int v, int u) { return static_cast<float>(std::hypot(sobel_x(g, u, v), sobel_y(g, u, v))); };
      for_each_sample(g, o.mask, 2, [&](int u, int v) {
        const float gx = static_cast<float>(sobel_x(g, u, v)), gy = static_cast<float>(sobel_y(g, u, v));
        float du = 0, dv = 0;
        if ((gx != 0 || gy != 0) && ridge_offset(u, v, gx, gy, mag, &du, &dv)) add(h, std::hypot(gx, gy));
      });
      break;
    }
    case EdgeDetector::laplace:
      for_each_sample(g, o.mask, 2, [&](int u, int v) {
        const int lp = laplacian(g, u, v);
        for (const int lq : {laplacian(g, u + 1, v), laplacian(g, u, v + 1)})
          if ((lp > 0 && lq < 0) || (lp < 0 && lq > 0) || (lp == 0 && lq != 0)) add(h, std::abs(lp - lq));
      });
      break;
    case EdgeDetector::wlv: {
      // the local moments over a window of +-3 sigma, Gaussian weights, as the detector's blur
      h.bin = 0.125;
      const int r = std::max(1, static_cast<int>(std::ceil(3 * o.wlv_sigma)));
      std::vector<double> w(static_cast<size_t>(2 * r + 1));
      for (int k = -r; k <= r; ++k) w[static_cast<size_t>(k + r)] = std::exp(-0.5 * k * k / (o.wlv_sigma * o.wlv_sigma));
      for_each_sample(g, o.mask, r, [&](int u, int v) {
        double s = 0, s1 = 0, s2 = 0;
        for (int dv = -r; dv <= r; ++dv) {
          const uchar* row = g.ptr<uchar>(v + dv);
          for (int du = -r; du <= r; ++du) {
            const double wk = w[static_cast<size_t>(dv + r)] * w[static_cast<size_t>(du + r)], x = row[u + du];
            s += wk, s1 += wk * x, s2 += wk * x * x;
          }
        }
        const double m = s1 / s;
        add(h, std::sqrt(std::max(0.0, s2 / s - m * m)));
      });
      break;
    }
  }
  return h;
}

}  // namespace tileloc
