#include "tileloc/calib/build.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include <opencv2/imgproc.hpp>

#include "tileloc/core/errors.hpp"

namespace tileloc {
namespace {
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}
}  // namespace

// ---------------------------------------------------------------- building the table

const char* method_name(CalibMethod m) { return m == CalibMethod::bilinear ? "bilinear" : "model"; }
CalibMethod parse_method(const std::string& s) {
  if (s == "bilinear") return CalibMethod::bilinear;
  if (s == "model") return CalibMethod::model;
  throw UsageError("unknown method '" + s + "' (expected bilinear or model)");
}

namespace {
void fill_nan(cv::Mat& m) { m.setTo(cv::Scalar(kNaNf, kNaNf)); }

bool in_plan(const PlanGeometry& plan, Vec2 f) {
  return f.x >= plan.x_min && f.x < plan.x_max && f.y > plan.y_min && f.y <= plan.y_max;
}

void build_model_table(const PointSet& ps, const BuildOptions& opt, BuildResult& res) {
  std::vector<Vec2> fl;
  std::vector<cv::Point2d> px;
  for (const CalibPoint& p : ps.points) {
    fl.push_back({p.x, p.y});
    px.push_back({p.u, p.v});
  }
  PlanarModel m = fit_planar_model(fl, px, opt.image_width, opt.image_height, opt.fit, &res.fit);
  CalibTable& t = res.table;
  const PlanGeometry& plan = opt.plan;
  // Validity: within `extrapolate` of the convex hull of the points (plan raster mask).
  std::vector<cv::Point> cells;
  for (const Vec2& f : fl)
    cells.emplace_back(static_cast<int>(std::lround(plan.x_col(f.x))), static_cast<int>(std::lround(plan.y_row(f.y))));
  std::vector<cv::Point> hull;
  cv::convexHull(cells, hull);
  cv::Mat outside(plan.rows(), plan.cols(), CV_8U, cv::Scalar(255));
  cv::fillConvexPoly(outside, hull, cv::Scalar(0));
  cv::Mat dist;
  if (cv::countNonZero(outside) == outside.rows * outside.cols)
    dist = cv::Mat(outside.size(), CV_32F, cv::Scalar(1e9));
  else
    cv::distanceTransform(outside, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const float lim = static_cast<float>(opt.extrapolate / plan.cell);
  for (int r = 0; r < plan.rows(); ++r) {
    auto* row = t.plan_to_image.ptr<cv::Vec2f>(r);
    const float* d = dist.ptr<float>(r);
    for (int c = 0; c < plan.cols(); ++c) {
      cv::Point2d uv;
      if (d[c] <= lim && m.floor_to_pixel({plan.col_x(c), plan.row_y(r)}, uv))
        row[c] = cv::Vec2f(static_cast<float>(uv.x), static_cast<float>(uv.y));
    }
  }
  const cv::Matx33d Hinv = cv::Matx33d(m.H[0], m.H[1], m.H[2], m.H[3], m.H[4], m.H[5], m.H[6], m.H[7], m.H[8]).inv();
  for (int v = 0; v < t.image_height; ++v) {
    auto* row = t.image_to_floor.ptr<cv::Vec2f>(v);
    for (int u = 0; u < t.image_width; ++u) {
      const cv::Point2d qd((u - m.cx) / m.s, (v - m.cy) / m.s);
      const cv::Point2d q = m.undistort(qd);
      const cv::Point2d back = m.distort(q);
      if (std::hypot(back.x - qd.x, back.y - qd.y) > 1e-7) continue;
      const double r2 = q.x * q.x + q.y * q.y;
      if (r2 > m.r2_max) continue;
      const cv::Vec3d X = Hinv * cv::Vec3d(q.x, q.y, 1.0);
      if (X[2] <= 1e-12) continue;
      const Vec2 f{X[0] / X[2] * m.sc + m.mx, X[1] / X[2] * m.sc + m.my};
      if (!in_plan(plan, f)) continue;
      const int c = static_cast<int>(std::floor((f.x - plan.x_min) / plan.cell));
      const int rr = static_cast<int>(std::floor((plan.y_max - f.y) / plan.cell));
      if (c < 0 || rr < 0 || c >= plan.cols() || rr >= plan.rows() || dist.at<float>(rr, c) > lim) continue;
      row[u] = cv::Vec2f(static_cast<float>(f.x), static_cast<float>(f.y));
    }
  }
  res.model = m;
  t.meta["model"] = m.to_json();
  t.meta["extrapolate"] = opt.extrapolate;
}

// Fills the table inside one tile-corner quad (a, b along x; c, d the next row along y):
// bilinear floor -> pixel over the plan cells, inverse bilinear over the quad's pixels.
void fill_quad(const CalibPoint& a, const CalibPoint& b, const CalibPoint& c, const CalibPoint& d,
               const PlanGeometry& plan, CalibTable& t, cv::Mat& filled) {
  // s along x (a -> b), t along y (a -> c).
  const double X0 = 0.5 * (a.x + c.x), X1 = 0.5 * (b.x + d.x);
  const double Y0 = 0.5 * (a.y + b.y), Y1 = 0.5 * (c.y + d.y);
  const cv::Point2d P00(a.u, a.v), P10(b.u, b.v), P01(c.u, c.v), P11(d.u, d.v);
  auto bil = [&](double s, double tt) {
    return P00 * ((1 - s) * (1 - tt)) + P10 * (s * (1 - tt)) + P01 * ((1 - s) * tt) + P11 * (s * tt);
  };
  // Plan cells whose centre lies in the floor rectangle.
  const double cxa = plan.x_col(std::min(X0, X1)), cxb = plan.x_col(std::max(X0, X1));
  const double rya = plan.y_row(std::max(Y0, Y1)), ryb = plan.y_row(std::min(Y0, Y1));
  const int c0 = std::max(0, static_cast<int>(std::ceil(cxa - 1e-9)));
  const int c1 = std::min(plan.cols() - 1, static_cast<int>(std::floor(cxb + 1e-9)));
  const int r0 = std::max(0, static_cast<int>(std::ceil(rya - 1e-9)));
  const int r1 = std::min(plan.rows() - 1, static_cast<int>(std::floor(ryb + 1e-9)));
  for (int r = r0; r <= r1; ++r) {
    auto* row = t.plan_to_image.ptr<cv::Vec2f>(r);
    const double tt = (plan.row_y(r) - Y0) / (Y1 - Y0);
    for (int cc = c0; cc <= c1; ++cc) {
      const double s = (plan.col_x(cc) - X0) / (X1 - X0);
      const cv::Point2d uv = bil(s, tt);
      if (uv.x < -0.5 || uv.y < -0.5 || uv.x > t.image_width - 0.5 || uv.y > t.image_height - 0.5) continue;
      row[cc] = cv::Vec2f(static_cast<float>(uv.x), static_cast<float>(uv.y));
    }
  }
  // Inverse bilinear over the quad's pixel bounding box.
  const double umin = std::min({P00.x, P10.x, P01.x, P11.x}), umax = std::max({P00.x, P10.x, P01.x, P11.x});
  const double vmin = std::min({P00.y, P10.y, P01.y, P11.y}), vmax = std::max({P00.y, P10.y, P01.y, P11.y});
  const int u0 = std::max(0, static_cast<int>(std::ceil(umin))), u1 = std::min(t.image_width - 1, static_cast<int>(std::floor(umax)));
  const int v0 = std::max(0, static_cast<int>(std::ceil(vmin))), v1 = std::min(t.image_height - 1, static_cast<int>(std::floor(vmax)));
  for (int v = v0; v <= v1; ++v) {
    auto* row = t.image_to_floor.ptr<cv::Vec2f>(v);
    uchar* fr = filled.ptr<uchar>(v);
    for (int u = u0; u <= u1; ++u) {
      if (fr[u]) continue;
      double s = 0.5, tt = 0.5;
      bool ok = false;
      for (int it = 0; it < 20; ++it) {
        const cv::Point2d e = bil(s, tt) - cv::Point2d(u, v);
        if (e.x * e.x + e.y * e.y < 1e-14) {
          ok = true;
          break;
        }
        const cv::Point2d ds = (P10 - P00) * (1 - tt) + (P11 - P01) * tt;
        const cv::Point2d dt = (P01 - P00) * (1 - s) + (P11 - P10) * s;
        const double det = ds.x * dt.y - dt.x * ds.y;
        if (std::abs(det) < 1e-12) break;
        s -= (dt.y * e.x - dt.x * e.y) / det;
        tt -= (-ds.y * e.x + ds.x * e.y) / det;
        if (std::abs(s) > 10 || std::abs(tt) > 10) break;
      }
      if (!ok) {
        const cv::Point2d e = bil(s, tt) - cv::Point2d(u, v);
        ok = e.x * e.x + e.y * e.y < 1e-8;
      }
      const double eps = 1e-9;
      if (!ok || s < -eps || s > 1 + eps || tt < -eps || tt > 1 + eps) continue;
      const Vec2 f{X0 + s * (X1 - X0), Y0 + tt * (Y1 - Y0)};
      if (!in_plan(plan, f)) continue;
      row[u] = cv::Vec2f(static_cast<float>(f.x), static_cast<float>(f.y));
      fr[u] = 1;
    }
  }
}

void build_bilinear_table(const PointSet& ps, const BuildOptions& opt, BuildResult& res) {
  const double Px = opt.grid.period_x, Py = opt.grid.period_y;
  const auto& pts = ps.points;
  const int n = static_cast<int>(pts.size());
  auto on_grid = [&](const CalibPoint& a, const CalibPoint& p, int& i, int& j) {
    const double fi = (p.x - a.x) / Px, fj = (p.y - a.y) / Py;
    i = static_cast<int>(std::lround(fi));
    j = static_cast<int>(std::lround(fj));
    return std::abs(fi - i) < 0.1 && std::abs(fj - j) < 0.1;
  };
  // Anchor: the point that puts the most points on its grid (first such in sorted order).
  int anchor = -1, best = -1;
  for (int a = 0; a < n; ++a) {
    int cnt = 0, i, j;
    for (int k = 0; k < n; ++k) cnt += on_grid(pts[a], pts[k], i, j);
    if (cnt > best) {
      best = cnt;
      anchor = a;
    }
  }
  std::map<std::pair<int, int>, int> lattice;
  for (int k = 0; k < n && anchor >= 0; ++k) {
    int i, j;
    if (on_grid(pts[anchor], pts[k], i, j))
      lattice.emplace(std::make_pair(i, j), k);
    else
      ++res.off_grid_points;
  }
  CalibTable& t = res.table;
  cv::Mat filled(t.image_height, t.image_width, CV_8U, cv::Scalar(0));
  for (const auto& [ij, k00] : lattice) {
    auto f10 = lattice.find({ij.first + 1, ij.second});
    auto f01 = lattice.find({ij.first, ij.second + 1});
    auto f11 = lattice.find({ij.first + 1, ij.second + 1});
    if (f10 == lattice.end() || f01 == lattice.end() || f11 == lattice.end()) continue;
    ++res.quads;
    fill_quad(pts[k00], pts[f10->second], pts[f01->second], pts[f11->second], opt.plan, t, filled);
  }
  if (res.quads == 0)
    throw InputError("too few points to interpolate: no complete tile-corner quad among " + std::to_string(n) +
                     " points (bilinear needs the four corners of at least one tile, spaced by the tile period)");
  t.meta["quads"] = res.quads;
  t.meta["off_grid_points"] = res.off_grid_points;
}
}  // namespace

BuildResult build_calibration(const PointSet& ps, const BuildOptions& opt_in) {
  BuildOptions opt = opt_in;
  if (opt.image_width <= 0 || opt.image_height <= 0) {
    opt.image_width = 640;
    opt.image_height = 480;
  }
  if (ps.points.empty()) throw InputError("too few points to interpolate: no picks");
  BuildResult res;
  CalibTable& t = res.table;
  t.plan = opt.plan;
  t.image_width = opt.image_width;
  t.image_height = opt.image_height;
  t.plan_to_image.create(opt.plan.rows(), opt.plan.cols(), CV_32FC2);
  t.image_to_floor.create(t.image_height, t.image_width, CV_32FC2);
  fill_nan(t.plan_to_image);
  fill_nan(t.image_to_floor);
  t.meta = Json{{"method", method_name(opt.method)}, {"points", ps.points.size()}, {"snapshots", ps.snapshots},
                {"rejected_picks", ps.rejected.size()}};
  for (const CalibPoint& p : ps.points)
    if (p.u < -0.5 || p.v < -0.5 || p.u > t.image_width - 0.5 || p.v > t.image_height - 0.5)
      throw InputError("picked pixel (" + fmt("%.1f", p.u) + ", " + fmt("%.1f", p.v) + ") of floor point (" +
                       fmt("%.3f", p.x) + ", " + fmt("%.3f", p.y) + ") is outside the " + std::to_string(t.image_width) +
                       "x" + std::to_string(t.image_height) + " image");
  if (opt.method == CalibMethod::model)
    build_model_table(ps, opt, res);
  else
    build_bilinear_table(ps, opt, res);
  if (opt.method == CalibMethod::model) {
    t.meta["fit"] = Json{{"rms_px", res.fit.rms_px}, {"max_px", res.fit.max_px}, {"converged", res.fit.converged}};
  }
  return res;
}

}  // namespace tileloc
