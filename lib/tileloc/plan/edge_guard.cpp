#include "tileloc/plan/edge_guard.hpp"

#include <cmath>
#include <cstdint>

#include <opencv2/imgproc.hpp>

namespace tileloc {

namespace {
#if defined(__GNUC__) && !defined(__clang__)
#define TILELOC_GUARD_VECTORIZE __attribute__((optimize("O3")))
#else
#define TILELOC_GUARD_VECTORIZE
#endif

// strong[u] = 255 when the 3x3 Sobel gx^2 + gy^2 > t2 (integer arithmetic, as the fused pass).
TILELOC_GUARD_VECTORIZE void strong_row(const uchar* __restrict r0, const uchar* __restrict r1,
                                        const uchar* __restrict r2, uchar* __restrict out, int w, int32_t t2) {
  for (int u = 1; u < w - 1; ++u) {
    const int32_t gx = (r0[u + 1] - r0[u - 1]) + 2 * (r1[u + 1] - r1[u - 1]) + (r2[u + 1] - r2[u - 1]);
    const int32_t gy = (r2[u - 1] + 2 * r2[u] + r2[u + 1]) - (r0[u - 1] + 2 * r0[u] + r0[u + 1]);
    out[u] = static_cast<uchar>(-static_cast<int>(gx * gx + gy * gy > t2) & 255);
  }
}
}  // namespace

bool strong_edge_bound(double high, const EdgeGuardOptions& o, int32_t* t2) {
  if (!o.enabled() || !(high > 0) || !std::isfinite(high)) return false;
  const double t = o.factor * high;
  // The largest 3x3 Sobel magnitude on 8-bit data is 4 * 255 * sqrt(2) (< 1443): above it nothing
  // is strong.
  if (t >= 1443.0) return false;
  *t2 = static_cast<int32_t>(std::floor(t * t));
  return true;
}

cv::Mat strong_edge_mask(const cv::Mat& g, double high, const EdgeGuardOptions& o) {
  int32_t t2 = 0;
  if (g.empty() || g.type() != CV_8UC1 || !strong_edge_bound(high, o, &t2)) return {};
  cv::Mat strong = cv::Mat::zeros(g.size(), CV_8UC1);
  for (int v = 1; v < g.rows - 1; ++v)
    strong_row(g.ptr<uchar>(v - 1), g.ptr<uchar>(v), g.ptr<uchar>(v + 1), strong.ptr<uchar>(v), g.cols, t2);
  if (o.radius > 0) {
    // A square (separable) structuring element: cheaper than a disc and just as good here.
    const int k = 2 * o.radius + 1;
    cv::dilate(strong, strong, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  }
  return strong;
}

cv::Mat combine_masks(const cv::Mat& mask, const cv::Mat& guard) {
  if (guard.empty()) return mask;
  if (mask.empty()) return guard;
  cv::Mat out;
  cv::bitwise_or(mask, guard, out);
  return out;
}

}  // namespace tileloc
