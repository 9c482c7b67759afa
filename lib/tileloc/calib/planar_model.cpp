#include "tileloc/calib/planar_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "tileloc/calib/least_squares.hpp"
#include "tileloc/core/errors.hpp"

namespace tileloc {
// ---------------------------------------------------------------- planar model

cv::Point2d PlanarModel::distort(cv::Point2d p) const { return lens().distort(p); }
cv::Point2d PlanarModel::undistort(cv::Point2d xd) const { return lens().undistort(xd); }

bool PlanarModel::floor_to_pixel(Vec2 f, cv::Point2d& uv, double margin) const {
  const double xn = (f.x - mx) / sc, yn = (f.y - my) / sc;
  const double w = H[6] * xn + H[7] * yn + H[8];
  if (w <= 1e-12) return false;
  const cv::Point2d q((H[0] * xn + H[1] * yn + H[2]) / w, (H[3] * xn + H[4] * yn + H[5]) / w);
  const double r2 = q.x * q.x + q.y * q.y;
  if (r2 > r2_max) return false;
  if (lens().radial_slope(r2) <= 0) return false;
  const cv::Point2d qd = distort(q);
  uv = {s * qd.x + cx, s * qd.y + cy};
  if (image_width <= 0) return true;
  return uv.x >= -0.5 - margin && uv.y >= -0.5 - margin && uv.x <= image_width - 0.5 + margin &&
         uv.y <= image_height - 0.5 + margin;
}

bool PlanarModel::pixel_to_floor(cv::Point2d uv, Vec2& f) const {
  const cv::Point2d qd((uv.x - cx) / s, (uv.y - cy) / s);
  const cv::Point2d q = undistort(qd);
  const cv::Point2d back = distort(q);
  if (std::hypot(back.x - qd.x, back.y - qd.y) > 1e-7) return false;
  const double r2 = q.x * q.x + q.y * q.y;
  if (r2 > r2_max) return false;
  if (lens().radial_slope(r2) <= 0) return false;
  const cv::Matx33d Hm(H[0], H[1], H[2], H[3], H[4], H[5], H[6], H[7], H[8]);
  const cv::Vec3d X = Hm.inv() * cv::Vec3d(q.x, q.y, 1.0);
  if (X[2] <= 1e-12) return false;
  f = {X[0] / X[2] * sc + mx, X[1] / X[2] * sc + my};
  return true;
}

Json PlanarModel::to_json() const {
  return Json{{"normalize", {{"mx", mx}, {"my", my}, {"scale", sc}}},
              {"H", std::vector<double>(H.begin(), H.end())},
              {"s", s}, {"cx", cx}, {"cy", cy}, {"k1", k1}, {"k2", k2}, {"k3", k3}, {"p1", p1}, {"p2", p2},
              {"r2_max", r2_max}, {"width", image_width}, {"height", image_height}};
}

PlanarModel PlanarModel::from_json(const Json& j) {
  PlanarModel m;
  const Where w{"model", 0};
  m.mx = require_number(j, "normalize.mx", w);
  m.my = require_number(j, "normalize.my", w);
  m.sc = require_number(j, "normalize.scale", w);
  const auto h = require_number_array(j, "H", w);
  if (h.size() != 9) throw InputError("model: H must have 9 numbers");
  std::copy(h.begin(), h.end(), m.H.begin());
  m.s = require_number(j, "s", w);
  m.cx = require_number(j, "cx", w);
  m.cy = require_number(j, "cy", w);
  m.k1 = require_number(j, "k1", w);
  m.k2 = require_number(j, "k2", w);
  m.k3 = require_number(j, "k3", w);
  m.p1 = require_number(j, "p1", w);
  m.p2 = require_number(j, "p2", w);
  m.r2_max = require_number(j, "r2_max", w);
  m.image_width = static_cast<int>(require_int(j, "width", w));
  m.image_height = static_cast<int>(require_int(j, "height", w));
  return m;
}

namespace {
// Parameter vector: h0..h7, cx, cy, k1, k2, p1, p2, k3 (15), with a mask of free entries.
constexpr int kNP = 15;
void unpack(const Eigen::VectorXd& p, PlanarModel& m) {
  for (int i = 0; i < 8; ++i) m.H[i] = p[i];
  m.H[8] = 1.0;
  m.cx = p[8];
  m.cy = p[9];
  m.k1 = p[10];
  m.k2 = p[11];
  m.p1 = p[12];
  m.p2 = p[13];
  m.k3 = p[14];
}

// Homography (DLT, normalized inputs) mapping a -> b; H(2,2) = 1.
bool dlt_homography(const std::vector<cv::Point2d>& a, const std::vector<cv::Point2d>& b, std::array<double, 9>& H) {
  const int n = static_cast<int>(a.size());
  Eigen::MatrixXd A(2 * n, 9);
  for (int i = 0; i < n; ++i) {
    const double x = a[i].x, y = a[i].y, u = b[i].x, v = b[i].y;
    A.row(2 * i) << -x, -y, -1, 0, 0, 0, u * x, u * y, u;
    A.row(2 * i + 1) << 0, 0, 0, -x, -y, -1, v * x, v * y, v;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  Eigen::VectorXd h = svd.matrixV().col(8);
  if (std::abs(h[8]) < 1e-12) return false;
  for (int i = 0; i < 9; ++i) H[i] = h[i] / h[8];
  return true;
}
}  // namespace

namespace {
// The fit's fixed part: normalized floor points, pixels, the starting homography.
struct PlanarProblem {
  PlanarModel m0;
  std::vector<cv::Point2d> fn, q;  // normalized floor; pixel as (p - centre) / s
  const std::vector<cv::Point2d>* pixels = nullptr;
  double cx0 = 0, cy0 = 0;
  FitOptions opt;
  int n = 0;

  void residuals(const Eigen::VectorXd& p, Eigen::VectorXd& r) const {
    PlanarModel m = m0;
    unpack(p, m);
    r.resize(2 * n + (opt.distortion ? 2 : 0));
    for (int i = 0; i < n; ++i) {
      const double xn = fn[i].x, yn = fn[i].y;
      const double w = m.H[6] * xn + m.H[7] * yn + m.H[8];
      const cv::Point2d qq((m.H[0] * xn + m.H[1] * yn + m.H[2]) / w, (m.H[3] * xn + m.H[4] * yn + m.H[5]) / w);
      const cv::Point2d qd = m.distort(qq);
      r[2 * i] = m.s * qd.x + m.cx - (*pixels)[i].x;
      r[2 * i + 1] = m.s * qd.y + m.cy - (*pixels)[i].y;
    }
    if (opt.distortion) {
      r[2 * n] = (m.cx - cx0) / opt.centre_prior_px;
      r[2 * n + 1] = (m.cy - cy0) / opt.centre_prior_px;
    }
  }
};

PlanarProblem planar_problem(const std::vector<Vec2>& floor, const std::vector<cv::Point2d>& pixels, int image_width,
                             int image_height, const FitOptions& opt) {
  PlanarProblem pb;
  const int n = static_cast<int>(floor.size());
  pb.n = n;
  pb.opt = opt;
  pb.pixels = &pixels;
  PlanarModel& m0 = pb.m0;
  m0.image_width = image_width;
  m0.image_height = image_height;
  for (const Vec2& f : floor) {
    m0.mx += f.x / n;
    m0.my += f.y / n;
  }
  double rr = 0;
  for (const Vec2& f : floor) rr += (f.x - m0.mx) * (f.x - m0.mx) + (f.y - m0.my) * (f.y - m0.my);
  m0.sc = std::max(1e-6, std::sqrt(rr / n / 2));
  m0.s = 0.65 * std::max(image_width, 1);
  pb.cx0 = 0.5 * (image_width - 1);
  pb.cy0 = 0.5 * (image_height - 1);
  m0.cx = pb.cx0;
  m0.cy = pb.cy0;
  pb.fn.resize(n);
  pb.q.resize(n);
  for (int i = 0; i < n; ++i) {
    pb.fn[i] = {(floor[i].x - m0.mx) / m0.sc, (floor[i].y - m0.my) / m0.sc};
    pb.q[i] = {(pixels[i].x - pb.cx0) / m0.s, (pixels[i].y - pb.cy0) / m0.s};
  }
  if (!dlt_homography(pb.fn, pb.q, m0.H)) throw InputError("calibration points are degenerate (collinear?)");
  return pb;
}

// Usable radius: a little past the outermost point, and never past the fold of the polynomial.
void set_usable_radius(const PlanarProblem& pb, PlanarModel& m) {
  double r2max = 0;
  for (int i = 0; i < pb.n; ++i) {
    const double xn = pb.fn[i].x, yn = pb.fn[i].y, w = m.H[6] * xn + m.H[7] * yn + m.H[8];
    const double a = (m.H[0] * xn + m.H[1] * yn + m.H[2]) / w, b = (m.H[3] * xn + m.H[4] * yn + m.H[5]) / w;
    r2max = std::max(r2max, a * a + b * b);
  }
  m.r2_max = r2max * 1.3 * 1.3;
  for (double r2 = 1e-4; r2 < m.r2_max; r2 += 1e-3)
    if (m.lens().radial_slope(r2) <= 0.05) {
      m.r2_max = r2;
      break;
    }
}
}  // namespace

PlanarModel fit_planar_model(const std::vector<Vec2>& floor, const std::vector<cv::Point2d>& pixels,
                             int image_width, int image_height, const FitOptions& opt, FitReport* report) {
  const int n = static_cast<int>(floor.size());
  const int need = opt.distortion ? 8 : 4;
  if (n < need || pixels.size() != floor.size())
    throw InputError("too few calibration points for the model fit: " + std::to_string(n) + " (need at least " +
                     std::to_string(need) + ")");
  const PlanarProblem pb = planar_problem(floor, pixels, image_width, image_height, opt);
  std::array<bool, kNP> freep{};
  for (int i = 0; i < 8; ++i) freep[i] = true;
  if (opt.distortion) {
    freep[8] = freep[9] = freep[10] = freep[11] = true;
    if (opt.tangential) freep[12] = freep[13] = true;
    if (opt.k3) freep[14] = true;
  }
  std::vector<int> idx;
  for (int i = 0; i < kNP; ++i)
    if (freep[i]) idx.push_back(i);
  if (2 * n < static_cast<int>(idx.size())) throw InputError("too few calibration points for the model fit");
  const ResidualFn residuals = [&pb](const Eigen::VectorXd& p, Eigen::VectorXd& r) { pb.residuals(p, r); };

  Eigen::VectorXd p0 = Eigen::VectorXd::Zero(kNP);
  for (int i = 0; i < 8; ++i) p0[i] = pb.m0.H[i];
  p0[8] = pb.cx0;
  p0[9] = pb.cy0;
  LmResult best{p0, std::numeric_limits<double>::infinity(), false};
  // Several k1 starts: a strong barrel is out of reach of LM from k1 = 0 on some views.
  const std::vector<double> starts = opt.distortion ? std::vector<double>{0.0, -0.15, -0.3, 0.15} : std::vector<double>{0.0};
  for (double k1 : starts) {
    Eigen::VectorXd p = p0;
    if (opt.distortion) {
      // Re-fit the homography on points undistorted with this k1 guess.
      PlanarModel mk = pb.m0;
      mk.k1 = k1;
      std::vector<cv::Point2d> qu(n);
      for (int i = 0; i < n; ++i) qu[i] = mk.undistort(pb.q[i]);
      std::array<double, 9> Hk;
      if (!dlt_homography(pb.fn, qu, Hk)) continue;
      for (int i = 0; i < 8; ++i) p[i] = Hk[i];
      p[10] = k1;
    }
    const LmResult r = levenberg_marquardt(residuals, p, idx);
    if (std::isfinite(r.cost) && r.cost < best.cost) best = r;
  }
  if (!std::isfinite(best.cost)) throw InputError("the calibration model fit failed");
  PlanarModel m = pb.m0;
  unpack(best.p, m);
  set_usable_radius(pb, m);
  if (report) {
    Eigen::VectorXd r;
    residuals(best.p, r);
    report->points = n;
    report->converged = best.converged;
    report->residuals.assign(n, 0.0);
    double ss = 0, mx = 0;
    for (int i = 0; i < n; ++i) {
      const double e = std::hypot(r[2 * i], r[2 * i + 1]);
      report->residuals[i] = e;
      ss += e * e;
      mx = std::max(mx, e);
    }
    report->rms_px = std::sqrt(ss / n);
    report->max_px = mx;
  }
  return m;
}

}  // namespace tileloc
