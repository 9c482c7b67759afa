#include "tileloc/match/match.hpp"
#include "tileloc/match/record.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include <Eigen/Dense>
#include <opencv2/core/hal/intrin.hpp>

#include "tileloc/core/errors.hpp"
#include "tileloc/match/pose.hpp"
#include "tileloc/core/stopwatch.hpp"
#include "tileloc/core/tile_lengths.hpp"

namespace tileloc {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Signed distance of a point at line coordinate u from the nearest line of a family at offset r
// and period P (ip = 1 / P): the residual of every fit in this file.
template <class T>
inline T line_residual(T u, T r, T P, T ip) {
  const T d = u - r;
  return d - P * round_fast(d * ip);
}

// line_residual() of the point (x, y) for the x family (lines along the grid's x = const, line
// coordinate x cos t - y sin t) or the y family (x sin t + y cos t) at heading t = (cs, sn).
template <class T>
inline T family_residual(bool x_family, T x, T y, T cs, T sn, T r, T P, T ip) {
  return line_residual(x_family ? x * cs - y * sn : x * sn + y * cs, r, P, ip);
}

struct Refined {
  double theta, rx, ry;
  size_t nx = 0, ny = 0;
  double rms = 0;
  double hx = 0, hy = 0;  // edge-pair model: half-separation of each family's two edges
  double contrast_x = kNaN, contrast_y = kNaN;  // line_evidence(), set on the last pass
  double polarity_x = kNaN, polarity_y = kNaN;  // line_evidence(), set on the last pass
  bool hold_hx = false, hold_hy = false;          // edge-pair model: h held (one-sided family)
  FitUncertainty uncertainty{};  // fit_sigmas(), set on the last pass
  size_t sel_x = 0, sel_all = 0;  // the pass's selected points: x family [0, sel_x), y [sel_x, sel_all)
};

// Each grout line shows as two edges, one on each side of it, and the edges on one side pass the
// thresholds more often than on the other: lens vignetting brightens the side facing the image
// centre, and the plan-view footprint grows with range, so that the far edge's points spread
// wider and more of them fall outside the band. A fit over all points then leans to the
// stronger side: on every tilesim preset the robot came out about 2 mm behind its true position.
// The offset of a family is therefore taken where its two sides carry the same Tukey weight,
// i.e. midway between the weighted centroids of the residuals on either side of the lines: the
// root of g(r) = (mean residual below + mean residual above) / 2.
// Only the offsets: the heading keeps the plain fit, since balancing it as well made it worse on
// the presets (loop: trusted heading error RMS 0.144 -> 0.170 deg). Per line instead of per
// family amplified the weak side of far lines and did worse too. A family whose weaker side has
// under a quarter of the other's weight (one edge hidden) gets the plain Tukey step.
double balanced_offset(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W,
                       size_t begin, size_t end, bool x_family, double theta, double r, double P, double band,
                       double side, std::vector<double>& hist) {
  // With the heading fixed a change of offset shifts every residual alike, so the residuals are
  // binned once (0.1 mm bins, out to 5 mm past the band: the reach of the search; both at a
  // 12 in tile, scaled with the tile's side) and the search runs on the bins.
  const double kBin = tile_length(1e-4, side), kReach = tile_length(0.005, side);
  const double R = band + kReach;
  const int nb = static_cast<int>(std::ceil(2 * R / kBin));
  hist.assign(static_cast<size_t>(nb), 0.0);
  const double c = std::cos(theta), s = std::sin(theta), ip = 1.0 / P, ib = 1.0 / band;
  for (size_t i = begin; i < end; ++i) {
    const double d = family_residual<double>(x_family, X[i], Y[i], c, s, r, P, ip);
    const int j = static_cast<int>(std::floor((d + R) / kBin));
    if (j >= 0 && j < nb) hist[static_cast<size_t>(j)] += W[i];
  }
  auto g = [&](double delta) {
    double sw[2] = {0, 0}, swd[2] = {0, 0};
    for (int j = 0; j < nb; ++j) {
      const double h = hist[static_cast<size_t>(j)];
      if (h == 0) continue;
      const double d = (j + 0.5) * kBin - R - delta;
      if (!(std::abs(d) < band)) continue;
      const double q = 1 - d * ib * d * ib, w = h * q * q;
      const int side = d >= 0;
      sw[side] += w;
      swd[side] += w * d;
    }
    const double a = sw[0], b = sw[1];
    if (a > 0 && b > 0 && std::min(a, b) >= 0.25 * std::max(a, b)) return 0.5 * (swd[0] / a + swd[1] / b);
    return a + b > 0 ? (swd[0] + swd[1]) / (a + b) : 0.0;
  };
  // Secant steps on g(delta) = 0 from the plain fit (delta = 0), unless a step goes against g
  // or much farther than g's own step; within the search's reach.
  double x0 = 0, g0 = g(x0);
  double x1 = std::clamp(g0, -kReach, kReach), g1 = g(x1);
  for (int it = 0; it < 12 && std::abs(g1) >= 1e-6; ++it) {  // 1 um
    const double den = g1 - g0;
    double step = den != 0 ? -g1 * (x1 - x0) / den : g1;
    if (!(step * g1 > 0) || std::abs(step) > 8 * std::abs(g1)) step = g1;
    x0 = x1;
    g0 = g1;
    x1 = std::clamp(x1 + step, -kReach, kReach);
    g1 = g(x1);
  }
  return pos_mod(r + x1, P);
}

// The edge-pair model of a grout line. The edge stage keeps the pixels whose smoothed gradient
// lies between the two thresholds, so each grout line leaves two bands of points, one on each
// side of it, about 8 mm from its centre on the tilesim floors; and often only one of the two
// passes the thresholds along a stretch of the line (the tiles on its two sides differ in
// brightness, vignetting brightens one side). Fitting one line through such points puts the
// line at the middle of whatever is there: a one-sided stretch pulls it by the band's offset.
// Measured on the loop run: the stretches' mean residuals scatter by +-5 to 9 mm, and the
// least-squares heading, iterated from the true pose, converged 0.13 deg away from it.
// The pair model instead scores e = |d| - h for a point at signed distance d from the line,
// h being the family's edge half-separation, fitted along with the grid (five unknowns:
// heading, two offsets, hx, hy). A one-sided stretch then sits at its own edge and pulls
// nothing. On the tilesim presets (all frames within 1/2 in and 0.5 deg of the truth) the
// heading error RMS fell from 0.14 to 0.07 deg on the loop and the straight run, 0.09 to 0.05
// on the static one, and the loop's position error RMS from 3.2 to 2.3 mm.
// A family whose points lie almost all on one side cannot tell its offset from its h; its h is
// then kept at the start value.
//
// Sums of one family's points for the edge-pair normal equations. With sg = sign(d) and
// e = |d| - h, de/d(heading, offset, h) = (-sg uy, -sg, -1) for an x line point and
// (sg ux, -sg, -1) for a y line point (v = uy or ux, the along-line coordinate: the heading's
// lever); sg^2 = 1 collapses the products to the sums S a v^2, S a v, S a sg v, S a, S a sg with
// a = the Newton curvature rho''(e) (or, for the fallback step, the reweighting weight
// rho'(e) / e), and the gradient S w sg v e,
// S w sg e, S w e. With h = 0 and the Tukey band tb = the inlier band, e = |d| and the a-sums
// are the single-line model's (whose J J^T has the same v^2, v and 1 entries).
// One point of the pair model: its residual e = |d| - h from the nearer edge, u2 = (e / tb)^2
// and whether it counts (within the inlier band of the line and within tb of the edge, as 1 or
// 0: branch-free, so that pair_sums' loop stays vectorized). Its Tukey weight is
// in * W * (1 - u2)^2. Every sum of the pair model, the fit's, the sigmas' and the residual's,
// weighs its points through this.
template <class T>
struct PairResidual {
  T e, u2, in;
};
template <class T>
inline PairResidual<T> pair_residual(T d, T h, T band, T itb) {
  const T e = std::abs(d) - h, u2 = e * itb * e * itb;
  return {e, u2, static_cast<T>((std::abs(d) < band) & (u2 < T(1)))};
}

enum class SumWeight { reweight, newton };
struct PairFamilySums {
  double a_vv = 0, a_v = 0, a_sv = 0, a = 0, a_s = 0;
  double g_sve = 0, g_se = 0, g_e = 0;
};

// One pass over a family's points: eight sums, so that they stay in registers (with the Newton
// and the reweighting sums in one loop, fourteen, the loop ran at the speed of a spilled
// accumulator: perf showed one addsd from the stack taking 12% of the matcher).
template <bool x_family, SumWeight weight>
PairFamilySums pair_sums(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W,
                         size_t begin, size_t end, double cs_d, double sn_d, double r_d, double h_d, double P_d,
                         double band_d, double tb) {
  // Single precision, four points per SSE register: the residuals need micrometres out of a few
  // metres (float: 0.3 um), the sums are reduced per lane and added in double.
  const float cs = static_cast<float>(cs_d), sn = static_cast<float>(sn_d), r = static_cast<float>(r_d);
  const float h = static_cast<float>(h_d), P = static_cast<float>(P_d), band = static_cast<float>(band_d);
  const float ip = 1.0f / P, itb = static_cast<float>(1.0 / tb);
  float a_vv = 0, a_v = 0, a_sv = 0, a1 = 0, a_s = 0, g_sve = 0, g_se = 0, g_e = 0;
  const float* xs = X.data();
  const float* ys = Y.data();
  const float* ws = W.data();
#pragma omp simd reduction(+ : a_vv, a_v, a_sv, a1, a_s, g_sve, g_se, g_e)
  for (size_t i = begin; i < end; ++i) {
    const float x = xs[i], y = ys[i];
    const float ux = x * cs - y * sn, uy = x * sn + y * cs;
    const float d = line_residual(x_family ? ux : uy, r, P, ip);
    const float v = x_family ? uy : ux;  // the along-line coordinate (the heading's lever)
    const float sg = std::copysign(1.0f, d);
    const auto [e, u2, in] = pair_residual(d, h, band, itb);
    const float q = 1 - u2;
    const float w = in * ws[i] * q * q;
    const float c = weight == SumWeight::newton ? in * ws[i] * q * (1 - 5 * u2) : w;
    const float csg = c * sg, wsg = w * sg;
    a_vv += c * v * v;
    a_v += c * v;
    a_sv += csg * v;
    a1 += c;
    a_s += csg;
    g_sve += wsg * v * e;
    g_se += wsg * e;
    g_e += w * e;
  }
  PairFamilySums S;
  S.a_vv = a_vv, S.a_v = a_v, S.a_sv = a_sv, S.a = a1, S.a_s = a_s;
  S.g_sve = g_sve, S.g_se = g_se, S.g_e = g_e;
  return S;
}

// The start of a pass, per family: Tukey weights over the band on d, their sum, their sum
// times sign(d) (the balance of the two sides) and times |d| (the start value of h).
struct PairStart {
  double w = 0, w_s = 0, w_abs = 0;
};

template <bool x_family>
PairStart pair_start(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W,
                     size_t begin, size_t end, double cs_d, double sn_d, double r_d, double P_d, double band_d) {
  // Single precision, branch-free, as pair_sums.
  const float cs = static_cast<float>(cs_d), sn = static_cast<float>(sn_d), r = static_cast<float>(r_d);
  const float P = static_cast<float>(P_d), ip = 1.0f / P, band = static_cast<float>(band_d), ib = 1.0f / band;
  const float* xs = X.data();
  const float* ys = Y.data();
  const float* ws = W.data();
  float sw = 0, sw_s = 0, sw_abs = 0;
#pragma omp simd reduction(+ : sw, sw_s, sw_abs)
  for (size_t i = begin; i < end; ++i) {
    const float d = family_residual<float>(x_family, xs[i], ys[i], cs, sn, r, P, ip);
    const float wi = ws[i], q = 1 - d * ib * d * ib, w = std::abs(d) < band ? wi * q * q : 0.0f;
    sw += w;
    sw_s += std::copysign(w, d);
    sw_abs += w * std::abs(d);
  }
  PairStart S;
  S.w = sw, S.w_s = sw_s, S.w_abs = sw_abs;
  return S;
}

// The fitted pair model, per family: the Tukey weight of e = |d| - h, the weighted squared
// residual (for residual_rms) and the count of points in the band.
struct PairFit {
  double w = 0, we2 = 0;
  size_t n = 0;
};

template <bool x_family>
PairFit pair_fit(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W, size_t begin,
                 size_t end, double cs_d, double sn_d, double r_d, double h_d, double P_d, double band_d, double tb) {
  const float cs = static_cast<float>(cs_d), sn = static_cast<float>(sn_d), r = static_cast<float>(r_d);
  const float h = static_cast<float>(h_d), P = static_cast<float>(P_d), ip = 1.0f / P;
  const float band = static_cast<float>(band_d), itb = static_cast<float>(1.0 / tb);
  const float* xs = X.data();
  const float* ys = Y.data();
  const float* ws = W.data();
  float sw = 0, swe2 = 0, n = 0;  // n: a count in float, exact below 2^24
#pragma omp simd reduction(+ : sw, swe2, n)
  for (size_t i = begin; i < end; ++i) {
    const float d = family_residual<float>(x_family, xs[i], ys[i], cs, sn, r, P, ip);
    const auto [e, u2, in] = pair_residual(d, h, band, itb);
    const float wi = ws[i], q = 1 - u2, w = in * wi * q * q;
    sw += w;
    swe2 += w * e * e;
    n += wi > 0 ? in : 0.0f;
  }
  PairFit S;
  S.w = sw, S.we2 = swe2, S.n = static_cast<size_t>(n);
  return S;
}

// The edge-pair iterations on the inliers selected by refine_grid (x family [0, n_x), y family
// [n_x, n_all)). Returns false when the system is degenerate (the caller then keeps the
// single-line fit). The steps converge only linearly, about 0.6 per step on the tilesim frames
// (points near a line's centre change sides as the line moves, a kink the Newton curvature
// does not see), so most passes use all refine_iterations steps. Tried: holding each point's
// side after a few steps (then Newton converges in a step or two, but to a worse fit: loop
// heading 0.086-0.126 deg against 0.073), tapering the weight of the points near the centre,
// a curvature term for the kink, and over-relaxed steps; none converged faster to the same fit.
// With 6 steps instead of 10 a frame whose coarse heading was 1.2 deg off ended 0.58 deg off.
bool refine_pair(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W, size_t n_x,
                 size_t n_all, const MatchOptions& o, Refined& res) {
  const double Px = o.grid.period_x, Py = o.grid.period_y;
  const double band = o.inlier_band, tb = o.pair_band;
  // Start value of h: the Tukey-weighted mean distance from the line. A family with more than
  // 90% of that weight on one side of its lines cannot tell its offset from its h: its h is held
  // (identity row, no step) for the pass.
  bool hold[2];
  {
    const double cs = std::cos(res.theta), sn = std::sin(res.theta);
    const PairStart A = pair_start<true>(X, Y, W, 0, n_x, cs, sn, res.rx, Px, band);
    const PairStart B = pair_start<false>(X, Y, W, n_x, n_all, cs, sn, res.ry, Py, band);
    if (!(A.w > 0) || !(B.w > 0)) return false;
    res.hx = A.w_abs / A.w;
    res.hy = B.w_abs / B.w;
    hold[0] = std::abs(A.w_s) > 0.8 * A.w;
    hold[1] = std::abs(B.w_s) > 0.8 * B.w;
    res.hold_hx = hold[0];
    res.hold_hy = hold[1];
  }
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  // Unknowns (heading, rx, ry, hx, hy). x family: J = (-sg uy, -sg, -1) on (0, 1, 3);
  // y family: J = (sg ux, -sg, -1) on (0, 2, 4).
  auto system = [&](const PairFamilySums& A, const PairFamilySums& B, Mat5& m, Vec5& b) {
    m.setZero();
    m(0, 0) = A.a_vv + B.a_vv;
    m(0, 1) = A.a_v;    // (-sg uy)(-sg) = uy
    m(0, 3) = A.a_sv;   // (-sg uy)(-1) = sg uy
    m(0, 2) = -B.a_v;   // (sg ux)(-sg) = -ux
    m(0, 4) = -B.a_sv;  // (sg ux)(-1) = -sg ux
    m(1, 1) = A.a;
    m(1, 3) = A.a_s;
    m(3, 3) = A.a;
    m(2, 2) = B.a;
    m(2, 4) = B.a_s;
    m(4, 4) = B.a;
    m = m.selfadjointView<Eigen::Upper>();
    b << A.g_sve - B.g_sve, A.g_se, B.g_se, A.g_e, B.g_e;
    for (int f = 0; f < 2; ++f)
      if (hold[f]) {
        m.row(3 + f).setZero();
        m.col(3 + f).setZero();
        m(3 + f, 3 + f) = 1;
        b(3 + f) = 0;
      }
  };
  auto solve = [](const Mat5& m, const Vec5& b, Vec5& step) {
    const Eigen::LDLT<Mat5> ldlt(m);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
    const auto D = ldlt.vectorD();
    if (!(D.minCoeff() > 1e-12 * D.maxCoeff())) return false;
    step = ldlt.solve(b);
    return step.allFinite();
  };
  // A Newton step longer than this (the heading weighed over a 1 m lever arm) is not trusted;
  // the reweighting step is taken instead. The pass starts from a converged single-line fit,
  // so its steps are a fraction of a millimetre.
  const double kMaxNewtonStep = tile_length(0.005, tile_side(o.grid));  // m at a 12 in tile
  Mat5 m;
  Vec5 b, step;
  for (int it = 0; it < o.refine_iterations; ++it) {
    const double cs = std::cos(res.theta), sn = std::sin(res.theta);
    system(pair_sums<true, SumWeight::newton>(X, Y, W, 0, n_x, cs, sn, res.rx, res.hx, Px, band, tb),
           pair_sums<false, SumWeight::newton>(X, Y, W, n_x, n_all, cs, sn, res.ry, res.hy, Py, band, tb), m, b);
    if (!solve(m, b, step) || step.cwiseAbs().sum() > kMaxNewtonStep) {
      system(pair_sums<true, SumWeight::reweight>(X, Y, W, 0, n_x, cs, sn, res.rx, res.hx, Px, band, tb),
             pair_sums<false, SumWeight::reweight>(X, Y, W, n_x, n_all, cs, sn, res.ry, res.hy, Py, band, tb), m,
             b);
      if (!solve(m, b, step)) return false;
    }
    res.theta += step(0);
    res.rx = pos_mod(res.rx + step(1), Px);
    res.ry = pos_mod(res.ry + step(2), Py);
    res.hx += step(3);
    res.hy += step(4);
    if (!(res.hx > 0) || !(res.hy > 0) || res.hx > band || res.hy > band) return false;
    if (step.cwiseAbs().maxCoeff() < 1e-6) break;  // 0.00006 deg, 1 um
  }
  const double cs = std::cos(res.theta), sn = std::sin(res.theta);
  const PairFit A = pair_fit<true>(X, Y, W, 0, n_x, cs, sn, res.rx, res.hx, Px, band, tb);
  const PairFit B = pair_fit<false>(X, Y, W, n_x, n_all, cs, sn, res.ry, res.hy, Py, band, tb);
  res.nx = A.n;
  res.ny = B.n;
  res.rms = A.w + B.w > 0 ? std::sqrt((A.we2 + B.we2) / (A.w + B.w)) : 0;
  return A.n >= 10 && B.n >= 10;
}

// One family's sums for the single-line normal equations, with v the along-line coordinate
// (the heading's lever) and d the residual: S w v^2, S w v, S w and the same with the Newton
// curvature c, the gradient S w v d, S w d, and S w d^2. Single precision, four points per SSE
// register, as pair_sums.
struct SingleSums {
  double w_vv = 0, w_v = 0, w = 0, c_vv = 0, c_v = 0, c = 0, g_v = 0, g = 0, ss = 0;
  size_t n = 0;
};

template <bool x_family>
SingleSums single_sums(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W,
                       size_t begin, size_t end, double cs_d, double sn_d, double r_d, double P_d, double band_d) {
  const float cs = static_cast<float>(cs_d), sn = static_cast<float>(sn_d), r = static_cast<float>(r_d);
  const float P = static_cast<float>(P_d), ip = 1.0f / P, band = static_cast<float>(band_d), ib = 1.0f / band;
  float w_vv = 0, w_v = 0, w1 = 0, c_vv = 0, c_v = 0, c1 = 0, g_v = 0, g = 0, ss = 0;
  int n = 0;
  const float* xs = X.data();
  const float* ys = Y.data();
  const float* ws = W.data();
#pragma omp simd reduction(+ : w_vv, w_v, w1, c_vv, c_v, c1, g_v, g, ss, n)
  for (size_t i = begin; i < end; ++i) {
    const float x = xs[i], y = ys[i];
    const float ux = x * cs - y * sn, uy = x * sn + y * cs;
    const float d = line_residual(x_family ? ux : uy, r, P, ip);
    const float v = x_family ? uy : ux;
    const float u2 = d * ib * d * ib, q = 1 - u2;
    const float in = static_cast<float>(std::abs(d) < band);
    const float w = in * ws[i] * q * q;
    const float c = in * ws[i] * q * (1 - 5 * u2);
    n += w > 0;
    w_vv += w * v * v;
    w_v += w * v;
    w1 += w;
    c_vv += c * v * v;
    c_v += c * v;
    c1 += c;
    g_v += w * v * d;
    g += w * d;
    ss += w * d * d;
  }
  SingleSums S;
  S.w_vv = w_vv, S.w_v = w_v, S.w = w1, S.c_vv = c_vv, S.c_v = c_v, S.c = c1;
  S.g_v = g_v, S.g = g, S.ss = ss;
  S.n = static_cast<size_t>(n);
  return S;
}

// Grid-line contrast of one family at the fitted grid (tilecred's third credibility value): the
// density of its points on the fitted edges (within kContrastEdgeZone of |d| = h, of d = 0 for
// the single-line model, h = 0) over the density of the selected points beyond the Tukey band
// (band < |d| < kContrastBackgroundOuter band, which the fit does not use; 1.8 rather than the
// selection band's 2 so that the zone stays inside the selection when the last pass moved the
// grid). 1 when the "lines" are no denser than the clutter around them. Measured on the tilesim
// presets: frames whose grid the sensor noise has all but hidden (noise preset, read noise
// 10-12 DN) and frames whose offset lost to a hump of near-range texture or a wall come out at
// 1.3-1.7, the clean frames at 2-7, while their confidence functions look alike to the RMS and
// MSE credibility.
// Edge polarity of the family, over the same points on the fitted edges: the weighted mean of
// sign(d) sign(g . n), g the point's floor gradient and n the family's normal (S, from the
// selection; 0 = unknown, left out). +1 when every edge point's gradient points away from its
// line's centre (lines darker than the tiles beside them: dark grout), -1 when towards it. The
// edge-pair fit fails in one way the contrast hardly sees: it settles with one of its edges on
// the far edge of the grout line and the other on the tile beyond (a shift of 2h, 16-19 mm),
// where the background is dense enough; that edge's gradients then point the wrong way. Measured
// on the tilesim presets (seeds 1, 4, 5; before correct_by_polarity mended them): every x or y
// error of 12-70 mm had a polarity of -0.36 to -0.22, against 0.45 or more for the frames within
// 1/2 in at their 1st percentile (median 0.8). NaN without gradients or points.
struct LineEvidenceValues {
  double contrast = kNaN, polarity = kNaN;
};
constexpr double kContrastEdgeZone = 0.004;      // m at a 12 in tile: half-width of the zone around each edge
constexpr double kContrastBackgroundOuter = 1.8;  // inlier bands: outer edge of the background zone
template <bool x_family>
LineEvidenceValues line_evidence(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W,
                                 const std::vector<float>& S, size_t begin, size_t end, double cs, double sn, double r,
                                 double h, double P, double band, double side) {
  const double a = tile_length(kContrastEdgeZone, side), outer = kContrastBackgroundOuter * band;
  const bool signs = S.size() >= end;
  // Single precision, branch-free (four points per SSE register), as pair_sums.
  const float csf = static_cast<float>(cs), snf = static_cast<float>(sn), rf = static_cast<float>(r);
  const float Pf = static_cast<float>(P), ipf = 1.0f / Pf, hf = static_cast<float>(h), af = static_cast<float>(a);
  const float bandf = static_cast<float>(band), outerf = static_cast<float>(outer);
  const float* xs = X.data();
  const float* ys = Y.data();
  const float* ws = W.data();
  const float* ss = signs ? S.data() : nullptr;
  // One loop for both cases; with_signs (a compile-time flag) drops the polarity's sums when
  // there are no gradient signs, so the loop never tests the pointer per point.
  auto sums = [&](auto with_signs) {
    constexpr bool kSigns = decltype(with_signs)::value;
    float on_edges = 0, background = 0, agree = 0, signed_weight = 0;
#pragma omp simd reduction(+ : on_edges, background, agree, signed_weight)
    for (size_t i = begin; i < end; ++i) {
      // (the weight loaded for every point: with the load inside the condition GCC kept a branch
      // per point, and the loop ran ten times slower)
      const float ds = family_residual<float>(x_family, xs[i], ys[i], csf, snf, rf, Pf, ipf), d = std::abs(ds);
      const float wi = ws[i], on = std::abs(d - hf) < af ? wi : 0.0f;
      on_edges += on;
      background += d > bandf && d < outerf ? wi : 0.0f;
      if constexpr (kSigns) {
        // the point's gradient sign along the normal (0: unknown) times the side it lies on: +1
        // when its gradient points away from the line's centre
        const float sg = ss[i];
        signed_weight += on * std::abs(sg);
        agree += on * (ds < 0 ? -sg : sg);
      }
    }
    return std::array<float, 4>{on_edges, background, agree, signed_weight};
  };
  const auto [on_edges, background, agree, signed_weight] = signs ? sums(std::true_type{}) : sums(std::false_type{});
  const double edge_width = 2 * (std::min(h, a) + a), background_width = 2 * (outer - band);
  LineEvidenceValues v;
  // an empty background counts as one point's weight: a finite, large contrast
  v.contrast = (on_edges / edge_width) / (std::max<double>(background, 1.0) / background_width);
  if (signed_weight > 0) v.polarity = agree / signed_weight;
  return v;
}

// The spread of the points' pulls for fit_sigmas(): B = S_c g_c g_c^T, g_c the summed pull
// W rho'(e) de/dp of the points of one edge c (one side of one grout line), over the points the
// final fit weighs. Summing per edge before squaring makes the points of an edge one sample: their
// errors are not independent. The edge stage smooths over a few pixels and the plan view samples
// them densely, and a fleck, a tile's own brightness or a stretch that passes the thresholds on
// one side only moves a whole run of them together. Measured on the tilesim presets (seeds 1-5,
// frames within 1/2 in and 0.5 deg): with each point its own sample the errors' RMS was 3 to 11
// times the sigmas' over the runs, with one sample per edge 1 to 5 times; and a scale of sigma^2
// learned on seeds 2 and 3 fitted the errors of seeds 1, 4 and 5 better by 0.24 nats per frame
// (log-likelihood summed over x, y, theta). Clusters of 0.3 m of an edge did as well, of 3 cm
// hardly better than single points.
// Unknowns (heading, rx, ry, hx, hy); J as in fit_sigmas(). Scaled by G / (G - 1) per family,
// G its number of edges, the usual small-sample correction of a clustered covariance.
template <bool x_family>
void add_edge_pulls(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W,
                    size_t begin, size_t end, double cs, double sn, double r, double h, double P, double band,
                    double tb, bool free_h, Eigen::Matrix<double, 5, 5>& B) {
  if (end <= begin) return;
  const double ip = 1.0 / P, itb = 1.0 / tb;
  // line index k = round((u - r) / P); the points' span of (u - r) / P bounds it
  float t_min = std::numeric_limits<float>::infinity(), t_max = -t_min;
  const float csf = static_cast<float>(cs), snf = static_cast<float>(sn), rf = static_cast<float>(r);
  const float ipf = static_cast<float>(ip), Pf = static_cast<float>(P), hf = static_cast<float>(h);
  const float bandf = static_cast<float>(band), itbf = static_cast<float>(itb);
  const float* xs = X.data();
  const float* ys = Y.data();
  const float* ws = W.data();
#pragma omp simd reduction(min : t_min) reduction(max : t_max)
  for (size_t i = begin; i < end; ++i) {
    const float u = x_family ? xs[i] * csf - ys[i] * snf : xs[i] * snf + ys[i] * csf;
    const float t = (u - rf) * ipf;
    t_min = std::min(t_min, t), t_max = std::max(t_max, t);
  }
  const long k_min = std::lround(t_min) - 1, k_max = std::lround(t_max) + 1;
  // per edge (line k, side): the sums of pull * sg * v, pull * sg and pull, pull = W rho'(e), and
  // its number of points; its summed pull vector is (-+ S pull sg v, -S pull sg, -S pull) on
  // (heading, offset, h)
  std::vector<std::array<double, 4>> edges(static_cast<size_t>(2 * (k_max - k_min + 1)), {0.0, 0.0, 0.0, 0.0});
  // In chunks: each point's edge and its terms in single precision in a loop the compiler
  // vectorizes (points outside the band get zero terms), then the sums per edge in double.
  constexpr size_t kChunk = 256;
  alignas(16) int32_t cell[kChunk];
  alignas(16) float t_spv[kChunk], t_sp[kChunk], t_pull[kChunk], t_in[kChunk];
  const int32_t k0 = static_cast<int32_t>(k_min);
  for (size_t base = begin; base < end; base += kChunk) {
    const size_t m = std::min(kChunk, end - base);
#pragma omp simd
    for (size_t j = 0; j < m; ++j) {
      const float x = xs[base + j], y = ys[base + j];
      const float u = x_family ? x * csf - y * snf : x * snf + y * csf;
      const float v = x_family ? x * snf + y * csf : x * csf - y * snf;  // along the line
      const float kf = round_fast((u - rf) * ipf), d = u - rf - Pf * kf;
      const auto [e, u2, in] = pair_residual(d, hf, bandf, itbf);
      const float pull = in * ws[base + j] * (1 - u2) * (1 - u2) * e;
      const int plus = d > 0;
      const float sp = plus ? pull : -pull;
      cell[j] = 2 * (static_cast<int32_t>(kf) - k0) + plus;
      t_spv[j] = sp * v, t_sp[j] = sp, t_pull[j] = pull, t_in[j] = in;
    }
    for (size_t j = 0; j < m; ++j) {
      std::array<double, 4>& c = edges[static_cast<size_t>(cell[j])];
      c[0] += t_spv[j], c[1] += t_sp[j], c[2] += t_pull[j], c[3] += t_in[j];
    }
  }
  // x line point: de/d(heading, rx, hx) = (-sg uy, -sg, -1); y line point (sg ux, -sg, -1)
  const int off = x_family ? 1 : 2, hh = x_family ? 3 : 4;
  Eigen::Matrix<double, 5, 5> Bf = Eigen::Matrix<double, 5, 5>::Zero();
  double G = 0;
  for (const auto& edge : edges) {
    if (edge[3] == 0) continue;
    Eigen::Matrix<double, 5, 1> g = Eigen::Matrix<double, 5, 1>::Zero();
    g(0) = x_family ? -edge[0] : edge[0];
    g(off) = -edge[1];
    if (free_h) g(hh) = -edge[2];
    Bf += g * g.transpose();
    ++G;
  }
  if (G > 1) B += Bf * (G / (G - 1));
}

// Standard errors of the fitted heading and offsets, from the robust (sandwich) covariance of
// the M-estimate: C = H^-1 B H^-1 with H = S W rho''(e) J J^T (the Newton matrix) and B the
// spread of the pulls W rho'(e) J, summed per edge (add_edge_pulls), over the points the final
// fit weighs. Unlike residual_rms, which the Tukey band bounds,
// this grows with clutter inside the band: a uniform scatter of noise points adds to B (they
// pull both ways) but nothing to H on average (Tukey's rho'' integrates to zero over the band),
// exactly as they add nothing to what the fit knows. The errors of different edges are not
// independent either (a heading error moves them all), so the values are still a relative
// measure: tilecred's variance model is learned over them.
// Unknowns (heading, rx, ry, hx, hy); the single-line model has no h (e = d), the pair model
// e = |d| - h with a held h fixed. NaN when H is not positive definite.
void fit_sigmas(const std::vector<float>& X, const std::vector<float>& Y, const std::vector<float>& W, size_t n_x,
                size_t n_all, const MatchOptions& o, Refined& r) {
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  const bool pair = r.hx > 0 && r.hy > 0;
  const double band = o.inlier_band, tb = pair ? o.pair_band : o.inlier_band;
  const double cs = std::cos(r.theta), sn = std::sin(r.theta);
  const double hx = pair ? r.hx : 0, hy = pair ? r.hy : 0, Px = o.grid.period_x, Py = o.grid.period_y;
  const PairFamilySums Hx = pair_sums<true, SumWeight::newton>(X, Y, W, 0, n_x, cs, sn, r.rx, hx, Px, band, tb);
  const PairFamilySums Hy = pair_sums<false, SumWeight::newton>(X, Y, W, n_x, n_all, cs, sn, r.ry, hy, Py, band, tb);
  // Unknowns (heading, rx, ry, hx, hy). x line point: de/d(heading, rx, hx) = (-sg uy, -sg, -1);
  // y line point: de/d(heading, ry, hy) = (sg ux, -sg, -1). Held or absent h: fixed.
  const bool free_hx = pair && !r.hold_hx, free_hy = pair && !r.hold_hy;
  auto matrix = [&](const PairFamilySums& A, const PairFamilySums& C, bool hessian) {
    Mat5 m = Mat5::Zero();
    m(0, 0) = A.a_vv + C.a_vv;
    m(0, 1) = A.a_v;
    m(0, 2) = -C.a_v;
    m(1, 1) = A.a;
    m(2, 2) = C.a;
    if (free_hx) m(0, 3) = A.a_sv, m(1, 3) = A.a_s, m(3, 3) = A.a;
    if (free_hy) m(0, 4) = -C.a_sv, m(2, 4) = C.a_s, m(4, 4) = C.a;
    if (hessian) {
      if (!free_hx) m(3, 3) = 1;
      if (!free_hy) m(4, 4) = 1;
    }
    return Mat5(m.selfadjointView<Eigen::Upper>());
  };
  const Mat5 H = matrix(Hx, Hy, true);
  Mat5 B = Mat5::Zero();
  add_edge_pulls<true>(X, Y, W, 0, n_x, cs, sn, r.rx, hx, Px, band, tb, free_hx, B);
  add_edge_pulls<false>(X, Y, W, n_x, n_all, cs, sn, r.ry, hy, Py, band, tb, free_hy, B);
  const Eigen::LDLT<Mat5> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || !(ldlt.vectorD().minCoeff() > 0)) return;
  const Mat5 Hi = ldlt.solve(Mat5::Identity());
  const Mat5 C = Hi * B * Hi;
  if (!C.allFinite()) return;
  FitUncertainty& u = r.uncertainty;
  u.theta = std::sqrt(std::max(C(0, 0), 0.0));
  u.x = std::sqrt(std::max(C(1, 1), 0.0));
  u.y = std::sqrt(std::max(C(2, 2), 0.0));
  // The offsets are the lines' positions at the robot's origin, extrapolated from points 0.5 to
  // 3.5 m ahead, so they move with the heading: on the straight run the lateral error's
  // correlation with the heading error is -0.9. World x = origin - rx (y likewise), theta = t.
  if (u.theta > 0 && u.x > 0 && u.y > 0) {
    u.xy = C(1, 2) / (u.x * u.y);
    u.xtheta = -C(0, 1) / (u.x * u.theta);
    u.ytheta = -C(0, 2) / (u.y * u.theta);
    u.drop_degenerate_correlations();
  }
}

// Least-squares fit of the rigid grid (heading + offsets) to the points near its lines.
// Residual of an x-line inlier: d = (x cos t - y sin t) - rx - k Px; d/dt = -(x sin t + y cos t).
// Residual of a y-line inlier: d = (x sin t + y cos t) - ry - k Py; d/dt = (x cos t - y sin t).
// The inliers (points within the band of exactly one family) are selected once from the Hough
// estimate; the iterations re-apply the band to them with the current estimate.
Refined fit_grid(const PlanEdges& e, bool weighted, double theta, double rx, double ry, const MatchOptions& o,
                 MatchWorkspace& ws, bool final_pass) {
  const double Px = o.grid.period_x, Py = o.grid.period_y;
  const double ipx = 1.0 / Px, ipy = 1.0 / Py;
  const double band = o.inlier_band;
  const double sel = 2.0 * band;  // selection band: room for the refinement to move
  Refined res{theta, rx, ry};
  auto& X = ws.in_x;
  auto& Y = ws.in_y;
  auto& W = ws.in_w;
  const size_t n = e.points.size();
  // Branch-free selection: x-family inliers fill the arrays from the front, y-family inliers
  // from the back (then moved down behind the x ones).
  X.resize(n), Y.resize(n), W.resize(n);
  // The final pass also keeps, per point, the sign of its gradient along its family's normal
  // (the edge polarity's input; 0 when unknown), from the start heading: within the selection's
  // reach of the fitted one, far from turning a grout edge's gradient across the normal.
  const bool grad = final_pass && e.gradient.size() == n && n > 0;
  auto& G = ws.in_g;
  if (grad) G.resize(n);
  size_t n_x = 0, n_y = 0;
  {
    // In chunks: first the family of every point (bit 0: x only, bit 1: y only) and its gradient
    // signs, four points at a time in single precision (residuals of at most a selection band
    // matter here, float's 0.5 um at 4 m is plenty); then the scalar compaction.
    const double c = std::cos(theta), s = std::sin(theta);
    const float cf = static_cast<float>(c), sf = static_cast<float>(s);
    const float rxf = static_cast<float>(rx), ryf = static_cast<float>(ry);
    const float Pxf = static_cast<float>(Px), Pyf = static_cast<float>(Py);
    const float ipxf = static_cast<float>(ipx), ipyf = static_cast<float>(ipy), sel_f = static_cast<float>(sel);
    const float nxx = cf, nxy = -sf;  // x family normal
    const float nyx = sf, nyy = cf;   // y family normal
    constexpr size_t kChunk = 512;
    alignas(16) uint8_t fam[kChunk];
    alignas(16) float sgx[kChunk], sgy[kChunk];
    const EdgePoint* pts = e.points.data();
    const cv::Vec2f* grads = grad ? e.gradient.data() : nullptr;
    for (size_t base = 0; base < n; base += kChunk) {
      const size_t m = std::min(kChunk, n - base);
      const EdgePoint* pc = pts + base;
      size_t j0 = 0;
#if CV_SIMD128
      {  // the points are (x, y, w) triples: a three-way deinterleaving load (GCC does not
         // vectorize the stride-3 loop below)
        using namespace cv;
        static_assert(sizeof(EdgePoint) == 3 * sizeof(float), "EdgePoint must be three packed floats");
        const v_float32x4 vc = v_setall_f32(cf), vs = v_setall_f32(sf), vrx = v_setall_f32(rxf), vry = v_setall_f32(ryf);
        const v_float32x4 vPx = v_setall_f32(Pxf), vPy = v_setall_f32(Pyf), vipx = v_setall_f32(ipxf);
        const v_float32x4 vipy = v_setall_f32(ipyf), vsel = v_setall_f32(sel_f), magic = v_setall_f32(kRoundMagicF);
        const float* base_f = &pc[0].x;
        for (; j0 + 4 <= m; j0 += 4) {
          v_float32x4 x, y, w;
          v_load_deinterleave(base_f + 3 * j0, x, y, w);
          const v_float32x4 ux = x * vc - y * vs, uy = x * vs + y * vc;
          const v_float32x4 ax = ux - vrx, ay = uy - vry;
          // line_residual with round_fast: (t + 1.5 2^23) - 1.5 2^23 rounds to nearest
          const v_float32x4 dx = ax - vPx * ((ax * vipx + magic) - magic);
          const v_float32x4 dy = ay - vPy * ((ay * vipy + magic) - magic);
          const v_float32x4 inx = v_abs(dx) < vsel, iny = v_abs(dy) < vsel;
          const int bx = v_signmask(inx), by = v_signmask(iny), mx = bx & ~by, my = by & ~bx;
          for (int q = 0; q < 4; ++q) fam[j0 + q] = static_cast<uint8_t>(((mx >> q) & 1) | (((my >> q) & 1) << 1));
        }
      }
#endif
      for (size_t j = j0; j < m; ++j) {
        const float x = pc[j].x, y = pc[j].y;
        const float ux = x * cf - y * sf, uy = x * sf + y * cf;
        const float dx = line_residual(ux, rxf, Pxf, ipxf), dy = line_residual(uy, ryf, Pyf, ipyf);
        const int inx = std::abs(dx) < sel_f, iny = std::abs(dy) < sel_f;
        fam[j] = static_cast<uint8_t>((inx & ~iny & 1) | ((iny & ~inx & 1) << 1));
      }
      if (grad) {
        const cv::Vec2f* gc = grads + base;
        size_t j1 = 0;
#if CV_SIMD128
        {  // (gx, gy) pairs: a two-way deinterleaving load, as above
          using namespace cv;
          const v_float32x4 a = v_setall_f32(nxx), b = v_setall_f32(nxy), c = v_setall_f32(nyx), d = v_setall_f32(nyy);
          const v_float32x4 zero = v_setzero_f32(), one = v_setall_f32(1.0f);
          const float* gf = &gc[0][0];
          for (; j1 + 4 <= m; j1 += 4) {
            v_float32x4 g0, g1;
            v_load_deinterleave(gf + 2 * j1, g0, g1);
            const v_float32x4 gx = g0 * a + g1 * b, gy = g0 * c + g1 * d;
            // sign: +1, -1 or 0 (the masks select 1.0 or nothing)
            v_store(sgx + j1, (v_reinterpret_as_f32(v_reinterpret_as_u32(gx > zero)) & one) -
                                  (v_reinterpret_as_f32(v_reinterpret_as_u32(gx < zero)) & one));
            v_store(sgy + j1, (v_reinterpret_as_f32(v_reinterpret_as_u32(gy > zero)) & one) -
                                  (v_reinterpret_as_f32(v_reinterpret_as_u32(gy < zero)) & one));
          }
        }
#endif
        for (size_t j = j1; j < m; ++j) {
          const float gx = gc[j][0] * nxx + gc[j][1] * nxy, gy = gc[j][0] * nyx + gc[j][1] * nyy;
          sgx[j] = static_cast<float>((gx > 0) - (gx < 0));
          sgy[j] = static_cast<float>((gy > 0) - (gy < 0));
        }
      }
      for (size_t j = 0; j < m; ++j) {
        const EdgePoint& p = pc[j];
        const float w = weighted ? p.w : 1.0f;
        const size_t ix = n_x, iy = n - 1 - n_y;
        X[ix] = p.x, Y[ix] = p.y, W[ix] = w;
        X[iy] = p.x, Y[iy] = p.y, W[iy] = w;  // overwritten by x inliers only when full
        if (grad) G[ix] = sgx[j], G[iy] = sgy[j];
        n_x += fam[j] & 1u;
        n_y += fam[j] >> 1;
      }
    }
    if (grad)
      std::copy(G.begin() + (n - n_y), G.end(), G.begin() + n_x);
    else
      G.clear();
    // y inliers are at [n - n_y, n); move them to [n_x, n_x + n_y).
    std::copy(X.begin() + (n - n_y), X.end(), X.begin() + n_x);
    std::copy(Y.begin() + (n - n_y), Y.end(), Y.begin() + n_x);
    std::copy(W.begin() + (n - n_y), W.end(), W.begin() + n_x);
  }
  const size_t n_all = n_x + n_y;
  res.sel_x = n_x;
  res.sel_all = n_all;
  if (final_pass && o.line_model == LineModel::edge_pair) {
    Refined pr = res;
    if (refine_pair(X, Y, W, n_x, n_all, o, pr)) return pr;
  }
  // Newton steps on the Tukey objective sum W rho(d), with rho' = d (1 - u^2)^2 and
  // rho'' = (1 - u^2)(1 - 5 u^2), u = d / band. The plain reweighted least-squares step (rho''
  // replaced by the weight (1 - u^2)^2) is safe but converges only linearly: on the tilesim
  // frames each step shrank by about 0.8 only, and ten of them left the heading 0.01 deg short.
  // Newton converges in a few steps; where its curvature is not positive (few points near the
  // lines, many near the band's edge) the reweighted step is taken instead.
  for (int it = 0; it < o.refine_iterations; ++it) {
    const double c = std::cos(res.theta), s = std::sin(res.theta);
    // Normal equations for (dtheta, drx, dry): J_x = (-uy, -1, 0), J_y = (ux, 0, -1); A with the
    // reweighting weights, H with the Newton curvatures.
    const SingleSums Sx = single_sums<true>(X, Y, W, 0, n_x, c, s, res.rx, Px, band);
    const SingleSums Sy = single_sums<false>(X, Y, W, n_x, n_all, c, s, res.ry, Py, band);
    // x line point: J = (-uy, -1, 0); y line point: J = (ux, 0, -1) (v = uy resp. ux).
    const double A00 = Sx.w_vv + Sy.w_vv, A01 = Sx.w_v, A02 = -Sy.w_v, A11 = Sx.w, A22 = Sy.w;
    const double H00 = Sx.c_vv + Sy.c_vv, H01 = Sx.c_v, H02 = -Sy.c_v, H11 = Sx.c, H22 = Sy.c;
    const double b0 = Sx.g_v - Sy.g_v, b1 = Sx.g, b2 = Sy.g, ss = Sx.ss + Sy.ss;
    const size_t nx = Sx.n, ny = Sy.n;
    const double sw = A11 + A22;
    res.nx = nx;
    res.ny = ny;
    res.rms = sw > 0 ? std::sqrt(ss / sw) : 0;
    if (nx < 10 || ny < 10) {
      // One family missing: refine the offset of the other only (heading kept).
      if (nx >= 10) res.rx = pos_mod(res.rx + b1 / A11, Px);
      if (ny >= 10) res.ry = pos_mod(res.ry + b2 / A22, Py);
      return res;
    }
    // Solve [M00 M01 M02; M01 M11 0; M02 0 M22] d = b by eliminating d1, d2.
    auto solve = [&](double M00, double M01, double M02, double M11, double M22, double& dt, double& d1,
                     double& d2) {
      if (!(M11 > 0) || !(M22 > 0)) return false;
      const double m00 = M00 - M01 * M01 / M11 - M02 * M02 / M22;
      if (!(m00 > 1e-12)) return false;
      dt = (b0 - M01 * b1 / M11 - M02 * b2 / M22) / m00;
      d1 = (b1 - M01 * dt) / M11;
      d2 = (b2 - M02 * dt) / M22;
      return true;
    };
    double dt = 0, d1 = 0, d2 = 0;
    if (!solve(A00, A01, A02, A11, A22, dt, d1, d2)) return res;
    // Newton only where its curvature is a sizeable part of the reweighting one (a well-posed
    // minimum) and its step is at most a few times as long as the reweighting step: those shrink
    // by about 0.8 each, so their sum is about five steps; a much longer jump would leave the
    // basin the reweighting steps are in. (Comparing the three components one by one rejected
    // sound Newton steps on 10% of the passes, through the coupling of heading and offsets.)
    double nt, n1, n2;
    const double kReach = 8, eps = 1e-6;
    // Step lengths, the heading weighed over a 1 m lever arm.
    auto length = [](double t, double a, double b) { return std::abs(t) + std::abs(a) + std::abs(b); };
    if (H11 > 0.05 * A11 && H22 > 0.05 * A22 && solve(H00, H01, H02, H11, H22, nt, n1, n2) &&
        length(nt, n1, n2) <= kReach * length(dt, d1, d2) + eps) {
      dt = nt;
      d1 = n1;
      d2 = n2;
    }
    res.theta += dt;
    res.rx = pos_mod(res.rx + d1, Px);
    res.ry = pos_mod(res.ry + d2, Py);
    if (std::abs(dt) < 1e-6 && std::abs(d1) < 1e-6 && std::abs(d2) < 1e-6) break;  // 0.00006 deg, 1 um
  }
  if (o.balance_sides && final_pass) {  // single-line model, or the pair model failed
    if (res.nx >= 10) res.rx = balanced_offset(X, Y, W, 0, n_x, true, res.theta, res.rx, Px, band, tile_side(o.grid), ws.side_hist);
    if (res.ny >= 10) res.ry = balanced_offset(X, Y, W, n_x, n_all, false, res.theta, res.ry, Py, band, tile_side(o.grid), ws.side_hist);
  }
  return res;
}

// One refinement pass; the last one also measures the grid-line contrast and edge polarity at its
// result.
Refined refine_grid(const PlanEdges& e, bool weighted, double theta, double rx, double ry, const MatchOptions& o,
                    MatchWorkspace& ws, bool final_pass) {
  Refined r = fit_grid(e, weighted, theta, rx, ry, o, ws, final_pass);
  if (final_pass) {
    const double cs = std::cos(r.theta), sn = std::sin(r.theta), band = o.inlier_band;
    const auto& X = ws.in_x;
    const auto& Y = ws.in_y;
    const auto& W = ws.in_w;
    const LineEvidenceValues vx =
        line_evidence<true>(X, Y, W, ws.in_g, 0, r.sel_x, cs, sn, r.rx, r.hx, o.grid.period_x, band, tile_side(o.grid));
    const LineEvidenceValues vy =
        line_evidence<false>(X, Y, W, ws.in_g, r.sel_x, r.sel_all, cs, sn, r.ry, r.hy, o.grid.period_y, band, tile_side(o.grid));
    r.contrast_x = vx.contrast, r.polarity_x = vx.polarity;
    r.contrast_y = vy.contrast, r.polarity_y = vy.polarity;
    fit_sigmas(X, Y, W, r.sel_x, r.sel_all, o, r);
  }
  return r;
}

// The edge-pair fit's one-edge-off failure, mended: a family whose fitted edges show the
// polarity opposite to the floor's (grout_sign() with tilecred's grout "auto": the sign of the
// two families' sum) sits with one edge on the far side of its grout lines and the other on the tile
// beyond, 2h from the truth. It is refitted (a last pass) from its offset moved by 2h towards
// either side; a refit whose polarity on that family comes out right replaces the fit (the
// better of the two). Frames whose polarities agree pay nothing.
void correct_by_polarity(const PlanEdges& e, const MatchOptions& o, MatchWorkspace& ws, Refined& f) {
  if (!std::isfinite(f.polarity_x) || !std::isfinite(f.polarity_y)) return;
  const double sign = grout_sign(f.polarity_x, f.polarity_y, GroutPolarity::automatic);
  for (const bool x_family : {true, false}) {
    const double p = sign * (x_family ? f.polarity_x : f.polarity_y);
    if (!(p < 0)) continue;
    const double shift = 2 * (x_family ? f.hx : f.hy);
    if (!(shift > 0)) continue;
    Refined best = f;
    double best_p = p;
    for (const double d : {-shift, shift}) {
      const double rx = x_family ? f.rx + d : f.rx, ry = x_family ? f.ry : f.ry + d;
      const Refined c = refine_grid(e, o.weighted, f.theta, pos_mod(rx, o.grid.period_x),
                                    pos_mod(ry, o.grid.period_y), o, ws, true);
      const double cp = sign * (x_family ? c.polarity_x : c.polarity_y);
      if (cp > 0 && cp > best_p) best = c, best_p = cp;
    }
    f = best;
  }
}

ConfidenceFunction offset_function(const ModSpace& ms, int k, double smooth_bins) {
  ConfidenceFunction f;
  f.period = ms.period;
  f.step = ms.r_step();
  f.start = 0.5 * f.step;
  const float* row = ms.row(k);
  f.values.assign(row, row + ms.nr);
  f.values = smooth_cyclic(f.values, smooth_bins);
  return f;
}

}  // namespace

MatchOptions resolve_tile_lengths(const MatchOptions& o) {
  MatchOptions r = o;
  const double side = tile_side(o.grid);
  for (auto [v, at_reference] : {std::pair{&r.smooth, MatchLengths::smooth}, std::pair{&r.inlier_band, MatchLengths::inlier_band},
                                 std::pair{&r.pair_band, MatchLengths::pair_band}})
    if (from_tile(*v)) *v = tile_length(at_reference, side);
  r.photo = resolve_tile_lengths(o.photo, o.grid);
  return r;
}

void validate(const MatchOptions& o_in) {
  auto bad = [](const std::string& m) { throw UsageError(m); };
  if (!(o_in.grid.period_x > 0) || !(o_in.grid.period_y > 0)) bad("--tile: tile periods must be positive");
  const MatchOptions o = resolve_tile_lengths(o_in);
  if (!(o.window > 0) || o.window > deg2rad(45)) bad("--window: must be in (0, 45deg]");
  if (!(o.theta_step > 0) || o.theta_step > o.window) bad("--theta-step: must be in (0, window]");
  if (o.rho_step < 0) bad("--rho-step: must not be negative");
  {
    // What the work costs (tileloc(7), LIMITS): the Hough window and mod space hold headings x
    // rho bins, the rho bins spanning the plan view (a few metres) or a tile period if larger.
    constexpr double kMaxHoughCells = 5e7;  // 200 MB of votes
    const double headings = 2 * o.window / o.theta_step + 1;
    const double rho = o.rho_step > 0 ? o.rho_step : 1e-3;  // 0: the plan cell (about 3 mm)
    const double cells = headings * std::max({5.0, o.grid.period_x, o.grid.period_y}) / rho;
    if (!(cells <= kMaxHoughCells))
      bad("--window, --theta-step, --rho-step: " + std::to_string(static_cast<long long>(std::min(cells, 1e18))) +
          " Hough cells, more than 50000000: take coarser steps or a narrower window");
  }
  if (!(o.alpha >= 0 && o.alpha <= 1)) bad("--alpha: must be in [0, 1]");
  if (o.smooth < 0) bad("--smooth: must not be negative");
  if (!(o.inlier_band > 0)) bad("--inlier-band: must be positive");
  if (!(o.pair_band > 0)) bad("--pair-band: must be positive");
  if (o.refine_iterations < 1) bad("--refine-iterations: must be at least 1");
  if (o.refine_passes < 1 || o.refine_passes > 10) bad("--refine-passes: must be in [1, 10]");
  if (o.hough_stride < 1 || o.hough_stride > 64) bad("--hough-stride: must be in [1, 64]");
  if (!(o.photo_contrast >= 0) || !std::isfinite(o.photo_contrast)) bad("--photo-contrast: must be a non-negative number");
  if (!(o.photo_noise >= 0) || !std::isfinite(o.photo_noise)) bad("--photo-noise: must be a non-negative number");
  if (!(o.photo_polarity >= -1 && o.photo_polarity <= 1)) bad("--photo-polarity: must be in [-1, 1]");
  validate(o.photo, o.grid);
}

std::string to_string(PhotometricMode m) {
  switch (m) {
    case PhotometricMode::off: return "off";
    case PhotometricMode::automatic: return "auto";
    case PhotometricMode::always: return "always";
  }
  return "auto";
}

PhotometricMode parse_photometric_mode(const std::string& name) {
  for (const PhotometricMode m : {PhotometricMode::off, PhotometricMode::automatic, PhotometricMode::always})
    if (name == to_string(m)) return m;
  throw UsageError("--photometric: expected off, auto or always, not '" + name + "'");
}

MatchResult no_result(const Pose2& prior, const std::string& reason) {
  MatchResult r;
  r.ok = false;
  r.reason = reason;
  r.prior = prior;
  r.pose = prior;
  return r;
}

MatchResult match_frame(const PlanEdges& edges_in, const Pose2& prior, const MatchOptions& o_in, MatchWorkspace* ws_in) {
  const auto t0 = Clock::now();
  const MatchOptions o = resolve_tile_lengths(o_in);
  MatchWorkspace local;
  MatchWorkspace& ws = ws_in ? *ws_in : local;
  MatchResult r;
  r.prior = prior;
  r.pose = prior;

  const PlanEdges* edges = &edges_in;
  const PlanGeometry& plan = edges->plan;
  quantize_points(*edges, o.weighted, ws.pts);
  r.points = ws.pts.size();
  if (r.points < o.min_points) {
    MatchResult nr = no_result(prior, r.points == 0 ? "no edge points" : "too few edge points (" + std::to_string(r.points) + ")");
    nr.points = r.points;
    nr.time.total = ms_since(t0);
    return nr;
  }

  // Heading bins theta_k = theta_0 + k * step around the prior, on a lattice of whole steps rather
  // than at the prior itself: the coarse heading is the sub-bin peak of a flat-topped function,
  // and bins laid from the prior moved it, and with it the offsets' row and the refinement's
  // inliers, with wherever the prior fell inside a bin: five priors 0.03-1.47 deg off gave the
  // same frame headings up to 0.06 deg apart on the tilesim noise preset (seed 6), 0.016 on the
  // lattice (the rest: the window's rows that the band normalization sees).
  const int half = std::max(1, static_cast<int>(std::lround(o.window / o.theta_step)));
  const int nk = 2 * half + 1;
  const double step = o.theta_step;
  const double theta0 = (std::round(prior.theta / step) - half) * step;
  const double cell = o.rho_step > 0 ? o.rho_step : plan.cell;
  const double Px = o.grid.period_x, Py = o.grid.period_y;
  const int nrx = bins_per_period(Px, cell), nry = bins_per_period(Py, cell);

  const auto th = Clock::now();
  const bool strided = o.hough_stride > 1;
  if (strided) subsample(ws.pts, o.hough_stride, ws.sub);
  const HoughPoints& hp = strided ? ws.sub : ws.pts;
  hough_window(hp, HoughSpec{-theta0, -step, nk, Px / nrx}, ws.hx);
  hough_window(hp, HoughSpec{0.5 * kPi - theta0, -step, nk, Py / nry}, ws.hy);
  r.time.hough = ms_since(th);

  const auto tm = Clock::now();
  fold_modspace(ws.hx, Px, nrx, o.alpha, ws.mx);
  fold_modspace(ws.hy, Py, nry, o.alpha, ws.my);
  const std::vector<double> cx = heading_confidence(ws.mx, o.smooth / (Px / nrx));
  const std::vector<double> cy = heading_confidence(ws.my, o.smooth / (Py / nry));
  std::vector<double> cc(nk);
  for (int k = 0; k < nk; ++k) cc[k] = cx[k] + cy[k];
  const size_t kbest = argmax(cc);
  const double kf = parabolic_peak(cc, kbest, false);
  const double theta_c = theta0 + kf * step;
  r.theta_coarse = theta_c;

  r.has_conf = true;
  r.conf_theta.start = theta0;
  r.conf_theta.step = step;
  r.conf_theta.period = 0;
  r.conf_theta.values = cc;
  const int k = static_cast<int>(kbest);
  if (strided) {
    // The offset functions from all points at the chosen heading (band maxima of that row).
    const double theta_k = theta0 + k * step;
    const auto t1 = Clock::now();
    hough_window(ws.pts, HoughSpec{-theta_k, -step, 1, Px / nrx}, ws.hx1);
    hough_window(ws.pts, HoughSpec{0.5 * kPi - theta_k, -step, 1, Py / nry}, ws.hy1);
    r.time.hough += ms_since(t1);
    fold_modspace(ws.hx1, Px, nrx, o.alpha, ws.mx1);
    fold_modspace(ws.hy1, Py, nry, o.alpha, ws.my1);
    r.conf_x = offset_function(ws.mx1, 0, o.smooth / (Px / nrx));
    r.conf_y = offset_function(ws.my1, 0, o.smooth / (Py / nry));
  } else {
    r.conf_x = offset_function(ws.mx, k, o.smooth / (Px / nrx));
    r.conf_y = offset_function(ws.my, k, o.smooth / (Py / nry));
  }
  const size_t jx = argmax(r.conf_x.values), jy = argmax(r.conf_y.values);
  double rx = (parabolic_peak(r.conf_x.values, jx, true) + 0.5) * r.conf_x.step;
  double ry = (parabolic_peak(r.conf_y.values, jy, true) + 0.5) * r.conf_y.step;
  rx = pos_mod(rx, Px);
  ry = pos_mod(ry, Py);
  r.time.modspace = ms_since(tm);

  double theta = theta_c;
  bool refine_failed = false;
  if (o.refine) {
    const auto tr = Clock::now();
    // The inliers of a pass are the points near the previous estimate's lines; a second pass
    // re-selects them around the first fit, which the coarse Hough estimate had biased.
    Refined f = refine_grid(*edges, o.weighted, theta_c, rx, ry, o, ws, o.refine_passes == 1);
    for (int pass = 1; pass < o.refine_passes; ++pass)
      f = refine_grid(*edges, o.weighted, f.theta, f.rx, f.ry, o, ws, pass + 1 == o.refine_passes);
    correct_by_polarity(*edges, o, ws, f);
    r.inliers_x = f.nx;
    r.inliers_y = f.ny;
    r.residual_rms = f.rms;
    r.edge_offset_x = f.hx;
    r.edge_offset_y = f.hy;
    r.contrast_x = f.contrast_x;
    r.polarity_x = f.polarity_x;
    r.polarity_y = f.polarity_y;
    r.contrast_y = f.contrast_y;
    r.uncertainty = f.uncertainty;
    // The least-squares fit and the Hough peak are two readings of the same edges; when the fit
    // runs away from the peak they disagree. The coarse heading alone is only good to about a
    // degree (its peak is flat): on the loop run 7 of 100 coarse headings were 0.4-1.2 deg off
    // and the edge-pair fit brought all of them to within 0.13 deg, so the fit may move up to 15
    // heading bins (5 rejected 6 of those frames).
    constexpr double kMaxHeadingShift = 15;  // heading bins
    if (std::abs(f.theta - theta_c) <= kMaxHeadingShift * step &&
        std::abs(cyclic_diff(f.rx, rx, Px)) <= 2 * o.inlier_band &&
        std::abs(cyclic_diff(f.ry, ry, Py)) <= 2 * o.inlier_band) {
      theta = f.theta;
      rx = f.rx;
      ry = f.ry;
    } else {
      r.flags.push_back("refine_rejected");
      refine_failed = true;
    }
    r.time.refine = ms_since(tr);
  }

  r.offset_x = rx;
  r.offset_y = ry;
  r.pose.theta = wrap_angle(theta);
  r.pose.x = resolve_alias(rx, Px, o.grid.origin_x, prior.x);
  r.pose.y = resolve_alias(ry, Py, o.grid.origin_y, prior.y);
  const double sym = o.grid.square() ? 0.5 * kPi : kPi;
  r.heading = pos_mod(r.pose.theta + 0.5 * sym, sym) - 0.5 * sym;

  r.ok = true;
  if (kbest == 0 || kbest + 1 == static_cast<size_t>(nk)) {
    r.ok = false;
    r.reason = "heading at the edge of the window (prior heading off by more than the window?)";
  }
  if (r.ok && refine_failed) {
    r.ok = false;
    r.reason = "the least-squares refinement left the Hough peak (inconsistent edges)";
  }
  if (std::abs(r.pose.x - prior.x) > 0.45 * Px) r.flags.push_back("x_alias_near_half_tile");
  if (std::abs(r.pose.y - prior.y) > 0.45 * Py) r.flags.push_back("y_alias_near_half_tile");
  if (o.keep_modspace) {
    r.modspace_x = std::make_shared<ModSpace>(ws.mx);
    r.modspace_y = std::make_shared<ModSpace>(ws.my);
  }
  r.time.total = ms_since(t0);
  return r;
}

void refine_match_photometric(MatchResult& m, const cv::Mat& gray, const FloorPixels& floor, const MatchOptions& o,
                              PhotometricWorkspace* ws, bool demosaiced) {
  if (!m.ok || o.photometric == PhotometricMode::off) return;
  // Automatic: only where the edge fit is weakest. Where the grid's edges stand out well from
  // the clutter beside them the edge fit is within about 2 mm and 0.1 deg already, and the
  // refinement would cost about as much as the rest of the frame.
  // Under heavy sensor noise the edges can still stand out while the fit is several millimetres
  // off: the image's noise is the second trigger (about 0.03 ms to measure). A family whose
  // edges disagree with the grout's polarity is the third (MatchOptions::photo_polarity).
  if (o.photometric == PhotometricMode::always) {
    m.photo_trigger = "always";
  } else if (std::min(m.contrast_x, m.contrast_y) < o.photo_contrast) {
    m.photo_trigger = "contrast";
  } else {
    // oriented as tilecred's automatic grout does; NaN without point gradients
    const std::array<double, 3> pol = oriented_polarity(line_evidence_of(m), GroutPolarity::automatic);
    const double weakest = std::min(pol[0], pol[1]);
    if (o.photo_noise > 0) m.image_noise = image_noise(gray, demosaiced);
    if (m.image_noise > o.photo_noise)
      m.photo_trigger = "noise";
    else if (o.photo_polarity > -1 && weakest < o.photo_polarity)
      m.photo_trigger = "polarity";
    else
      return;
  }
  const PhotometricResult p = refine_photometric(gray, floor, o.grid, m.pose, o.photo, ws);
  m.photometric = p;
  m.time.photometric = p.time_ms;
  m.time.total += p.time_ms;
  if (!p.ok) return;
  m.pose = p.pose;
  m.heading += p.shift.theta;
}

}  // namespace tileloc
