#include "tileloc/match/hough.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace tileloc {

HoughPoints quantize_points(const PlanEdges& e, bool weighted) {
  HoughPoints p;
  quantize_points(e, weighted, p);
  return p;
}

void quantize_points(const PlanEdges& e, bool weighted, HoughPoints& p) {
  const PlanGeometry& g = e.plan;
  const double lo_x = g.x_min - g.cell, hi_x = g.x_max + g.cell;
  const double lo_y = g.y_min - g.cell, hi_y = g.y_max + g.cell;
  const double maxabs = std::max({std::abs(lo_x), std::abs(hi_x), std::abs(lo_y), std::abs(hi_y), 1e-3});
  p.xy.clear();
  p.w.clear();
  p.xq_min = p.xq_max = p.yq_min = p.yq_max = 0;
  p.q = maxabs / 32000.0;
  p.unit_weights = !weighted;
  float wmax = 0;
  if (weighted)
    for (const EdgePoint& pt : e.points) wmax = std::max(wmax, pt.w);
  // Sized for every point, then cut to the ones kept (no per-point capacity checks).
  const size_t n = e.points.size();
  p.xy.resize(2 * n);
  p.w.resize(n);
  int16_t* xy = p.xy.data();
  uint16_t* wt = p.w.data();
  const double inv = 1.0 / p.q;
  size_t k = 0;
  int xmin = INT16_MAX, xmax = INT16_MIN, ymin = INT16_MAX, ymax = INT16_MIN;
  for (const EdgePoint& pt : e.points) {
    if (!(pt.x >= lo_x && pt.x <= hi_x && pt.y >= lo_y && pt.y <= hi_y)) continue;  // also drops NaN
    uint16_t w = 1;
    if (weighted) {
      if (!(pt.w > 0)) continue;
      w = static_cast<uint16_t>(std::clamp<long>(std::lround(pt.w / wmax * 255.0), 1, 255));
    }
    constexpr double magic = 6755399441055744.0;  // 1.5 * 2^52: round to nearest without a call
    const auto xq = static_cast<int16_t>((pt.x * inv + magic) - magic);
    const auto yq = static_cast<int16_t>((pt.y * inv + magic) - magic);
    xy[2 * k] = xq;
    xy[2 * k + 1] = yq;
    wt[k] = w;
    ++k;
    xmin = std::min<int>(xmin, xq), xmax = std::max<int>(xmax, xq);
    ymin = std::min<int>(ymin, yq), ymax = std::max<int>(ymax, yq);
  }
  p.xy.resize(2 * k);
  p.w.resize(k);
  if (k > 0) {
    p.xq_min = static_cast<int16_t>(xmin), p.xq_max = static_cast<int16_t>(xmax);
    p.yq_min = static_cast<int16_t>(ymin), p.yq_max = static_cast<int16_t>(ymax);
  }
}

HoughPoints subsample(const HoughPoints& p, int stride) {
  HoughPoints s;
  subsample(p, stride, s);
  return s;
}

void subsample(const HoughPoints& p, int stride, HoughPoints& s) {
  if (stride <= 1) {
    s = p;
    return;
  }
  s.xy.clear();
  s.w.clear();
  s.q = p.q;
  s.unit_weights = p.unit_weights;
  s.xq_min = p.xq_min, s.xq_max = p.xq_max, s.yq_min = p.yq_min, s.yq_max = p.yq_max;
  const size_t n = p.size(), st = static_cast<size_t>(stride);
  s.xy.reserve(2 * (n / st + 1));
  s.w.reserve(n / st + 1);
  for (size_t i = 0; i < n; i += st) {
    s.xy.push_back(p.xy[2 * i]);
    s.xy.push_back(p.xy[2 * i + 1]);
    s.w.push_back(p.w[i]);
  }
}

namespace {

struct FixedTrig {
  int shift = 0;
  std::vector<int16_t> cs, sn;
};

FixedTrig fixed_trig(const HoughPoints& pts, const HoughSpec& s) {
  if (!(s.rho_step > 0) || s.nphi < 1) throw std::invalid_argument("hough_window: bad spec");
  const double ratio = pts.q / s.rho_step;  // rho bins per quantization unit
  int shift = static_cast<int>(std::floor(std::log2(16384.0 / ratio)));
  shift = std::clamp(shift, 0, 30);
  const double scale = ratio * std::ldexp(1.0, shift);
  FixedTrig t;
  t.shift = shift;
  t.cs.resize(s.nphi);
  t.sn.resize(s.nphi);
  for (int k = 0; k < s.nphi; ++k) {
    const double phi = s.phi0 + s.dphi * k;
    t.cs[k] = static_cast<int16_t>(std::clamp<long>(std::lround(std::cos(phi) * scale), -16384, 16384));
    t.sn[k] = static_cast<int16_t>(std::clamp<long>(std::lround(std::sin(phi) * scale), -16384, 16384));
  }
  return t;
}

inline int32_t fixed_bin(int32_t x, int32_t y, int32_t c, int32_t s, int shift) { return (x * c + y * s) >> shift; }

}  // namespace

HoughWindow hough_window(const HoughPoints& pts, const HoughSpec& spec) {
  HoughWindow w;
  hough_window(pts, spec, w);
  return w;
}

void hough_window(const HoughPoints& pts, const HoughSpec& spec, HoughWindow& out) {
  const FixedTrig t = fixed_trig(pts, spec);
  out.spec = spec;
  // The rho range: the extreme bins are reached at corners of the points' bounding box
  // (the fixed-point dot product is exactly linear in the coordinates).
  long lo = 0, hi = 0;
  bool first = true;
  for (int k = 0; k < spec.nphi; ++k)
    for (int cx = 0; cx < 2; ++cx)
      for (int cy = 0; cy < 2; ++cy) {
        const long b = fixed_bin(cx ? pts.xq_max : pts.xq_min, cy ? pts.yq_max : pts.yq_min, t.cs[k], t.sn[k], t.shift);
        if (first) lo = hi = b, first = false;
        lo = std::min(lo, b);
        hi = std::max(hi, b);
      }
  out.rho_first = lo;
  out.nrho = static_cast<int>(hi - lo + 1);
  const size_t nrho = static_cast<size_t>(out.nrho);
  out.votes.assign(static_cast<size_t>(spec.nphi) * nrho, 0u);
  const size_t n = pts.size();
  if (n == 0) return;

  std::vector<uint32_t> sub(4 * nrho);        // four interleaved sub-histograms
  constexpr size_t kChunk = 1024;
  alignas(16) int32_t idx[kChunk];
  const int16_t* xy = pts.xy.data();
  const uint16_t* wt = pts.w.data();
  const int32_t off = static_cast<int32_t>(lo);
  for (int k = 0; k < spec.nphi; ++k) {
    std::fill(sub.begin(), sub.end(), 0u);
    const int16_t c = t.cs[k], s = t.sn[k];
    for (size_t base = 0; base < n; base += kChunk) {
      const size_t m = std::min(kChunk, n - base);
      size_t i = 0;
#if defined(__SSE2__)
      const __m128i cs = _mm_set1_epi32(static_cast<int32_t>((static_cast<uint32_t>(static_cast<uint16_t>(s)) << 16) |
                                                             static_cast<uint16_t>(c)));
      const __m128i vo = _mm_set1_epi32(off);
      const __m128i sh = _mm_cvtsi32_si128(t.shift);
      for (; i + 4 <= m; i += 4) {
        const __m128i p = _mm_loadu_si128(reinterpret_cast<const __m128i*>(xy + 2 * (base + i)));
        const __m128i v = _mm_sub_epi32(_mm_sra_epi32(_mm_madd_epi16(p, cs), sh), vo);
        _mm_store_si128(reinterpret_cast<__m128i*>(idx + i), v);
      }
#endif
      for (; i < m; ++i) idx[i] = fixed_bin(xy[2 * (base + i)], xy[2 * (base + i) + 1], c, s, t.shift) - off;
      size_t j = 0;
      uint32_t* h = sub.data();
      if (pts.unit_weights) {
        for (; j + 4 <= m; j += 4) {
          ++h[4 * static_cast<size_t>(idx[j])];
          ++h[4 * static_cast<size_t>(idx[j + 1]) + 1];
          ++h[4 * static_cast<size_t>(idx[j + 2]) + 2];
          ++h[4 * static_cast<size_t>(idx[j + 3]) + 3];
        }
        for (; j < m; ++j) ++h[4 * static_cast<size_t>(idx[j])];
      } else {
        const uint16_t* ww = wt + base;
        for (; j + 4 <= m; j += 4) {
          h[4 * static_cast<size_t>(idx[j])] += ww[j];
          h[4 * static_cast<size_t>(idx[j + 1]) + 1] += ww[j + 1];
          h[4 * static_cast<size_t>(idx[j + 2]) + 2] += ww[j + 2];
          h[4 * static_cast<size_t>(idx[j + 3]) + 3] += ww[j + 3];
        }
        for (; j < m; ++j) h[4 * static_cast<size_t>(idx[j])] += ww[j];
      }
    }
    uint32_t* row = out.votes.data() + static_cast<size_t>(k) * nrho;
    for (size_t b = 0; b < nrho; ++b) row[b] = sub[4 * b] + sub[4 * b + 1] + sub[4 * b + 2] + sub[4 * b + 3];
  }
}

HoughWindow hough_window_reference(const PlanEdges& e, const HoughSpec& spec, bool weighted) {
  HoughWindow w;
  w.spec = spec;
  const PlanGeometry& g = e.plan;
  long lo = 0, hi = 0;
  bool first = true;
  for (int k = 0; k < spec.nphi; ++k) {
    const double phi = spec.phi0 + spec.dphi * k;
    for (double x : {g.x_min - g.cell, g.x_max + g.cell})
      for (double y : {g.y_min - g.cell, g.y_max + g.cell}) {
        const long b = static_cast<long>(std::floor((x * std::cos(phi) + y * std::sin(phi)) / spec.rho_step));
        if (first) lo = hi = b, first = false;
        lo = std::min(lo, b);
        hi = std::max(hi, b);
      }
  }
  w.rho_first = lo;
  w.nrho = static_cast<int>(hi - lo + 1);
  w.votes.assign(static_cast<size_t>(spec.nphi) * w.nrho, 0u);
  float wmax = 0;
  for (const EdgePoint& p : e.points) wmax = std::max(wmax, p.w);
  for (int k = 0; k < spec.nphi; ++k) {
    const double phi = spec.phi0 + spec.dphi * k, c = std::cos(phi), s = std::sin(phi);
    for (const EdgePoint& p : e.points) {
      if (weighted && !(p.w > 0)) continue;
      const long b = static_cast<long>(std::floor((p.x * c + p.y * s) / spec.rho_step)) - lo;
      if (b < 0 || b >= w.nrho) continue;
      w.votes[static_cast<size_t>(k) * w.nrho + b] +=
          weighted ? static_cast<uint32_t>(std::clamp<long>(std::lround(p.w / wmax * 255.0), 1, 255)) : 1u;
    }
  }
  return w;
}

}  // namespace tileloc
