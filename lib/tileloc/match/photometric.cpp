#include "tileloc/match/photometric.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Dense>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/order_stats.hpp"
#include "tileloc/core/stopwatch.hpp"

namespace tileloc {

namespace {

// A pixel's brightness is the scene averaged over its footprint (a box: variance 1/12 of its
// step in each image direction) and then over the 3x3 binomial of the Bayer-to-gray conversion
// (variance 1/2 step^2 per direction): 7/12 of J J^T in all.
constexpr double kFootprintVariance = 7.0 / 12.0;
// Pixels this close to the other family's line are left out of a profile: the crossing grout
// would darken the whole stretch of it they cover.
constexpr double kCrossingGap = 0.003;  // m beyond the window, at a 12 in tile
// Lines that moved less than this anywhere in view are not re-binned.
constexpr double kRebinShift = 0.003;  // m at a 12 in tile
// Tukey constant for the slices' normalized residuals (95% efficiency under Gaussian errors).
constexpr double kTukey = 4.685;

// One slice's dip: centre c (m) and its variance, amplitude A (> 0 for a dark line).
struct Dip {
  double c = 0, var_c = 0, A = 0;
  bool ok = false;
};

// Gauss-Newton on g(d) = a + b d - A exp(-(d - c)^2 / (2 s^2)) over the bins (bin i at
// d = -W + (i + 1/2) bin, weights = pixel counts), s fixed, from c = 0, `steps` steps at most.
// c's variance is taken from the normal matrix of the last step (the steps are small by then).
// The Gaussian over the evenly spaced bins comes from a recurrence (e_{i+1} = e_i r_i,
// r_{i+1} = r_i q), not from an exp per bin. `scratch` holds the bins' means.
Dip fit_dip(const float* sum, const float* cnt, int nb, double W, double bin, double s, int steps,
            std::vector<double>& scratch) {
  Dip out;
  // the bins' means, and the start: background from the outer bins, amplitude from the inner
  scratch.resize(static_cast<size_t>(nb));
  double* G = scratch.data();
  int used = 0, lo = nb, hi = -1;
  double so = 0, wo = 0, si = 0, wi = 0;
  for (int i = 0; i < nb; ++i) {
    G[i] = 0;
    if (cnt[i] <= 0) continue;
    lo = std::min(lo, i), hi = i;
    const double d = -W + (i + 0.5) * bin;
    if (std::abs(d) > 2.5 * s) so += sum[i], wo += cnt[i];
    else if (std::abs(d) < s) si += sum[i], wi += cnt[i];
    G[i] = sum[i] / cnt[i];
    ++used;
  }
  if (used < 10 || wo <= 0 || wi <= 0) return out;
  double a = so / wo, slope = 0, A = a - si / wi, c = 0;
  const double is2 = 1.0 / (s * s), q = std::exp(-bin * bin * is2);
  Eigen::Matrix4d H;
  double rss = 0;
  for (int it = 0; it < steps; ++it) {
    double h0 = 0, h1 = 0, h2 = 0, h3 = 0, h4 = 0, h5 = 0, h6 = 0, h7 = 0, h8 = 0, h9 = 0;
    double g0 = 0, g1 = 0, g2 = 0, g3 = 0;
    rss = 0;
    const double t_lo = -W + (lo + 0.5) * bin - c;
    double e = std::exp(-0.5 * t_lo * t_lo * is2), ratio = std::exp(-(2 * t_lo * bin + bin * bin) * 0.5 * is2);
    for (int i = lo; i <= hi; ++i, e *= ratio, ratio *= q) {
      const double w = cnt[i], d = -W + (i + 0.5) * bin, t = d - c;
      const double res = G[i] - (a + slope * d - A * e);
      const double j2 = -e, j3 = -A * e * t * is2;  // d model / d (A, c); (1, d) for (a, b)
      const double wd = w * d, w2 = w * j2, w3 = w * j3, wr = w * res;
      h0 += w, h1 += wd, h2 += w2, h3 += w3;
      h4 += wd * d, h5 += wd * j2, h6 += wd * j3;
      h7 += w2 * j2, h8 += w2 * j3, h9 += w3 * j3;
      g0 += wr, g1 += wr * d, g2 += wr * j2, g3 += wr * j3;
      rss += wr * res;
    }
    H << h0, h1, h2, h3, h1, h4, h5, h6, h2, h5, h7, h8, h3, h6, h8, h9;
    const Eigen::LDLT<Eigen::Matrix4d> ldlt(H);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return out;
    const Eigen::Vector4d st = ldlt.solve(Eigen::Vector4d(g0, g1, g2, g3));
    if (!st.allFinite()) return out;
    a += st(0), slope += st(1), A += st(2), c += st(3);
    if (std::abs(c) > 0.5 * W) return out;  // ran off: no dip here
    if (std::abs(st(3)) < 2e-6) break;      // 2 um
  }
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(H);
  const Eigen::Matrix4d C = ldlt.solve(Eigen::Matrix4d::Identity());
  // the per-pixel noise variance from the bins' residuals (the weights are the pixel counts)
  const double sigma2 = rss / std::max(1, used - 4);
  out.var_c = C(3, 3) * sigma2;
  out.c = c;
  out.A = A;
  out.ok = std::isfinite(out.var_c) && out.var_c > 0 && std::isfinite(c);
  return out;
}

// floor() of v > -4096 by truncation, which vectorizes (cvttps2dq). The offset is small so that
// adding it rounds v by 2^-11 at most (a slice index, v = metres / slice: 0.07 mm).
inline int32_t floor_int(float v) { return static_cast<int32_t>(v + 4096.0f) - 4096; }

// The binning geometry of one round: the pose relative to the grid cell of the start, the
// periods, the window and the slice grid (see refine_photometric).
struct BinGeometry {
  float c, s, X, Y, Pxf, Pyf, ipx, ipy, iL, W, excl, ibin;
  int32_t nb, kx0, nkx, jx0, njx, ky0, nky, jy0, njy, n_sx;
};

// Each pixel's slice (-1: none), bin and along-line position (from the robot: y_w - Y for x lines,
// x_w - X for y lines), branch-free (0/1 arithmetic instead of && and ?:) so that the loop
// vectorizes. Built twice by GCC, for AVX2 and for the baseline, and picked at load time: 8 lanes
// instead of 4, and 32-bit multiplies SSE2 has to emulate.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx2", "default")))
#endif
void classify_chunk(const float* xs, const float* ys, size_t len, const BinGeometry& g, int32_t* slice, int32_t* cell,
                    float* along) {
  const float c = g.c, s = g.s, X = g.X, Y = g.Y, Pxf = g.Pxf, Pyf = g.Pyf, ipx = g.ipx, ipy = g.ipy, iL = g.iL;
  const float W = g.W, excl = g.excl, ibin = g.ibin;
  const int32_t nb = g.nb, kx0 = g.kx0, nkx = g.nkx, jx0 = g.jx0, njx = g.njx, ky0 = g.ky0, nky = g.nky;
  const int32_t jy0 = g.jy0, njy = g.njy, n_sx = g.n_sx;
#pragma omp simd
  for (size_t j = 0; j < len; ++j) {
    const float rx = xs[j] * c - ys[j] * s, ry = xs[j] * s + ys[j] * c;
    const float ax = X + rx, ay = Y + ry;
    const float kx = round_fast(ax * ipx), ky = round_fast(ay * ipy);
    const float dx = ax - Pxf * kx, dy = ay - Pyf * ky;
    const int32_t kxi = static_cast<int32_t>(kx) - kx0, kyi = static_cast<int32_t>(ky) - ky0;
    const int32_t jx = floor_int(ay * iL) - jx0, jy = floor_int(ax * iL) - jy0;
    const int32_t on_x = (std::abs(dx) < W) & (std::abs(dy) > excl) & (kxi >= 0) & (kxi < nkx) & (jx >= 0) & (jx < njx);
    const int32_t on_y = (std::abs(dy) < W) & (std::abs(dx) > excl) & (kyi >= 0) & (kyi < nky) & (jy >= 0) & (jy < njy);
    const int32_t bx = std::min(nb - 1, static_cast<int32_t>((dx + W) * ibin));
    const int32_t by = std::min(nb - 1, static_cast<int32_t>((dy + W) * ibin));
    slice[j] = on_x * (kxi * njx + jx) + on_y * (n_sx + kyi * njy + jy) + (on_x + on_y - 1);
    cell[j] = on_x * bx + on_y * by;
    along[j] = static_cast<float>(on_x) * ry + static_cast<float>(on_y) * rx;
  }
}

// Grout takes the same depth out of every profile (PhotometricSlice::depth), so a dip several
// times deeper than the median is something else lying along a predicted line: the dark
// baseboard of a wall, a tape strip, a shadow's edge. Its slices agree with each other and have
// the smallest errors of all (a deep dip pins its centre), so the robust fit would follow them
// rather than reject them: on a distracter frame (tilesim seed 2, a wall over 3/4 of the view)
// one baseboard, 0.9 deg off a grid family, gave 13 slices 5-15 times as deep as the others and
// turned the heading by 0.67 deg. Such slices are dropped before the fit (factor <= 0: none).
void drop_deep_dips(std::vector<PhotometricSlice>& rows, double grout_sign, double factor,
                    std::vector<double>& scratch) {
  if (rows.empty() || factor <= 0) return;
  scratch.resize(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) scratch[i] = rows[i].depth * grout_sign;
  const double limit = factor * upper_median(scratch);
  rows.erase(std::remove_if(rows.begin(), rows.end(),
                            [&](const PhotometricSlice& r) { return r.depth * grout_sign > limit; }),
             rows.end());
}

}  // namespace

PhotometricOptions resolve_tile_lengths(const PhotometricOptions& o, const TileGrid& grid) {
  PhotometricOptions r = o;
  const double side = tile_side(grid);
  for (auto [v, at_reference] :
       {std::pair{&r.window, PhotometricLengths::window}, std::pair{&r.bin, PhotometricLengths::bin},
        std::pair{&r.slice, PhotometricLengths::slice}, std::pair{&r.grout_width, PhotometricLengths::grout_width}})
    if (from_tile(*v)) *v = tile_length(at_reference, side);
  return r;
}

void validate(const PhotometricOptions& o_in, const TileGrid& grid) {
  const PhotometricOptions o = resolve_tile_lengths(o_in, grid);
  if (!(o.window > 0) || !std::isfinite(o.window)) throw UsageError("--photo-window: must be a positive length");
  if (!(o.bin > 0) || !(o.bin <= o.window / 5)) throw UsageError("photometric bin: must be positive and at most a fifth of --photo-window");
  if (!(o.slice > 0) || !std::isfinite(o.slice)) throw UsageError("--photo-slice: must be a positive length");
  if (!(o.grout_width > 0) || !(o.grout_width < o.window)) throw UsageError("--grout-width: must be positive and less than --photo-window");
  if (o.iterations < 1) throw UsageError("photometric iterations: must be at least 1");
  if (o.min_slices < 2) throw UsageError("photometric min_slices: must be at least 2");
  if (o.min_slice_pixels < 10) throw UsageError("photometric min_slice_pixels: must be at least 10");
  if (o.sample != 1 && o.sample != 2) throw UsageError("--photo-sample: must be 1 or 2");
  if (!(o.deep_dip == 0 || o.deep_dip > 1) || !std::isfinite(o.deep_dip))
    throw UsageError("photometric deep_dip: must be 0 (off) or more than 1");
}

namespace {
// The median of integer samples given by their histogram, each value k taken as spread evenly
// over [k - 1/2, k + 1/2) (0 over [0, 1/2): they are absolute values); NaN when empty.
template <size_t N>
double histogram_median(const std::array<long, N>& hist) {
  long n = 0;
  for (long c : hist) n += c;
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  long below = 0;
  size_t m = 0;
  while (m + 1 < N && 2 * (below + hist[m]) < n) below += hist[m++];
  const double frac = (0.5 * static_cast<double>(n) - static_cast<double>(below)) / static_cast<double>(hist[m]);
  return m == 0 ? 0.5 * frac : static_cast<double>(m) - 0.5 + frac;
}
}  // namespace

double image_noise(const cv::Mat& gray, bool demosaiced, int row_step) {
  if (gray.type() != CV_8UC1) throw UsageError("image_noise: the image must be 8-bit gray");
  if (row_step < 1) throw UsageError("image_noise: row_step must be at least 1");
  if (demosaiced) {
    // |second difference| <= 510; the last bin holds everything from 255 up, far beyond the
    // median of any usable image
    std::array<long, 256> hist{};
    for (int v = 0; v < gray.rows; v += row_step) {
      const uint8_t* p = gray.ptr<uint8_t>(v);
      for (int u = 1; u + 1 < gray.cols; ++u)
        ++hist[static_cast<size_t>(std::min(std::abs(int{p[u - 1]} - 2 * int{p[u]} + int{p[u + 1]}), 255))];
    }
    return 1.4826 * histogram_median(hist) / std::sqrt(6.0);
  }
  // A gray frame straight from the camera: the rows through the 3x3 binomial first, as the Bayer
  // conversion smooths (integer sums in 1/16 gray level), so that both measure alike.
  std::array<long, 4096> hist{};
  // (rows narrower than 5 pixels have no smoothed second difference)
  for (int v = std::max(row_step / 2, 1); gray.cols >= 5 && v + 1 < gray.rows; v += row_step) {
    const uint8_t *a = gray.ptr<uint8_t>(v - 1), *b = gray.ptr<uint8_t>(v), *c = gray.ptr<uint8_t>(v + 1);
    // sliding along the row: the last three column sums (1 2 1 down) and smoothed values
    auto col = [&](int u) { return a[u] + 2 * b[u] + c[u]; };
    int c0 = col(0), c1 = col(1), s0 = 0, s1 = 0;
    for (int u = 2; u < gray.cols; ++u) {
      const int c2 = col(u), s2 = c0 + 2 * c1 + c2;  // the smoothed value at u - 1, times 16
      if (u >= 4) ++hist[static_cast<size_t>(std::min(std::abs(s0 - 2 * s1 + s2), 4095))];
      c0 = c1, c1 = c2, s0 = s1, s1 = s2;
    }
  }
  return 1.4826 * histogram_median(hist) / 16.0 / std::sqrt(6.0);
}

FloorPixels FloorPixels::from_calib(const CalibTable& calib, int sample) {
  if (sample != 1 && sample != 2) throw UsageError("photometric sample: must be 1 or 2");
  FloorPixels f;
  const cv::Mat& m = calib.image_to_floor;
  f.width = m.cols, f.height = m.rows;
  auto at = [&](int u, int v) { return m.at<cv::Vec2f>(v, u); };
  auto finite = [](const cv::Vec2f& p) { return std::isfinite(p[0]) && std::isfinite(p[1]); };
  // d floor / d u (or v) by the central difference where both neighbours see the floor, else
  // the one-sided one
  auto step = [&](int u, int v, int du, int dv) -> cv::Vec2f {
    const bool fwd = u + du < m.cols && v + dv < m.rows && finite(at(u + du, v + dv));
    const bool bwd = u - du >= 0 && v - dv >= 0 && finite(at(u - du, v - dv));
    if (fwd && bwd) return 0.5f * (at(u + du, v + dv) - at(u - du, v - dv));
    if (fwd) return at(u + du, v + dv) - at(u, v);
    if (bwd) return at(u, v) - at(u - du, v - dv);
    return {NAN, NAN};
  };
  struct Moments {
    double xx, xy, yy;
  };
  std::vector<Moments> jj;
  f.x_min = f.y_min = 1e300, f.x_max = f.y_max = -1e300;
  for (int v = 0; v < m.rows; ++v)
    for (int u = (sample == 2 ? v & 1 : 0); u < m.cols; u += sample) {
      const cv::Vec2f p = at(u, v);
      if (!finite(p)) continue;
      const cv::Vec2f a = step(u, v, 1, 0), b = step(u, v, 0, 1);
      if (!finite(a) || !finite(b)) continue;
      f.index.push_back(v * m.cols + u);
      f.x.push_back(p[0]);
      f.y.push_back(p[1]);
      jj.push_back({double(a[0]) * a[0] + double(b[0]) * b[0], double(a[0]) * a[1] + double(b[0]) * b[1],
                    double(a[1]) * a[1] + double(b[1]) * b[1]});
      f.x_min = std::min<double>(f.x_min, p[0]), f.x_max = std::max<double>(f.x_max, p[0]);
      f.y_min = std::min<double>(f.y_min, p[1]), f.y_max = std::max<double>(f.y_max, p[1]);
    }
  if (f.index.empty()) return f;
  f.map_cols = static_cast<int>((f.x_max - f.x_min) / kFootprintCell) + 1;
  f.map_rows = static_cast<int>((f.y_max - f.y_min) / kFootprintCell) + 1;
  const size_t cells = static_cast<size_t>(f.map_cols) * f.map_rows;
  std::vector<double> sxx(cells, 0), sxy(cells, 0), syy(cells, 0), n(cells, 0);
  for (size_t i = 0; i < jj.size(); ++i) {
    const size_t c = static_cast<size_t>((f.y[i] - f.y_min) / kFootprintCell) * f.map_cols +
                     static_cast<size_t>((f.x[i] - f.x_min) / kFootprintCell);
    sxx[c] += jj[i].xx, sxy[c] += jj[i].xy, syy[c] += jj[i].yy, n[c] += 1;
    f.mean_xx += jj[i].xx, f.mean_xy += jj[i].xy, f.mean_yy += jj[i].yy;
  }
  f.mean_xx /= jj.size(), f.mean_xy /= jj.size(), f.mean_yy /= jj.size();
  f.map_xx.assign(cells, 0), f.map_xy.assign(cells, 0), f.map_yy.assign(cells, 0);
  for (size_t c = 0; c < cells; ++c)
    if (n[c] > 0) {
      f.map_xx[c] = static_cast<float>(sxx[c] / n[c]);
      f.map_xy[c] = static_cast<float>(sxy[c] / n[c]);
      f.map_yy[c] = static_cast<float>(syy[c] / n[c]);
    }
  return f;
}

double FloorPixels::footprint(double x, double y, double nx, double ny) const {
  double xx = mean_xx, xy = mean_xy, yy = mean_yy;
  const double cu = (x - x_min) / kFootprintCell, cv = (y - y_min) / kFootprintCell;
  if (cu >= 0 && cv >= 0 && cu < map_cols && cv < map_rows) {
    const size_t c = static_cast<size_t>(cv) * map_cols + static_cast<size_t>(cu);
    if (map_xx[c] > 0 || map_yy[c] > 0) xx = map_xx[c], xy = map_xy[c], yy = map_yy[c];
  }
  return nx * nx * xx + 2 * nx * ny * xy + ny * ny * yy;
}

PhotometricResult refine_photometric(const cv::Mat& gray_in, const FloorPixels& fp, const TileGrid& grid,
                                     const Pose2& start, const PhotometricOptions& o_in, PhotometricWorkspace* ws_in) {
  const auto t0 = std::chrono::steady_clock::now();
  const PhotometricOptions o = resolve_tile_lengths(o_in, grid);
  PhotometricWorkspace local;
  PhotometricWorkspace& ws = ws_in ? *ws_in : local;
  PhotometricResult res;
  res.pose = start;
  auto fail = [&](const std::string& why) {
    res.ok = false;
    res.reason = why;
    res.pose = start;
    res.shift = {};
    res.time_ms = ms_since(t0);
    return res;
  };
  if (gray_in.type() != CV_8UC1 || gray_in.cols != fp.width || gray_in.rows != fp.height)
    return fail("image does not match the calibration");
  if (fp.size() == 0) return fail("the calibration sees no floor");
  const cv::Mat gray = gray_in.isContinuous() ? gray_in : gray_in.clone();
  const uint8_t* g8 = gray.ptr<uint8_t>();
  const double Px = grid.period_x, Py = grid.period_y;
  const float W = static_cast<float>(o.window), iL = static_cast<float>(1 / o.slice);
  const float Pxf = static_cast<float>(Px), Pyf = static_cast<float>(Py), ipx = 1 / Pxf, ipy = 1 / Pyf;
  const int nb = static_cast<int>(std::lround(2 * o.window / o.bin));
  const double bin = 2 * o.window / nb;
  const float ibin = static_cast<float>(1 / bin);
  const float excl = W + static_cast<float>(tile_length(kCrossingGap, tile_side(grid)));
  const double grout_var = o.grout_width * o.grout_width / 12;
  // the farthest floor point from the robot: how far a heading change moves a line in view
  const double max_range = std::hypot(std::max(std::abs(fp.x_min), std::abs(fp.x_max)),
                                      std::max(std::abs(fp.y_min), std::abs(fp.y_max)));
  // Single precision works relative to the grid cell the start pose is in: world coordinates
  // minus (origin + whole periods), a few metres at most.
  const double base_x = grid.origin_x + Px * std::round((start.x - grid.origin_x) / Px);
  const double base_y = grid.origin_y + Py * std::round((start.y - grid.origin_y) / Py);
  constexpr size_t kChunk = 256;
  alignas(16) int32_t slice[kChunk], cell[kChunk];
  alignas(16) float along[kChunk];

  Pose2 pose = start;
  double grout_sign = 0;  // +1: dark lines, -1: light ones; from the first round
  for (int round = 0; round < o.iterations; ++round) {
    const Pose2 binned_at = pose;
    const double cd = std::cos(pose.theta), sd = std::sin(pose.theta);
    const float c = static_cast<float>(cd), s = static_cast<float>(sd);
    const float X = static_cast<float>(pose.x - base_x), Y = static_cast<float>(pose.y - base_y);
    // The slice grid of each family (line k in [k0, k0 + nk), slice j in [j0, j0 + nj)) over the
    // world box of the floor points' box.
    double ax_min = 1e300, ax_max = -1e300, ay_min = 1e300, ay_max = -1e300;
    for (const double x : {fp.x_min, fp.x_max})
      for (const double y : {fp.y_min, fp.y_max}) {
        const double ax = X + x * cd - y * sd, ay = Y + x * sd + y * cd;
        ax_min = std::min(ax_min, ax), ax_max = std::max(ax_max, ax);
        ay_min = std::min(ay_min, ay), ay_max = std::max(ay_max, ay);
      }
    const int32_t kx0 = static_cast<int32_t>(std::floor(ax_min / Px)) - 1;
    const int32_t nkx = static_cast<int32_t>(std::floor(ax_max / Px)) + 3 - kx0;
    const int32_t ky0 = static_cast<int32_t>(std::floor(ay_min / Py)) - 1;
    const int32_t nky = static_cast<int32_t>(std::floor(ay_max / Py)) + 3 - ky0;
    const int32_t jx0 = static_cast<int32_t>(std::floor(ay_min / o.slice)) - 1;
    const int32_t njx = static_cast<int32_t>(std::floor(ay_max / o.slice)) + 3 - jx0;
    const int32_t jy0 = static_cast<int32_t>(std::floor(ax_min / o.slice)) - 1;
    const int32_t njy = static_cast<int32_t>(std::floor(ax_max / o.slice)) + 3 - jy0;
    const int32_t n_sx = nkx * njx;
    const size_t n_slices = static_cast<size_t>(n_sx) + static_cast<size_t>(nky) * njy;
    // slices get their bins on their first pixel (most of the slice grid sees no line)
    ws.slot.assign(n_slices, -1);
    ws.slot_slice.clear();
    ws.sum.clear(), ws.cnt.clear(), ws.lever.clear();
    const BinGeometry geo{c,   s,   X,   Y,   Pxf, Pyf, ipx, ipy, iL,  W,    excl, ibin,
                          nb,  kx0, nkx, jx0, njx, ky0, nky, jy0, njy, n_sx};
    const size_t n = fp.size();
    for (size_t base = 0; base < n; base += kChunk) {
      const size_t len = std::min(kChunk, n - base);
      const float* xs = fp.x.data() + base;
      const float* ys = fp.y.data() + base;
      classify_chunk(xs, ys, len, geo, slice, cell, along);
      // Consecutive pixels mostly share their slice (and often their bin): runs are summed in
      // registers and stored once, not added to memory pixel by pixel (each add would wait for
      // the previous one's store).
      const int32_t* idx = fp.index.data() + base;
      for (size_t j = 0; j < len;) {
        const int32_t sl = slice[j];
        if (sl < 0) {
          ++j;
          continue;
        }
        int32_t slot = ws.slot[static_cast<size_t>(sl)];
        if (slot < 0) {  // a slice's first pixel: its bins and sums start at zero
          slot = ws.slot[static_cast<size_t>(sl)] = static_cast<int32_t>(ws.slot_slice.size());
          ws.slot_slice.push_back(sl);
          ws.sum.resize(ws.sum.size() + nb, 0.0f);
          ws.cnt.resize(ws.cnt.size() + nb, 0.0f);
          ws.lever.push_back(0);
        }
        float* sum = ws.sum.data() + static_cast<size_t>(slot) * nb;
        float* cnt = ws.cnt.data() + static_cast<size_t>(slot) * nb;
        float run_along = 0;
        while (j < len && slice[j] == sl) {
          const int32_t b = cell[j];
          float run_g = 0, run_c = 0;
          for (; j < len && slice[j] == sl && cell[j] == b; ++j) {
            run_g += g8[idx[j]], run_c += 1;
            run_along += along[j];
          }
          sum[b] += run_g;
          cnt[b] += run_c;
        }
        ws.lever[static_cast<size_t>(slot)] += run_along;
      }
    }
    // the dips, slice by slice: rows c = J (dX, dY, dTheta) with their variances
    auto& rows = ws.rows;
    rows.clear();
    for (size_t k = 0; k < ws.slot_slice.size(); ++k) {
      const float* cnt = &ws.cnt[k * nb];
      double npix = 0;
      for (int b = 0; b < nb; ++b) npix += cnt[b];
      if (npix < o.min_slice_pixels) continue;
      const int32_t sl = ws.slot_slice[k];
      const bool x_family = sl < n_sx;
      const int32_t line = x_family ? sl / njx + kx0 : (sl - n_sx) / njy + ky0;
      const double lever = ws.lever[k] / npix;
      // the slice's middle in the robot frame (world offset from the robot rotated back), and
      // its line's normal there: (c, -s) for x lines, (s, c) for y lines
      const double wx = x_family ? line * Px - X : lever, wy = x_family ? lever : line * Py - Y;
      const double rx = cd * wx + sd * wy, ry = -sd * wx + cd * wy;
      const double q = x_family ? fp.footprint(rx, ry, cd, -sd) : fp.footprint(rx, ry, sd, cd);
      const double s_dip = std::sqrt(grout_var + kFootprintVariance * q);
      const Dip d = fit_dip(&ws.sum[k * nb], cnt, nb, W, bin, s_dip, 5, ws.bins);
      if (!d.ok) continue;
      rows.push_back({d.c, d.var_c, lever, d.A, d.A * s_dip, x_family});
    }
    if (grout_sign == 0) {
      double sa = 0;
      for (const PhotometricSlice& r : rows) sa += r.A / std::sqrt(r.var);
      grout_sign = sa >= 0 ? 1 : -1;
    }
    rows.erase(std::remove_if(rows.begin(), rows.end(),
                              [&](const PhotometricSlice& r) { return !(r.A * grout_sign > 0); }),
               rows.end());
    drop_deep_dips(rows, grout_sign, o.deep_dip, ws.zs);
    int nx = 0, ny = 0;
    for (const PhotometricSlice& r : rows) (r.x_family ? nx : ny) += 1;
    res.slices_x = nx, res.slices_y = ny;
    for (const bool xf : {true, false}) {
      ws.zs.clear();
      for (const PhotometricSlice& r : rows)
        if (r.x_family == xf) ws.zs.push_back(r.depth * grout_sign);
      if (!ws.zs.empty()) (xf ? res.depth_x : res.depth_y) = 1000 * upper_median(ws.zs);  // gray levels x mm
    }
    if (nx < o.min_slices || ny < o.min_slices)
      return fail("too few grout-line slices (" + std::to_string(nx) + " x, " + std::to_string(ny) + " y)");
    // x line: c = -dX + dTheta lever; y line: c = -dY - dTheta lever
    auto jac = [](const PhotometricSlice& r) {
      return r.x_family ? Eigen::Vector3d(-1, 0, r.lever) : Eigen::Vector3d(0, -1, -r.lever);
    };
    auto& rw = ws.weight;
    auto& z = ws.z;
    rw.assign(rows.size(), 1.0);
    z.resize(rows.size());
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    double scale = 1;
    for (int k = 0; k < 6; ++k) {
      normal.setZero();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < rows.size(); ++i) {
        const Eigen::Vector3d J = jac(rows[i]);
        const double w = rw[i] / rows[i].var;
        normal += w * J * J.transpose();
        rhs += (w * rows[i].c) * J;
      }
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(normal);
      if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return fail("degenerate slice geometry");
      step = ldlt.solve(rhs);
      for (size_t i = 0; i < rows.size(); ++i)
        z[i] = std::abs(rows[i].c - jac(rows[i]).dot(step)) / std::sqrt(rows[i].var);
      ws.zs = z;
      // the robust scale of the normalized residuals: at least 1, the dips' own noise
      scale = std::max(1.0, 1.4826 * upper_median(ws.zs));
      for (size_t i = 0; i < rows.size(); ++i) {
        const double u = z[i] / (kTukey * scale);
        rw[i] = u < 1 ? (1 - u * u) * (1 - u * u) : 0;
      }
    }
    double kept = 0, all = 0;
    for (size_t i = 0; i < rows.size(); ++i) kept += rw[i] / rows[i].var, all += 1 / rows[i].var;
    res.weight_used = all > 0 ? kept / all : 0;
    if (!step.allFinite()) return fail("no finite solution");
    pose.x += step(0), pose.y += step(1), pose.theta += step(2);
    const Eigen::Matrix3d C = normal.inverse() * (scale * scale);
    res.uncertainty.x = std::sqrt(C(0, 0));
    res.uncertainty.y = std::sqrt(C(1, 1));
    res.uncertainty.theta = std::sqrt(C(2, 2));
    res.uncertainty.xy = C(0, 1) / (res.uncertainty.x * res.uncertainty.y);
    res.uncertainty.xtheta = C(0, 2) / (res.uncertainty.x * res.uncertainty.theta);
    res.uncertainty.ytheta = C(1, 2) / (res.uncertainty.y * res.uncertainty.theta);
    res.uncertainty.drop_degenerate_correlations();
    // Another round re-bins the pixels around the moved lines, worth it only when they moved a
    // sizeable part of the window somewhere in view (the dips were fitted where they are; what
    // a round changes is which pixels each profile holds).
    const double moved = std::max(std::abs(pose.x - binned_at.x), std::abs(pose.y - binned_at.y)) +
                         std::abs(pose.theta - binned_at.theta) * max_range;
    res.rounds = round + 1;
    if (moved < tile_length(kRebinShift, tile_side(grid))) break;
  }
  res.shift = {pose.x - start.x, pose.y - start.y, pose.theta - start.theta};
  if (std::max(std::abs(res.shift.x), std::abs(res.shift.y)) > o.window)
    return fail("moved further than the window from the edge fit");
  res.ok = true;
  res.uncertainty.photometric = true;
  res.pose = {pose.x, pose.y, wrap_angle(pose.theta)};
  res.time_ms = ms_since(t0);
  return res;
}

}  // namespace tileloc
