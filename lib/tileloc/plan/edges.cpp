#include "tileloc/plan/edges.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "tileloc/core/errors.hpp"
#include "tileloc/plan/auto_threshold.hpp"

namespace tileloc {

std::string to_string(EdgeDetector d) {
  switch (d) {
    case EdgeDetector::sobel: return "sobel";
    case EdgeDetector::canny: return "canny";
    case EdgeDetector::laplace: return "laplace";
    case EdgeDetector::wlv: return "wlv";
  }
  return "?";
}

EdgeDetector parse_edge_detector(const std::string& s) {
  if (s == "sobel") return EdgeDetector::sobel;
  if (s == "canny") return EdgeDetector::canny;
  if (s == "laplace") return EdgeDetector::laplace;
  if (s == "wlv") return EdgeDetector::wlv;
  throw UsageError("unknown edge detector '" + s + "' (expected sobel, canny, laplace or wlv)");
}

EdgeThresholds default_thresholds(EdgeDetector d) {
  switch (d) {
    case EdgeDetector::sobel: return {10, 60};
    case EdgeDetector::canny: return {10, 30};
    case EdgeDetector::laplace: return {24, 255};
    case EdgeDetector::wlv: return {6, 40};
  }
  return {0, 0};
}

namespace {

void check_inputs(const cv::Mat& gray, const EdgeOptions& o) {
  if (gray.empty() || gray.type() != CV_8UC1)
    throw InputError("edge detection needs an 8-bit single-channel image");
  if (!o.mask.empty() && (o.mask.type() != CV_8UC1 || o.mask.size() != gray.size()))
    throw InputError("mask: expected an 8-bit single-channel image of " + std::to_string(gray.cols) + "x" +
                     std::to_string(gray.rows) + " pixels, got " + std::to_string(o.mask.cols) + "x" +
                     std::to_string(o.mask.rows) + " with " + std::to_string(o.mask.channels()) + " channel(s)");
}

// 3x3 Sobel derivatives in integer arithmetic; borders 0.
void sobel3(const cv::Mat& gray, cv::Mat& gx, cv::Mat& gy) {
  const int w = gray.cols, h = gray.rows;
  gx.create(h, w, CV_16SC1);  // reuses the caller's buffers (detect_edges_into)
  gy.create(h, w, CV_16SC1);
  gx.setTo(0);
  gy.setTo(0);
  for (int v = 1; v < h - 1; ++v) {
    const uchar* r0 = gray.ptr<uchar>(v - 1);
    const uchar* r1 = gray.ptr<uchar>(v);
    const uchar* r2 = gray.ptr<uchar>(v + 1);
    short* dx = gx.ptr<short>(v);
    short* dy = gy.ptr<short>(v);
    for (int u = 1; u < w - 1; ++u) {
      dx[u] = static_cast<short>((r0[u + 1] - r0[u - 1]) + 2 * (r1[u + 1] - r1[u - 1]) + (r2[u + 1] - r2[u - 1]));
      dy[u] = static_cast<short>((r2[u - 1] + 2 * r2[u] + r2[u + 1]) - (r0[u - 1] + 2 * r0[u] + r0[u + 1]));
    }
  }
}

// Sobel magnitude histogram over every fourth pixel of every second row (outside the mask).
// Per row: the squared magnitudes of the samples, four samples at a time, then their square
// roots four at a time (IEEE sqrt is correctly rounded in both the scalar and the vector form,
// so the bins are those of the plain loop), then the counts into four interleaved
// sub-histograms (most samples fall into the few bins around the noise level; increments of one
// counter in a row would wait on each other). test_edges.cpp checks the thresholds against the
// plain per-sample loop.
std::vector<long> sampled_histogram(const cv::Mat& g, const cv::Mat& mask) {
  constexpr size_t kBins = 1450;  // max magnitude sqrt(2) * 1020 < 1443
  std::vector<uint32_t> sub(4 * kBins, 0);
  std::vector<int32_t> q(static_cast<size_t>(g.cols) / 4 + 8, 0);
  std::vector<int32_t> bin(q.size(), 0);
  for (int v = 1; v < g.rows - 1; v += 2) {
    const uchar* r0 = g.ptr<uchar>(v - 1);
    const uchar* r1 = g.ptr<uchar>(v);
    const uchar* r2 = g.ptr<uchar>(v + 1);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(v);
    // squared magnitudes of the samples u = 1, 5, 9, ... (all of them; the mask is applied below)
    int n = 0, u = 1;
#if CV_SIMD128
    // four samples at a time: the 32-bit lane j holds the bytes u-1, u, u+1 (and u+2) of sample j
    for (; u + 14 < g.cols; u += 16, n += 4) {
      using namespace cv;
      const v_int32x4 lo8 = v_setall_s32(0xff);
      const v_int32x4 x0 = v_reinterpret_as_s32(v_load(r0 + u - 1));
      const v_int32x4 x1 = v_reinterpret_as_s32(v_load(r1 + u - 1));
      const v_int32x4 x2 = v_reinterpret_as_s32(v_load(r2 + u - 1));
      const v_int32x4 a0 = x0 & lo8, b0 = v_shr<8>(x0) & lo8, c0 = v_shr<16>(x0) & lo8;
      const v_int32x4 a1 = x1 & lo8, c1 = v_shr<16>(x1) & lo8;
      const v_int32x4 a2 = x2 & lo8, b2 = v_shr<8>(x2) & lo8, c2 = v_shr<16>(x2) & lo8;
      const v_int32x4 gx = (c0 - a0) + v_shl<1>(c1 - a1) + (c2 - a2);
      const v_int32x4 gy = (a2 + v_shl<1>(b2) + c2) - (a0 + v_shl<1>(b0) + c0);
      // (gx, gy) as two int16 in each lane: one multiply-add gives gx^2 + gy^2
      const v_int16x8 z = v_reinterpret_as_s16((gx & v_setall_s32(0xffff)) | v_shl<16>(gy));
      v_store(&q[static_cast<size_t>(n)], v_dotprod(z, z));
    }
#endif
    for (; u < g.cols - 1; u += 4) {
      const int gx = (r0[u + 1] - r0[u - 1]) + 2 * (r1[u + 1] - r1[u - 1]) + (r2[u + 1] - r2[u - 1]);
      const int gy = (r2[u - 1] + 2 * r2[u] + r2[u + 1]) - (r0[u - 1] + 2 * r0[u] + r0[u + 1]);
      q[static_cast<size_t>(n++)] = gx * gx + gy * gy;
    }
    int i = 0;
#if CV_SIMD128
    for (; i + 4 <= n; i += 4)
      cv::v_store(&bin[static_cast<size_t>(i)], cv::v_trunc(cv::v_sqrt(cv::v_cvt_f32(cv::v_load(&q[static_cast<size_t>(i)])))));
#endif
    for (; i < n; ++i) bin[static_cast<size_t>(i)] = static_cast<int32_t>(std::sqrt(static_cast<float>(q[static_cast<size_t>(i)])));
    if (m) {
      for (i = 0; i < n; ++i)
        if (!m[1 + 4 * i]) ++sub[static_cast<size_t>(i & 3) * kBins + static_cast<size_t>(bin[static_cast<size_t>(i)])];
    } else {
      for (i = 0; i < n; ++i) ++sub[static_cast<size_t>(i & 3) * kBins + static_cast<size_t>(bin[static_cast<size_t>(i)])];
    }
  }
  std::vector<long> hist(kBins, 0);
  for (size_t i = 0; i < kBins; ++i) hist[i] = long(sub[i]) + sub[kBins + i] + sub[2 * kBins + i] + sub[3 * kBins + i];
  return hist;
}

}  // namespace

EdgeThresholds auto_thresholds(const std::vector<long>& hist, const EdgeOptions& o) {
  long total = 0;
  for (long n : hist) total += n;
  EdgeThresholds t = default_thresholds(o.detector);
  if (total == 0) return t;
  // median with linear interpolation inside the bin
  long acc = 0;
  double median = 0;
  for (size_t m = 0; m < hist.size(); ++m) {
    if (acc + hist[m] >= (total + 1) / 2) {
      const double frac = hist[m] ? double((total + 1) / 2 - acc) / double(hist[m]) : 0.5;
      median = double(m) + frac;
      break;
    }
    acc += hist[m];
  }
  median = std::max(median, 1.0);
  const EdgeThresholds f = auto_factors(o.detector);
  t.low = (std::isnan(o.auto_low_factor) ? f.low : o.auto_low_factor) * median;
  t.high = std::max((std::isnan(o.auto_high_factor) ? f.high : o.auto_high_factor) * median, t.low + 1);
  const ResponseHistogram h{1.0, hist};
  if (strong_edged_floor(h, o.strong_edge_ratio)) {
    t.high = std::numeric_limits<double>::infinity();
    t.low = std::max(t.low, h.quantile(strong_edge_low_quantile(o.detector)));
    t.strong = true;
  }
  return t;
}

cv::Mat smooth_for_edges(const cv::Mat& gray, const EdgeOptions& o) {
  cv::Mat out;
  return smooth_for_edges(gray, o, out);
}

const cv::Mat& smooth_for_edges(const cv::Mat& gray, const EdgeOptions& o, cv::Mat& buf) {
  check_inputs(gray, o);
  if (!(o.smooth > 0)) return gray;
  if (buf.data == gray.data) buf.release();  // never blur in place over the caller's image
  cv::GaussianBlur(gray, buf, cv::Size(0, 0), o.smooth, o.smooth, cv::BORDER_REFLECT_101);
  return buf;
}

EdgeThresholds resolve_thresholds_smoothed(const cv::Mat& g, const EdgeOptions& o) {
  EdgeThresholds t = default_thresholds(o.detector);
  if (o.auto_threshold) {
    if (o.detector == EdgeDetector::sobel) {
      t = auto_thresholds(sampled_histogram(g, o.mask), o);
    } else {
      const ResponseHistogram h = response_histogram(g, o);
      t = thresholds_from_histogram(h, o);
      // Canny: no higher seed threshold than 1% of the frame's ridge samples reach, so that a
      // frame always has seeds
      if (o.detector == EdgeDetector::canny) t.high = std::max(t.low, std::min(t.high, h.quantile(kCannySeedQuantile)));
      if (strong_edged_floor(ResponseHistogram{1.0, sampled_histogram(g, o.mask)}, o.strong_edge_ratio)) {
        t.low = std::max(t.low, h.quantile(strong_edge_low_quantile(o.detector)));
        // Canny's upper threshold seeds edges rather than dropping them: it keeps its ratio
        const double ratio = auto_factors(o.detector).high / auto_factors(o.detector).low;
        t.high = o.detector == EdgeDetector::canny
                     ? std::max(t.low, std::min(t.low * ratio, h.quantile(kCannySeedQuantile)))
                     : std::numeric_limits<double>::infinity();
        t.strong = true;
      }
    }
  }
  if (!std::isnan(o.low)) t.low = o.low;
  if (!std::isnan(o.high)) t.high = o.high;
  return t;
}

EdgeThresholds resolve_thresholds(const cv::Mat& gray, const EdgeOptions& o) {
  return resolve_thresholds_smoothed(smooth_for_edges(gray, o), o);
}

namespace {

// EdgeOptions::thin on a detected map: clears the pixels that are not a maximum of the Sobel
// magnitude across the edge and fills e.offset. The magnitudes compared are the full ones (a
// neighbour outside the [low, high] band still counts), so a ridge whose top is above the upper
// threshold keeps no shoulder pixel. Only the passing pixels and their two neighbours are looked
// at: no full-image magnitude or offset buffer (fresh ones per frame cost more in page faults
// than the whole pass).
void thin_edges(EdgeMap& e) {
  const int w = e.strength.cols, h = e.strength.rows;
  e.offset.clear();
  auto mag = [&](int v, int u) {
    const float a = e.gx.ptr<short>(v)[u], b = e.gy.ptr<short>(v)[u];
    return std::sqrt(a * a + b * b);
  };
  for (int v = 1; v < h - 1; ++v) {
    float* s = e.strength.ptr<float>(v);
    const short* a = e.gx.ptr<short>(v);
    const short* b = e.gy.ptr<short>(v);
    for (int u = 1; u < w - 1; ++u) {
      if (!(s[u] > 0)) continue;
      float du = 0, dv = 0;
      if (ridge_offset(u, v, a[u], b[u], mag, &du, &dv))
        e.offset.emplace_back(du, dv);
      else
        s[u] = 0;
    }
  }
}

}  // namespace

EdgeMap detect_edges(const cv::Mat& gray, const EdgeOptions& o) {
  EdgeMap e;
  detect_edges_into(gray, o, e);
  return e;
}

void detect_edges_into(const cv::Mat& gray_in, const EdgeOptions& o, EdgeMap& e) {
  const cv::Mat gray = smooth_for_edges(gray_in, o);
  e.thin = false;
  e.offset.clear();
  const int w = gray.cols, h = gray.rows;
  sobel3(gray, e.gx, e.gy);
  const EdgeThresholds t = resolve_thresholds_smoothed(gray, o);
  e.thresholds = t;
  e.strength.create(h, w, CV_32FC1);
  e.strength.setTo(0);
  const double lo2 = t.low * t.low, hi2 = t.high * t.high;

  switch (o.detector) {
    case EdgeDetector::sobel: {
      for (int v = 1; v < h - 1; ++v) {
        const short* a = e.gx.ptr<short>(v);
        const short* b = e.gy.ptr<short>(v);
        float* s = e.strength.ptr<float>(v);
        for (int u = 1; u < w - 1; ++u) {
          const int m2 = a[u] * a[u] + b[u] * b[u];
          if (m2 >= lo2 && m2 <= hi2) s[u] = std::sqrt(static_cast<float>(m2));
        }
      }
      if (o.guard.enabled()) {
        const cv::Mat guard = strong_edge_mask(gray, t.high, o.guard);
        if (!guard.empty()) e.strength.setTo(0, guard);
      }
      break;
    }
    case EdgeDetector::canny: {
      cv::Mat edges;
      cv::Canny(e.gx, e.gy, edges, t.low, t.high, true);
      for (int v = 1; v < h - 1; ++v) {
        const short* a = e.gx.ptr<short>(v);
        const short* b = e.gy.ptr<short>(v);
        const uchar* c = edges.ptr<uchar>(v);
        float* s = e.strength.ptr<float>(v);
        for (int u = 1; u < w - 1; ++u)
          if (c[u]) s[u] = std::max(1.0f, std::sqrt(static_cast<float>(a[u] * a[u] + b[u] * b[u])));
      }
      break;
    }
    case EdgeDetector::laplace: {
      cv::Mat lap(h, w, CV_32SC1, cv::Scalar(0));
      for (int v = 1; v < h - 1; ++v) {
        const uchar* r0 = gray.ptr<uchar>(v - 1);
        const uchar* r1 = gray.ptr<uchar>(v);
        const uchar* r2 = gray.ptr<uchar>(v + 1);
        int* d = lap.ptr<int>(v);
        for (int u = 1; u < w - 1; ++u) d[u] = r0[u] + r2[u] + r1[u - 1] + r1[u + 1] - 4 * r1[u];
      }
      auto mark = [&](int v, int u, int lp, int lq, int vq, int uq) {
        if ((lp > 0 && lq < 0) || (lp < 0 && lq > 0) || (lp == 0 && lq != 0)) {
          const double jump = std::abs(lp - lq);
          if (jump < t.low || jump > t.high) return;
          // mark the pixel nearer to the zero (ties: the first one)
          const bool at_p = std::abs(lp) <= std::abs(lq);
          const int mv = at_p ? v : vq, mu = at_p ? u : uq;
          if (mv < 1 || mu < 1 || mv >= h - 1 || mu >= w - 1) return;
          float& s = e.strength.at<float>(mv, mu);
          s = std::max(s, static_cast<float>(jump));
        }
      };
      for (int v = 1; v < h - 1; ++v) {
        const int* d = lap.ptr<int>(v);
        const int* dn = lap.ptr<int>(v + 1);
        for (int u = 1; u < w - 1; ++u) {
          if (u + 1 < w - 1) mark(v, u, d[u], d[u + 1], v, u + 1);
          if (v + 1 < h - 1) mark(v, u, d[u], dn[u], v + 1, u);
        }
      }
      break;
    }
    case EdgeDetector::wlv: {
      cv::Mat f, mean, mean2;
      gray.convertTo(f, CV_32F);
      cv::GaussianBlur(f, mean, cv::Size(0, 0), o.wlv_sigma, o.wlv_sigma, cv::BORDER_REFLECT_101);
      cv::GaussianBlur(f.mul(f), mean2, cv::Size(0, 0), o.wlv_sigma, o.wlv_sigma, cv::BORDER_REFLECT_101);
      for (int v = 1; v < h - 1; ++v) {
        const float* m = mean.ptr<float>(v);
        const float* m2 = mean2.ptr<float>(v);
        float* s = e.strength.ptr<float>(v);
        for (int u = 1; u < w - 1; ++u) {
          const float sd = std::sqrt(std::max(0.0f, m2[u] - m[u] * m[u]));
          if (sd >= t.low && sd <= t.high) s[u] = sd;
        }
      }
      break;
    }
  }
  if (!o.mask.empty()) e.strength.setTo(0, o.mask);
  if (o.thin) {
    if (o.detector != EdgeDetector::sobel) throw UsageError("thin edges: the sobel detector only");
    thin_edges(e);
    e.thin = true;
  }
  e.count = cv::countNonZero(e.strength);
}

DirectionFilter::DirectionFilter(double heading, double tolerance)
    : enabled_(tolerance > 0), c_(std::cos(heading)), s_(std::sin(heading)),
      tan_tol_(std::tan(std::min(tolerance, 0.25 * 3.14159265358979323846))) {}

}  // namespace tileloc
