#include "tileloc/plan/plan.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "tileloc/core/errors.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/core/stopwatch.hpp"

namespace tileloc {
namespace {

// Thin edges: the floor point of an edge at pixel (u, v) displaced by (du, dv), bilinear in the
// image-to-floor table; the pixel's own point where a corner of the interpolation sees no floor.
cv::Vec2f floor_at_subpixel(const cv::Mat& F, int u, int v, float du, float dv) {
  const cv::Vec2f own = F.at<cv::Vec2f>(v, u);
  const float uf = static_cast<float>(u) + du, vf = static_cast<float>(v) + dv;
  const int u0 = std::clamp(static_cast<int>(std::floor(uf)), 0, F.cols - 2);
  const int v0 = std::clamp(static_cast<int>(std::floor(vf)), 0, F.rows - 2);
  const float fu = uf - static_cast<float>(u0), fv = vf - static_cast<float>(v0);
  const cv::Vec2f* r0 = F.ptr<cv::Vec2f>(v0);
  const cv::Vec2f* r1 = F.ptr<cv::Vec2f>(v0 + 1);
  const cv::Vec2f f = r0[u0] * ((1 - fu) * (1 - fv)) + r0[u0 + 1] * (fu * (1 - fv)) + r1[u0] * ((1 - fu) * fv) +
                      r1[u0 + 1] * (fu * fv);
  return std::isnan(f[0]) || std::isnan(f[1]) || std::isnan(own[0]) ? own : f;
}

// The image-to-floor Jacobian per block of kJacobianBlock x kJacobianBlock pixels, for the
// points' floor gradients (PlanOptions::gradients): only the sign of a gradient's component along
// a grid normal is used, and the Jacobian turns by a fraction of a degree across a block, while
// the per-pixel central differences cost four table reads per point (0.2 ms per frame).
// Built once per table (PlanTable).
constexpr int kJacobianBlock = 8;
struct JacobianBlocks {
  int w = 0, h = 0, bw = 0, bh = 0;
  std::vector<cv::Vec4f> J;  // per block (xu, xv, yu, yv); NaN when no pixel of it has the four neighbours
  const cv::Vec4f& at(int u, int v) const {
    return J[static_cast<size_t>(v / kJacobianBlock) * bw + static_cast<size_t>(u / kJacobianBlock)];
  }
};

void build_jacobian_blocks(const cv::Mat& F, JacobianBlocks& jb) {
  jb.w = F.cols;
  jb.h = F.rows;
  jb.bw = (F.cols + kJacobianBlock - 1) / kJacobianBlock;
  jb.bh = (F.rows + kJacobianBlock - 1) / kJacobianBlock;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  jb.J.assign(static_cast<size_t>(jb.bw) * jb.bh, cv::Vec4f(nan, nan, nan, nan));
  auto valid = [&F](int u, int v) {
    return u >= 0 && v >= 0 && u < F.cols && v < F.rows && !std::isnan(F.at<cv::Vec2f>(v, u)[0]);
  };
  for (int by = 0; by < jb.bh; ++by)
    for (int bx = 0; bx < jb.bw; ++bx) {
      // the pixel nearest the block's centre whose four neighbours see the floor
      const int u0 = bx * kJacobianBlock, v0 = by * kJacobianBlock, c = kJacobianBlock / 2;
      int best = -1, bu = 0, bv = 0;
      for (int v = v0; v < std::min(v0 + kJacobianBlock, F.rows); ++v)
        for (int u = u0; u < std::min(u0 + kJacobianBlock, F.cols); ++u) {
          if (!valid(u - 1, v) || !valid(u + 1, v) || !valid(u, v - 1) || !valid(u, v + 1)) continue;
          const int d = std::abs(u - u0 - c) + std::abs(v - v0 - c);
          if (best < 0 || d < best) best = d, bu = u, bv = v;
        }
      if (best < 0) continue;
      const cv::Vec2f r = F.at<cv::Vec2f>(bv, bu + 1), l = F.at<cv::Vec2f>(bv, bu - 1);
      const cv::Vec2f dn = F.at<cv::Vec2f>(bv + 1, bu), up = F.at<cv::Vec2f>(bv - 1, bu);
      jb.J[static_cast<size_t>(by) * jb.bw + static_cast<size_t>(bx)] =
          cv::Vec4f(0.5f * (r[0] - l[0]), 0.5f * (dn[0] - up[0]), 0.5f * (r[1] - l[1]), 0.5f * (dn[1] - up[1]));
    }
}

// Maps accepted edge pixels to floor points: the part shared by the fused and the generic path.
class PointSink {
 public:
  // blocks: the table's Jacobian blocks when opt.gradients, else null.
  PointSink(const CalibTable& calib, const JacobianBlocks* blocks, const PlanOptions& opt, EdgeThresholds thr,
            PlanEdges& out, PlanStats& st)
      : F_(calib.image_to_floor), opt_(opt), out_(out), st_(st),
        filter_(opt.edges.direction_tolerance > 0 && opt.edges.heading
                    ? DirectionFilter(*opt.edges.heading, opt.edges.direction_tolerance)
                    : DirectionFilter()),
        need_jacobian_(filter_.enabled() || opt.weight_area),
        blocks_(blocks),
        inv_cell2_(1.0 / (calib.plan.cell * calib.plan.cell)),
        inv_high_(thr.high > 0 ? 1.0 / thr.high : 0.0) {}

  // (u, v): pixel; gu, gv: image gradient; strength: detector strength.
  void add(int u, int v, int gu, int gv, double strength) { add(u, v, F_.ptr<cv::Vec2f>(v)[u], gu, gv, strength); }
  // f: image_to_floor at (u, v).
  void add(int u, int v, const cv::Vec2f f, int gu, int gv, double strength) {
    ++st_.image_edges;
    if (std::isnan(f[0])) {
      ++st_.off_floor;
      return;
    }
    add_floor(u, v, f, gu, gv, strength);
  }
  // A pixel known to have a floor point f (the caller counted it in image_edges).
  void add_floor(int u, int v, const cv::Vec2f f, int gu, int gv, double strength) {
    double w = 1.0;
    if (need_jacobian_) {
      double xu, yu, xv, yv;
      if (!diff(u, v, 1, 0, f, xu, yu) || !diff(u, v, 0, 1, f, xv, yv)) {
        ++st_.off_floor;  // an isolated floor pixel: no local geometry
        return;
      }
      if (!filter_.keep_image_gradient(gu, gv, xu, xv, yu, yv)) {
        ++st_.direction_rejected;
        return;
      }
      if (opt_.weight_area) w *= std::abs(xu * yv - xv * yu) * inv_cell2_;
    }
    if (opt_.weight_strength) w *= std::min(1.0, strength * inv_high_);
    out_.points.push_back({f[0], f[1], static_cast<float>(w)});
    if (blocks_) add_gradient(u, v, gu, gv);
  }
  // The floor gradient of the point just appended, at pixel (u, v) with image gradient (gu, gv):
  // J^-T (gu, gv), the adjugate's product times the sign of det J; (0, 0) where the block has no
  // Jacobian (the polarity then leaves the point out).
  void add_gradient(int u, int v, int gu, int gv) {
    const cv::Vec4f& J = blocks_->at(u, v);
    const float xu = J[0], xv = J[1], yu = J[2], yv = J[3];
    const float sg = xu * yv - xv * yu < 0 ? -1.0f : 1.0f;
    const float fu = static_cast<float>(gu), fv = static_cast<float>(gv);
    if (std::isnan(xu))
      out_.gradient.emplace_back(0.0f, 0.0f);
    else
      out_.gradient.emplace_back(sg * (yv * fu - yu * fv), sg * (-xv * fu + xu * fv));
  }
  // Whether add_floor() does no more than append (f, weight 1) and, with gradients(), the
  // gradient.
  bool plain() const { return !need_jacobian_ && !opt_.weight_strength; }
  bool gradients() const { return blocks_ != nullptr; }

 private:
  // Central (or one-sided at a gap) difference of image_to_floor along (du, dv).
  bool diff(int u, int v, int du, int dv, cv::Vec2f f, double& dx, double& dy) const {
    const int u1 = u + du, v1 = v + dv, u0 = u - du, v0 = v - dv;
    const bool has1 = u1 < F_.cols && v1 < F_.rows && !std::isnan(F_.at<cv::Vec2f>(v1, u1)[0]);
    const bool has0 = u0 >= 0 && v0 >= 0 && !std::isnan(F_.at<cv::Vec2f>(v0, u0)[0]);
    if (has1 && has0) {
      const cv::Vec2f a = F_.at<cv::Vec2f>(v1, u1), b = F_.at<cv::Vec2f>(v0, u0);
      dx = 0.5 * (double(a[0]) - b[0]);
      dy = 0.5 * (double(a[1]) - b[1]);
    } else if (has1) {
      const cv::Vec2f a = F_.at<cv::Vec2f>(v1, u1);
      dx = double(a[0]) - f[0];
      dy = double(a[1]) - f[1];
    } else if (has0) {
      const cv::Vec2f b = F_.at<cv::Vec2f>(v0, u0);
      dx = double(f[0]) - b[0];
      dy = double(f[1]) - b[1];
    } else {
      return false;
    }
    return true;
  }

  const cv::Mat& F_;
  const PlanOptions& opt_;
  PlanEdges& out_;
  PlanStats& st_;
  DirectionFilter filter_;
  bool need_jacobian_;
  const JacobianBlocks* blocks_;
  double inv_cell2_, inv_high_;
};

// ---- the fused sobel pass ---------------------------------------------------------------------
// Pass 1 tests pixels in SIMD blocks of 16 along a row (block k: u = 1 + 16k .. 16 + 16k; the
// one-pixel border is never an edge) from the rows' horizontal Sobel parts, squared magnitudes
// against squared thresholds, and stores the accepted and the strong (guard) pixels as bit rows.
// Pass 2 removes the guarded pixels (the strong bit rows, dilated), counts, and visits only the
// accepted floor pixels by counting trailing zeros. plan_edges_from_map(detect_edges()) is the
// plain reference; test_plan.cpp checks that both give the same points.

constexpr int kBlock = 16;

// Which pixels of a calibration table have a floor point, as bit rows (built once per table):
// bit j of word i of row v is pixel u = 1 + 64 i + j (the one-pixel border is never an edge).
constexpr int kWord = 64;
inline int words_of(int w) { return w > 2 ? (w - 2 + kWord - 1) / kWord : 0; }

struct FloorBits {
  int w = 0, h = 0, nw = 0;
  std::vector<uint64_t> bits;   // h * nw
  std::vector<int> lo, hi;      // per row: first pixel with a floor point and one past the last (lo >= hi: none)
};

void build_floor_bits(const cv::Mat& F, FloorBits& fb) {
  fb.w = F.cols;
  fb.h = F.rows;
  fb.nw = words_of(F.cols);
  fb.bits.assign(static_cast<size_t>(fb.h) * fb.nw, 0);
  fb.lo.assign(static_cast<size_t>(fb.h), 0);
  fb.hi.assign(static_cast<size_t>(fb.h), 0);
  for (int v = 0; v < fb.h; ++v) {
    const cv::Vec2f* f = F.ptr<cv::Vec2f>(v);
    uint64_t* b = &fb.bits[static_cast<size_t>(v) * fb.nw];
    int lo = fb.w, hi = 0;
    for (int u = 1; u < fb.w - 1; ++u)
      if (!std::isnan(f[u][0])) {
        b[(u - 1) / kWord] |= uint64_t{1} << ((u - 1) % kWord);
        lo = std::min(lo, u);
        hi = u + 1;
      }
    fb.lo[static_cast<size_t>(v)] = lo;
    fb.hi[static_cast<size_t>(v)] = hi;
  }
}

// The 3x3 Sobel gradient of g at (u, v), 1 <= u < cols - 1, 1 <= v < rows - 1 (detect_edges'
// sobel3 at one pixel): pass 2 needs it only at the accepted pixels and, for thin edges, at their
// neighbours across the edge.
struct Gradient {
  int gx, gy;
};
inline Gradient sobel_at(const cv::Mat& g, int u, int v) {
  const uchar* p0 = g.ptr<uchar>(v - 1);
  const uchar* p1 = g.ptr<uchar>(v);
  const uchar* p2 = g.ptr<uchar>(v + 1);
  return {(p0[u + 1] - p0[u - 1]) + 2 * (p1[u + 1] - p1[u - 1]) + (p2[u + 1] - p2[u - 1]),
          (p2[u - 1] + 2 * p2[u] + p2[u + 1]) - (p0[u - 1] + 2 * p0[u] + p0[u + 1])};
}

// Horizontal Sobel parts of one image row: d[u] = r[u+1] - r[u-1], s[u] = r[u-1] + 2 r[u] + r[u+1]
// for u in [1, w-1); the 3x3 gradient is then gx = d(v-1) + 2 d(v) + d(v+1), gy = s(v+1) - s(v-1).
void sobel_parts_row(const uchar* r, int w, int16_t* d, int16_t* s) {
  int u = 1;
#if CV_SIMD128
  for (; u + 8 <= w - 1; u += 8) {
    const cv::v_int16x8 a = cv::v_reinterpret_as_s16(cv::v_load_expand(r + u - 1));
    const cv::v_int16x8 b = cv::v_reinterpret_as_s16(cv::v_load_expand(r + u));
    const cv::v_int16x8 c = cv::v_reinterpret_as_s16(cv::v_load_expand(r + u + 1));
    cv::v_store(d + u, c - a);
    cv::v_store(s + u, a + c + (b + b));
  }
#endif
  for (; u < w - 1; ++u) {
    d[u] = static_cast<int16_t>(r[u + 1] - r[u - 1]);
    s[u] = static_cast<int16_t>(r[u - 1] + 2 * r[u] + r[u + 1]);
  }
}

// Acceptance mask of the 16 pixels u0 .. u0+15 of a row from the parts of rows v-1, v, v+1:
// bit i set when lo2 <= gx^2 + gy^2 <= hi2; with Strong, *strong gets the bits of
// gx^2 + gy^2 > t2 (the strong-edge guard). The part buffers are padded: lanes past the row's
// end are computed on padding and must be cleared by the caller.
#if CV_SIMD128
struct BlockBounds {
  cv::v_int32x4 lo, hi, t;  // lo2 - 1, hi2 + 1 and t2 in every lane
  BlockBounds(int32_t lo2, int32_t hi2, int32_t t2)
      : lo(cv::v_setall_s32(lo2 - 1)), hi(cv::v_setall_s32(hi2 + 1)), t(cv::v_setall_s32(t2)) {}
};
template <bool Strong>
inline uint32_t sobel_block_mask(const int16_t* d0, const int16_t* d1, const int16_t* d2, const int16_t* s0,
                                 const int16_t* s2, int u0, const BlockBounds& bb, uint32_t* strong) {
  using namespace cv;
  const v_int16x8 da = v_load(d1 + u0), db = v_load(d1 + u0 + 8);
  const v_int16x8 gxa = v_load(d0 + u0) + v_load(d2 + u0) + (da + da);
  const v_int16x8 gxb = v_load(d0 + u0 + 8) + v_load(d2 + u0 + 8) + (db + db);
  const v_int16x8 gya = v_load(s2 + u0) - v_load(s0 + u0);
  const v_int16x8 gyb = v_load(s2 + u0 + 8) - v_load(s0 + u0 + 8);
  v_int16x8 z0, z1, z2, z3;
  v_zip(gxa, gya, z0, z1);
  v_zip(gxb, gyb, z2, z3);
  const v_int32x4 q0 = v_dotprod(z0, z0), q1 = v_dotprod(z1, z1);  // gx^2 + gy^2, pixels 0-3, 4-7
  const v_int32x4 q2 = v_dotprod(z2, z2), q3 = v_dotprod(z3, z3);  // 8-11, 12-15
  const v_int32x4 k0 = (q0 > bb.lo) & (bb.hi > q0), k1 = (q1 > bb.lo) & (bb.hi > q1);
  const v_int32x4 k2 = (q2 > bb.lo) & (bb.hi > q2), k3 = (q3 > bb.lo) & (bb.hi > q3);
  const v_int8x16 k = v_pack(v_pack(k0, k1), v_pack(k2, k3));  // saturating: -1 stays -1
  if constexpr (Strong) {
    const v_int8x16 t = v_pack(v_pack(q0 > bb.t, q1 > bb.t), v_pack(q2 > bb.t, q3 > bb.t));
    *strong = static_cast<uint32_t>(v_signmask(t)) & 0xffffu;
  }
  return static_cast<uint32_t>(v_signmask(k)) & 0xffffu;
}
#else
struct BlockBounds {
  int32_t lo2, hi2, t2;
  BlockBounds(int32_t lo, int32_t hi, int32_t t) : lo2(lo), hi2(hi), t2(t) {}
};
template <bool Strong>
inline uint32_t sobel_block_mask(const int16_t* d0, const int16_t* d1, const int16_t* d2, const int16_t* s0,
                                 const int16_t* s2, int u0, const BlockBounds& bb, uint32_t* strong) {
  uint32_t m = 0, t = 0;
  for (int i = 0; i < kBlock; ++i) {
    const int u = u0 + i;
    const int32_t gx = d0[u] + 2 * d1[u] + d2[u], gy = s2[u] - s0[u];
    const int32_t q2 = gx * gx + gy * gy;
    m |= static_cast<uint32_t>(q2 >= bb.lo2 && q2 <= bb.hi2) << i;
    t |= static_cast<uint32_t>(q2 > bb.t2) << i;
  }
  if constexpr (Strong) *strong = t;
  return m;
}
#endif

// Number of set bits of a 64-bit word (portable SWAR).
inline int bits64(uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
}

// Dilates a bit row (nw words, bit j of word i = pixel 1 + 64 i + j) by r pixels to each side.
void dilate_bit_row(uint64_t* x, int nw, int r, uint64_t* tmp) {
  for (int s = 0; s < r; ++s) {
    for (int i = 0; i < nw; ++i) {
      const uint64_t up = (x[i] << 1) | (i > 0 ? x[i - 1] >> 63 : 0);
      const uint64_t down = (x[i] >> 1) | (i + 1 < nw ? x[i + 1] << 63 : 0);
      tmp[i] = x[i] | up | down;
    }
    std::copy(tmp, tmp + nw, x);
  }
}

// Bits of the 16 mask bytes at m that are zero (pixels not masked out); n <= 16 valid bytes.
inline uint32_t clear_mask_bits(const uchar* m, int n) {
#if CV_SIMD128
  if (n == kBlock)
    return static_cast<uint32_t>(cv::v_signmask(cv::v_reinterpret_as_s8(cv::v_load(m) == cv::v_setzero_u8()))) & 0xffffu;
#endif
  uint32_t b = 0;
  for (int i = 0; i < n; ++i) b |= static_cast<uint32_t>(m[i] == 0) << i;
  return b;
}

void check_sizes(const cv::Mat& gray, const CalibTable& calib, const PlanOptions& opt) {
  if (gray.empty() || gray.type() != CV_8UC1) throw InputError("image: expected an 8-bit single-channel image");
  if (calib.image_to_floor.type() != CV_32FC2 || calib.image_to_floor.rows != calib.image_height ||
      calib.image_to_floor.cols != calib.image_width)
    throw InputError("calibration: image_to_floor table missing or of the wrong size");
  calib.check_image_size(gray.cols, gray.rows, "image");
  const cv::Mat& m = opt.edges.mask;
  if (!m.empty() && (m.type() != CV_8UC1 || m.size() != gray.size()))
    throw InputError("mask: expected an 8-bit single-channel image of " + std::to_string(gray.cols) + "x" +
                     std::to_string(gray.rows) + " pixels, got " + std::to_string(m.cols) + "x" +
                     std::to_string(m.rows));
}

// The table's image_to_floor as plan_edges needs it (check_sizes' test of the table).
bool table_usable(const CalibTable& calib) {
  const cv::Mat& F = calib.image_to_floor;
  return F.type() == CV_32FC2 && F.rows == calib.image_height && F.cols == calib.image_width;
}

}  // namespace

struct PlanTable::Derived {
  FloorBits floor;
  JacobianBlocks jacobian;
  bool gradients = false;  // jacobian was built
};

PlanTable::PlanTable(const CalibTable& calib, bool gradients) : calib_(&calib) {
  auto d = std::make_unique<Derived>();
  // A table of the wrong type or size is left empty: plan_edges' size check rejects it per frame.
  if (table_usable(calib)) {
    build_floor_bits(calib.image_to_floor, d->floor);
    if (gradients) build_jacobian_blocks(calib.image_to_floor, d->jacobian);
    d->gradients = gradients;
  }
  derived_ = std::move(d);
}
PlanTable::~PlanTable() = default;
PlanTable::PlanTable(PlanTable&&) noexcept = default;
PlanTable& PlanTable::operator=(PlanTable&&) noexcept = default;

namespace {
// The table's Jacobian blocks when the options want gradients, else null.
const JacobianBlocks* jacobian_for(const PlanTable& table, const PlanOptions& opt) {
  if (!opt.gradients) return nullptr;
  if (!table.derived().gradients)
    throw std::logic_error("plan_edges: PlanOptions::gradients on a PlanTable built without gradients");
  return &table.derived().jacobian;
}
}  // namespace

PlanEdges plan_edges_from_map(const EdgeMap& e, const CalibTable& calib, const PlanOptions& opt, PlanStats* stats) {
  return plan_edges_from_map(e, PlanTable(calib, opt.gradients), opt, stats);
}

PlanEdges plan_edges_from_map(const EdgeMap& e, const PlanTable& table, const PlanOptions& opt, PlanStats* stats) {
  const CalibTable& calib = table.calib();
  PlanStats local;
  PlanStats& st = stats ? *stats : local;
  const auto t0 = std::chrono::steady_clock::now();
  st = PlanStats{};
  st.thresholds = e.thresholds;
  PlanEdges out;
  out.plan = calib.plan;
  if (e.strength.size() != cv::Size(calib.image_width, calib.image_height))
    calib.check_image_size(e.strength.cols, e.strength.rows, "image");
  out.points.reserve(static_cast<size_t>(e.count));
  PointSink sink(calib, jacobian_for(table, opt), opt, e.thresholds, out, st);
  const bool thin = e.thin;
  size_t k = 0;  // thin: the index of the pixel's entry in e.offset
  const cv::Mat& F = calib.image_to_floor;
  for (int v = 0; v < e.strength.rows; ++v) {
    const float* s = e.strength.ptr<float>(v);
    const short* a = e.gx.ptr<short>(v);
    const short* b = e.gy.ptr<short>(v);
    for (int u = 0; u < e.strength.cols; ++u) {
      if (!(s[u] > 0)) continue;
      if (!thin) {
        sink.add(u, v, a[u], b[u], s[u]);
        continue;
      }
      const cv::Vec2f d = e.offset.at(k++);
      sink.add(u, v, floor_at_subpixel(F, u, v, d[0], d[1]), a[u], b[u], s[u]);
    }
  }
  st.plan_edges = static_cast<long>(out.points.size());
  st.plan_ms = ms_since(t0);
  return out;
}

PlanEdges plan_edges(const cv::Mat& gray, const CalibTable& calib, const PlanOptions& opt, PlanStats* stats) {
  const PlanTable table(calib, opt.gradients);
  PlanWorkspace ws;
  PlanEdges out;
  plan_edges(gray, table, opt, ws, out, stats);
  return out;
}

void plan_edges(const cv::Mat& gray, const PlanTable& table, const PlanOptions& opt, PlanWorkspace& ws,
                PlanEdges& out, PlanStats* stats) {
  const CalibTable& calib = table.calib();
  check_sizes(gray, calib, opt);
  PlanStats local;
  PlanStats& st = stats ? *stats : local;
  if (opt.edges.detector != EdgeDetector::sobel) {
    const auto t0 = std::chrono::steady_clock::now();
    detect_edges_into(gray, opt.edges, ws.edges);
    const double edges_ms = ms_since(t0);
    out = plan_edges_from_map(ws.edges, table, opt, &st);
    st.edges_ms = edges_ms;
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  st = PlanStats{};
  PlanWorkspace& sb = ws;
  const cv::Mat& g = smooth_for_edges(gray, opt.edges, sb.smoothed);
  const EdgeThresholds thr = resolve_thresholds_smoothed(g, opt.edges);
  st.thresholds = thr;
  // Integer bounds equivalent to low^2 <= m2 <= high^2 for integer m2.
  const double lo2d = std::max(0.0, thr.low) * std::max(0.0, thr.low);
  const double hi2d = thr.high < 0 ? -1.0 : thr.high * thr.high;
  const int32_t lo2 = static_cast<int32_t>(std::min(std::ceil(lo2d), 4.0e6));
  const int32_t hi2 = static_cast<int32_t>(std::min(std::floor(hi2d), 4.0e6));
  // The strong-edge guard (edge_guard.hpp), done here on bit rows: the same pixels as
  // strong_edge_mask() + combine_masks(), without the full-image masks and the dilation.
  int32_t t2 = 0;
  const bool guard = strong_edge_bound(thr.high, opt.edges.guard, &t2);
  const int radius = guard ? opt.edges.guard.radius : 0;
  out.plan = calib.plan;
  out.points.clear();
  out.gradient.clear();
  out.points.reserve(32768);
  PointSink sink(calib, jacobian_for(table, opt), opt, thr, out, st);
  const int w = g.cols, h = g.rows;
  const FloorBits& fb = table.derived().floor;
  const int nw = fb.nw, nblk = nw * (kWord / kBlock);
  // Ring of the horizontal Sobel parts of three rows; padded so full blocks can be read past the
  // row's end (those lanes are cleared by the block's valid-pixel mask).
  const size_t pad = static_cast<size_t>(nblk) * kBlock + 2;
  std::vector<int16_t>& parts = sb.parts;
  parts.assign(6 * pad, 0);
  int16_t* D[3] = {&parts[0], &parts[pad], &parts[2 * pad]};
  int16_t* S[3] = {&parts[3 * pad], &parts[4 * pad], &parts[5 * pad]};
  if (h >= 3) {
    sobel_parts_row(g.ptr<uchar>(0), w, D[0], S[0]);
    sobel_parts_row(g.ptr<uchar>(1), w, D[1], S[1]);
  }
  const cv::Mat& mask = opt.edges.mask;
  const int32_t lo2c = std::max<int32_t>(lo2, 1);  // strength 0 is never an edge
  const bool any = lo2c <= hi2;
  const BlockBounds bounds(lo2c, hi2, t2);
  // Pass 1, every row: accepted pixels (band and static mask) and strong pixels (dilated along
  // the row) as bit rows.
  std::vector<uint64_t>&acc = sb.acc, &strong = sb.strong, &tmp = sb.tmp;
  acc.assign(static_cast<size_t>(h) * nw, 0);
  strong.assign(guard ? static_cast<size_t>(h) * nw : 0, 0);
  tmp.assign(static_cast<size_t>(nw), 0);
  for (int v = 1; v < h - 1; ++v) {
    int16_t* const d0 = D[(v - 1) % 3];
    int16_t* const d1 = D[v % 3];
    int16_t* const d2 = D[(v + 1) % 3];
    int16_t* const s0 = S[(v - 1) % 3];
    int16_t* const s2 = S[(v + 1) % 3];
    sobel_parts_row(g.ptr<uchar>(v + 1), w, d2, s2);
    const uchar* mk = mask.empty() ? nullptr : mask.ptr<uchar>(v);
    uint64_t* arow = &acc[static_cast<size_t>(v) * nw];
    uint64_t* srow = guard ? &strong[static_cast<size_t>(v) * nw] : nullptr;
    for (int k = 0; k < nblk; ++k) {
      const int u0 = 1 + kBlock * k;
      const int n = std::max(0, std::min(kBlock, w - 1 - u0));  // pixels of this block inside the border
      const uint32_t valid = n < kBlock ? (1u << n) - 1u : 0xffffu;
      uint32_t m = 0, t = 0;
      if (guard) m = sobel_block_mask<true>(d0, d1, d2, s0, s2, u0, bounds, &t);
      else if (any) m = sobel_block_mask<false>(d0, d1, d2, s0, s2, u0, bounds, nullptr);
      if (!any) m = 0;
      m &= valid;
      if (mk && n > 0) m &= clear_mask_bits(mk + u0, n);
      const int shift = kBlock * (k & 3);
      arow[k >> 2] |= static_cast<uint64_t>(m) << shift;
      if (guard) srow[k >> 2] |= static_cast<uint64_t>(t & valid) << shift;
    }
    if (guard && radius > 0) dilate_bit_row(srow, nw, radius, tmp.data());
  }
  // Pass 2, every row: drop the guarded pixels (strong bits of the rows within the radius),
  // count, and map the accepted floor pixels in order.
  const bool thin = opt.edges.thin;
  const bool plain = sink.plain() && !thin, gradients = sink.gradients();
  if (gradients) out.gradient.reserve(32768);
  // thin: the Sobel magnitude at any pixel of the smoothed image, 0 on its border (as sobel3
  // leaves it), for the two neighbours across the edge
  auto magnitude = [&g, w, h](int v, int u) {
    if (u < 1 || v < 1 || u >= w - 1 || v >= h - 1) return 0.0f;
    const Gradient d = sobel_at(g, u, v);
    const float gx = static_cast<float>(d.gx), gy = static_cast<float>(d.gy);
    return std::sqrt(gx * gx + gy * gy);
  };
  long image_edges = 0, off_floor = 0;
  for (int v = 1; v < h - 1; ++v) {
    const uint64_t* arow = &acc[static_cast<size_t>(v) * nw];
    const uint64_t* frow_bits = &fb.bits[static_cast<size_t>(v) * nw];
    const cv::Vec2f* frow = calib.image_to_floor.ptr<cv::Vec2f>(v);
#if defined(__GNUC__)
    if (v + 2 < h) {  // the floor points of the row after next, cache line by cache line
      const cv::Vec2f* fnext = calib.image_to_floor.ptr<cv::Vec2f>(v + 2);
      for (int u = fb.lo[static_cast<size_t>(v + 2)]; u < fb.hi[static_cast<size_t>(v + 2)]; u += 8)
        __builtin_prefetch(fnext + u);
    }
#endif
    const int r0 = std::max(1, v - radius), r1 = std::min(h - 2, v + radius);
    for (int i = 0; i < nw; ++i) {
      uint64_t e = arow[i];
      if (guard && e) {
        uint64_t gbits = 0;
        for (int r = r0; r <= r1; ++r) gbits |= strong[static_cast<size_t>(r) * nw + i];
        e &= ~gbits;
      }
      const uint64_t on = e & frow_bits[i];
      if (thin) {
        // Every accepted pixel is thinned first, on the floor or not, so that the counts are
        // those of detect_edges' thin map (the generic path).
        for (uint64_t b = e; b; b &= b - 1) {
          const int j = std::countr_zero(b), u = 1 + kWord * i + j;
          const auto [gx, gy] = sobel_at(g, u, v);
          float du = 0, dv = 0;
          if (!ridge_offset(u, v, static_cast<float>(gx), static_cast<float>(gy), magnitude, &du, &dv)) continue;
          ++image_edges;
          if (!((on >> j) & 1u)) {
            ++off_floor;
            continue;
          }
          sink.add_floor(u, v, floor_at_subpixel(calib.image_to_floor, u, v, du, dv), gx, gy,
                         std::sqrt(static_cast<float>(gx * gx + gy * gy)));
        }
        continue;
      }
      image_edges += bits64(e);
      off_floor += bits64(e & ~on);
      for (uint64_t b = on; b; b &= b - 1) {
        const int u = 1 + kWord * i + std::countr_zero(b);
        const cv::Vec2f f = frow[u];
        if (plain) {
          out.points.push_back({f[0], f[1], 1.0f});
          if (gradients) {
            const auto [gx, gy] = sobel_at(g, u, v);
            sink.add_gradient(u, v, gx, gy);
          }
          continue;
        }
        const auto [gx, gy] = sobel_at(g, u, v);
        sink.add_floor(u, v, f, gx, gy, std::sqrt(static_cast<double>(gx * gx + gy * gy)));
      }
    }
  }
  st.image_edges += image_edges;
  st.off_floor += off_floor;
  st.plan_edges = static_cast<long>(out.points.size());
  st.edges_ms = ms_since(t0);
  st.plan_ms = 0;
}

cv::Mat plan_view_gray(const cv::Mat& gray, const CalibTable& calib) {
  if (gray.empty() || gray.type() != CV_8UC1) throw InputError("image: expected an 8-bit single-channel image");
  calib.check_image_size(gray.cols, gray.rows, "image");
  cv::Mat map = calib.plan_to_image.clone();
  for (int r = 0; r < map.rows; ++r) {
    cv::Vec2f* p = map.ptr<cv::Vec2f>(r);
    for (int c = 0; c < map.cols; ++c)
      if (std::isnan(p[c][0]) || std::isnan(p[c][1])) p[c] = cv::Vec2f(-10.f, -10.f);
  }
  cv::Mat out;
  cv::remap(gray, out, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

}  // namespace tileloc

// ---- the record stage ------------------------------------------------------------------------
namespace tileloc {
namespace fs = std::filesystem;

std::string weight_name(const PlanOptions& o) {
  if (o.weight_strength && o.weight_area) return "strength+area";
  if (o.weight_strength) return "strength";
  if (o.weight_area) return "area";
  return "none";
}

std::string path_relative_to(const fs::path& p, const fs::path& base) {
  const fs::path ap = fs::absolute(p).lexically_normal();
  const fs::path ab = fs::absolute(base).lexically_normal();
  const fs::path rel = ap.lexically_relative(ab);
  return (rel.empty() ? ap : rel).generic_string();
}

PlanRunner::PlanRunner(const CalibTable& calib, PlanRunOptions opt)
    : calib_(calib), opt_(std::move(opt)), table_(calib_, opt_.plan.gradients) {
  for (const fs::path& d : {opt_.save_plan_dir, opt_.preview_dir}) {
    if (d.empty()) continue;
    std::error_code ec;
    fs::create_directories(d, ec);
    if (ec || !fs::is_directory(d)) throw IoError(d.string() + ": cannot create directory: " + ec.message());
  }
  if (!opt_.plan.edges.mask.empty())
    calib_.check_image_size(opt_.plan.edges.mask.cols, opt_.plan.edges.mask.rows, "mask");
}

PlanEdges PlanRunner::process(Json& rec, const Where& w, const fs::path& base_dir, long index, PlanWorkspace& ws,
                              double heading, cv::Mat* gray) const {
  const auto t0 = std::chrono::steady_clock::now();
  PlanOptions po = opt_.plan;
  if (po.edges.direction_tolerance > 0)
    po.edges.heading = std::isnan(heading) ? require_number(rec, "prior.theta", w) : heading;
  static_cast<void>(index);  // (the frame number comes from the record)
  const long long frame = require_frame_id(rec, w).frame;
  const FrameImage fi = load_frame_gray(rec, w, base_dir, opt_.bayer);
  if (fi.gray.cols != calib_.image_width || fi.gray.rows != calib_.image_height)
    throw InputError(w.file, w.line, "image",
                     fi.path.string() + " is " + std::to_string(fi.gray.cols) + "x" + std::to_string(fi.gray.rows) +
                         " but " + opt_.calib_name + " is for " + std::to_string(calib_.image_width) + "x" +
                         std::to_string(calib_.image_height) + " images");
  const double load_ms = ms_since(t0);
  const fs::path& out_base = base_dir;  // the record's other paths resolve against it too

  PlanStats st;
  PlanEdges edges;
  plan_edges(fi.gray, table_, po, ws, edges, &st);

  const auto t1 = std::chrono::steady_clock::now();
  char name[64];
  std::string image_rel, gradient_rel, preview_rel;
  if (!opt_.save_plan_dir.empty()) {
    std::snprintf(name, sizeof name, "plan-%06lld.pgm", frame);
    const fs::path p = opt_.save_plan_dir / name;
    const bool gradients = po.gradients && edges.gradient.size() == edges.points.size();
    plan_edges_to_image(edges, ws.plan_image, gradients ? &ws.gradient_image : nullptr);
    write_image(p, ws.plan_image);
    image_rel = path_relative_to(p, out_base);
    if (gradients) {
      std::snprintf(name, sizeof name, "grad-%06lld.pgm", frame);
      const fs::path q = opt_.save_plan_dir / name;
      write_image(q, ws.gradient_image);
      gradient_rel = path_relative_to(q, out_base);
    }
  }
  if (!opt_.preview_dir.empty()) {
    std::snprintf(name, sizeof name, "preview-%06lld.png", frame);
    const fs::path p = opt_.preview_dir / name;
    write_image(p, plan_view_gray(fi.gray, calib_));
    preview_rel = path_relative_to(p, out_base);
  }
  const double save_ms = ms_since(t1);

  const PlanGeometry& g = calib_.plan;
  Json plan = Json::object();
  plan["edges"] = st.plan_edges;
  plan["detector"] = to_string(po.edges.detector);
  plan["low"] = st.thresholds.low;
  plan["high"] = st.thresholds.high;
  const bool autothr = po.edges.auto_threshold && (std::isnan(po.edges.low) || std::isnan(po.edges.high));
  plan["threshold"] = autothr ? "auto" : "fixed";
  if (st.thresholds.strong) plan["strong_edges"] = true;  // high is then null: no upper bound
  plan["smooth"] = po.edges.smooth > 0 ? po.edges.smooth : 0.0;
  plan["image_edges"] = st.image_edges;
  plan["off_floor"] = st.off_floor;
  if (po.edges.direction_tolerance > 0)
    plan["direction_filter"] = Json{{"tolerance", po.edges.direction_tolerance},
                                    {"heading", *po.edges.heading},
                                    {"rejected", st.direction_rejected}};
  plan["thin"] = po.edges.thin;
  plan["masked"] = !po.edges.mask.empty();
  plan["weight"] = weight_name(po);
  plan["pixel"] = to_string(fi.pixel);
  if (fi.pixel == PixelFormat::bayer_rggb8) plan["bayer"] = to_string(opt_.bayer);
  plan["geometry"] = Json{{"x_min", g.x_min}, {"x_max", g.x_max}, {"y_min", g.y_min}, {"y_max", g.y_max}, {"cell", g.cell}};
  if (!image_rel.empty()) plan["image"] = image_rel;
  if (!gradient_rel.empty()) plan["gradient_image"] = gradient_rel;
  if (!preview_rel.empty()) plan["preview"] = preview_rel;
  if (opt_.timing)
    plan["time_ms"] = Json{{"load", load_ms}, {"edges", st.edges_ms + st.plan_ms}, {"save", save_ms},
                           {"total", ms_since(t0)}};
  rec["plan"] = std::move(plan);
  if (gray) *gray = fi.gray;
  return edges;
}

}  // namespace tileloc
