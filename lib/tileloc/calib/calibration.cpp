#include "tileloc/calib/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/order_stats.hpp"

namespace tileloc {
namespace fs = std::filesystem;
namespace {
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr double kRayleighMedian = 1.1774100225154747;  // median of a Rayleigh(1) = sqrt(2 ln 2)

cv::Point2d apply_h(const cv::Matx33d& H, cv::Point2d p) {
  const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

// Homography a -> b by DLT on Hartley-normalized points.
bool dlt_image_homography(const std::vector<cv::Point2d>& a, const std::vector<cv::Point2d>& b, cv::Matx33d& H) {
  const int n = static_cast<int>(a.size());
  if (n < 4) return false;
  auto norm = [](const std::vector<cv::Point2d>& p) {
    cv::Point2d m(0, 0);
    for (const auto& q : p) m += q;
    m *= 1.0 / p.size();
    double d = 0;
    for (const auto& q : p) d += std::hypot(q.x - m.x, q.y - m.y);
    d = std::max(d / p.size(), 1e-9);
    const double s = std::sqrt(2.0) / d;
    return cv::Matx33d(s, 0, -s * m.x, 0, s, -s * m.y, 0, 0, 1);
  };
  const cv::Matx33d Ta = norm(a), Tb = norm(b);
  Eigen::MatrixXd A(2 * n, 9);
  for (int i = 0; i < n; ++i) {
    const cv::Point2d p = apply_h(Ta, a[i]), q = apply_h(Tb, b[i]);
    const double x = p.x, y = p.y, u = q.x, v = q.y;
    A.row(2 * i) << -x, -y, -1, 0, 0, 0, u * x, u * y, u;
    A.row(2 * i + 1) << 0, 0, 0, -x, -y, -1, v * x, v * y, v;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  const cv::Matx33d Hn(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
  H = Tb.inv() * Hn * Ta;
  if (std::abs(H(2, 2)) < 1e-15) return false;
  H *= 1.0 / H(2, 2);
  return true;
}

// Two passes: fit, drop residuals over max(3 x robust s.d., 1 px), refit.
bool robust_image_homography(const std::vector<cv::Point2d>& a, const std::vector<cv::Point2d>& b, cv::Matx33d& H) {
  if (!dlt_image_homography(a, b, H)) return false;
  std::vector<double> r;
  for (size_t i = 0; i < a.size(); ++i) {
    const cv::Point2d p = apply_h(H, a[i]);
    r.push_back(std::hypot(p.x - b[i].x, p.y - b[i].y));
  }
  const double thr = std::max(3.0 * median(r) / kRayleighMedian, 1.0);
  std::vector<cv::Point2d> a2, b2;
  for (size_t i = 0; i < a.size(); ++i)
    if (r[i] <= thr) {
      a2.push_back(a[i]);
      b2.push_back(b[i]);
    }
  if (a2.size() < 8) return true;
  cv::Matx33d H2;
  if (dlt_image_homography(a2, b2, H2)) H = H2;
  return true;
}

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}
}  // namespace

// ---------------------------------------------------------------- picks

std::vector<Pick> read_picks(const std::string& path, const ReadPicksOptions& opt) {
  auto reader = RecordReader::open(path, opt.root);
  std::vector<Pick> out;
  long skipped = 0;
  std::map<std::string, bool> exists;
  for (;;) {
    Json rec;
    try {
      if (!reader->next(rec)) break;
      const Where& w = reader->where();
      Pick p;
      p.snapshot = require_string(rec, "snapshot", w);
      p.u = require_number(rec, "u", w);
      p.v = require_number(rec, "v", w);
      p.x = require_number(rec, "x", w);
      p.y = require_number(rec, "y", w);
      p.where = w;
      if (opt.check_snapshots) {
        auto it = exists.find(p.snapshot);
        if (it == exists.end()) {
          std::error_code ec;
          it = exists.emplace(p.snapshot, fs::is_regular_file(reader->resolve(p.snapshot), ec)).first;
        }
        if (!it->second)
          throw InputError(w.file, w.line, "snapshot", "snapshot " + reader->resolve(p.snapshot).string() + " does not exist");
      }
      out.push_back(std::move(p));
    } catch (const InputError& e) {
      if (!opt.skip_invalid) throw;
      log_warn(std::string("skipped: ") + e.what());
      ++skipped;
    }
  }
  if (skipped) log_warn(std::to_string(skipped) + " invalid pick record(s) skipped");
  return out;
}

Json pick_to_json(const Pick& p) {
  return Json{{"version", kRecordVersion}, {"snapshot", p.snapshot}, {"u", p.u}, {"v", p.v}, {"x", p.x}, {"y", p.y}};
}

// ---------------------------------------------------------------- grouping

PointSet group_picks(const std::vector<Pick>& picks, const GroupOptions& opt) {
  PointSet ps;
  std::vector<size_t> order(picks.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return picks[a].x != picks[b].x ? picks[a].x < picks[b].x : picks[a].y < picks[b].y;
  });
  // Cluster floor positions (first-come centres).
  std::vector<std::vector<size_t>> members;
  std::vector<Vec2> centres;
  for (size_t idx : order) {
    const Pick& p = picks[idx];
    size_t k = 0;
    for (; k < centres.size(); ++k)
      if (std::hypot(centres[k].x - p.x, centres[k].y - p.y) <= opt.merge_distance) break;
    if (k == centres.size()) {
      centres.push_back({p.x, p.y});
      members.emplace_back();
    }
    members[k].push_back(idx);
  }
  // Snapshots.
  std::map<std::string, int> snap_index;
  for (const Pick& p : picks) snap_index.emplace(p.snapshot, 0);
  {
    int k = 0;
    for (auto& [name, i] : snap_index) {
      i = k++;
      SnapshotStats st;
      st.snapshot = name;
      ps.snapshot_stats.push_back(st);
    }
  }
  ps.snapshots = static_cast<int>(snap_index.size());
  std::vector<int> point_of(picks.size(), -1);
  for (size_t k = 0; k < members.size(); ++k)
    for (size_t i : members[k]) point_of[i] = static_cast<int>(k);
  // Aligned pick positions (start: raw), medians, and per-snapshot homographies, twice.
  std::vector<cv::Point2d> aligned(picks.size());
  for (size_t i = 0; i < picks.size(); ++i) aligned[i] = {picks[i].u, picks[i].v};
  std::vector<cv::Point2d> med(members.size());
  auto compute_medians = [&] {
    for (size_t k = 0; k < members.size(); ++k) {
      std::vector<double> us, vs;
      for (size_t i : members[k]) {
        us.push_back(aligned[i].x);
        vs.push_back(aligned[i].y);
      }
      med[k] = {median(us), median(vs)};
    }
  };
  compute_medians();
  std::vector<std::vector<size_t>> snap_picks(ps.snapshots);
  for (size_t i = 0; i < picks.size(); ++i) snap_picks[snap_index[picks[i].snapshot]].push_back(i);
  for (int s = 0; s < ps.snapshots; ++s) {
    SnapshotStats& st = ps.snapshot_stats[s];
    st.picks = static_cast<int>(snap_picks[s].size());
    double ss = 0;
    for (size_t i : snap_picks[s]) {
      const cv::Point2d m = med[point_of[i]];
      ss += (picks[i].u - m.x) * (picks[i].u - m.x) + (picks[i].v - m.y) * (picks[i].v - m.y);
    }
    st.shift_rms = st.picks ? std::sqrt(ss / st.picks) : 0.0;
  }
  if (opt.outliers.sigma > 0 && ps.snapshots >= 3) {
    for (int pass = 0; pass < 2; ++pass) {
      for (int s = 0; s < ps.snapshots; ++s) {
        std::vector<cv::Point2d> a, b;
        std::vector<size_t> ids;
        for (size_t i : snap_picks[s])
          if (members[point_of[i]].size() >= 3) {
            a.push_back({picks[i].u, picks[i].v});
            b.push_back(med[point_of[i]]);
            ids.push_back(i);
          }
        if (a.size() < 8) continue;
        cv::Matx33d H;
        if (!robust_image_homography(a, b, H)) continue;
        ps.snapshot_stats[s].aligned = true;
        for (size_t i : snap_picks[s]) aligned[i] = apply_h(H, {picks[i].u, picks[i].v});
      }
      compute_medians();
    }
  }
  std::vector<std::vector<double>> dist(members.size());
  std::vector<double> pooled;
  for (size_t k = 0; k < members.size(); ++k) {
    for (size_t i : members[k]) dist[k].push_back(std::hypot(aligned[i].x - med[k].x, aligned[i].y - med[k].y));
    if (members[k].size() >= 3) {
      const double corr = std::sqrt(double(members[k].size()) / double(members[k].size() - 1));
      for (double d : dist[k]) pooled.push_back(d * corr);
    }
  }
  {
    std::vector<double> ss(ps.snapshots, 0.0);
    for (size_t k = 0; k < members.size(); ++k)
      for (size_t m = 0; m < members[k].size(); ++m) ss[snap_index[picks[members[k][m]].snapshot]] += dist[k][m] * dist[k][m];
    for (int s = 0; s < ps.snapshots; ++s)
      ps.snapshot_stats[s].residual_rms = ps.snapshot_stats[s].picks ? std::sqrt(ss[s] / ps.snapshot_stats[s].picks) : 0.0;
  }
  ps.pooled_sd = pooled.empty() ? 0.0 : median(pooled) / kRayleighMedian;
  for (size_t k = 0; k < members.size(); ++k) {
    CalibPoint cp;
    cp.median_u = med[k].x;
    cp.median_v = med[k].y;
    double thr = std::numeric_limits<double>::infinity();
    if (opt.outliers.sigma > 0 && members[k].size() >= 3) {
      const double corr = std::sqrt(double(members[k].size()) / double(members[k].size() - 1));
      const double own = corr * median(dist[k]) / kRayleighMedian;
      thr = std::max(opt.outliers.sigma * std::max(own, ps.pooled_sd), opt.outliers.min_px);
    }
    double sx = 0, sy = 0;
    for (size_t m = 0; m < members[k].size(); ++m) {
      const Pick& p = picks[members[k][m]];
      sx += p.x;
      sy += p.y;
      if (dist[k][m] > thr) {
        ps.rejected.push_back({p, dist[k][m], thr});
        ++ps.snapshot_stats[snap_index[p.snapshot]].rejected;
        ++cp.n_rejected;
        continue;
      }
      cp.us.push_back(p.u);
      cp.vs.push_back(p.v);
      cp.snapshots.push_back(p.snapshot);
    }
    cp.x = sx / double(members[k].size());
    cp.y = sy / double(members[k].size());
    cp.n = static_cast<int>(cp.us.size());
    if (cp.n == 0) continue;
    cp.u = std::accumulate(cp.us.begin(), cp.us.end(), 0.0) / cp.n;
    cp.v = std::accumulate(cp.vs.begin(), cp.vs.end(), 0.0) / cp.n;
    if (cp.n >= 2) {
      double a = 0, b = 0;
      for (int i = 0; i < cp.n; ++i) {
        a += (cp.us[i] - cp.u) * (cp.us[i] - cp.u);
        b += (cp.vs[i] - cp.v) * (cp.vs[i] - cp.v);
      }
      cp.sd_u = std::sqrt(a / (cp.n - 1));
      cp.sd_v = std::sqrt(b / (cp.n - 1));
    }
    ps.points.push_back(std::move(cp));
  }
  std::stable_sort(ps.points.begin(), ps.points.end(), [](const CalibPoint& a, const CalibPoint& b) {
    return a.x != b.x ? a.x < b.x : a.y < b.y;
  });
  return ps;
}

Json points_report(const PointSet& ps) {
  Json pts = Json::array();
  double max_u = 0, max_v = 0;
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  for (const CalibPoint& p : ps.points) {
    pts.push_back(Json{{"x", p.x}, {"y", p.y}, {"n", p.n}, {"rejected", p.n_rejected}, {"u", p.u}, {"v", p.v},
                       {"sd_u", num(p.sd_u)}, {"sd_v", num(p.sd_v)}});
    if (std::isfinite(p.sd_u)) max_u = std::max(max_u, p.sd_u);
    if (std::isfinite(p.sd_v)) max_v = std::max(max_v, p.sd_v);
  }
  Json rej = Json::array();
  for (const RejectedPick& r : ps.rejected)
    rej.push_back(Json{{"file", r.pick.where.file}, {"line", r.pick.where.line}, {"snapshot", r.pick.snapshot},
                       {"x", r.pick.x}, {"y", r.pick.y}, {"u", r.pick.u}, {"v", r.pick.v},
                       {"distance_px", r.distance}, {"threshold_px", r.threshold}});
  Json snaps = Json::array();
  for (const SnapshotStats& s : ps.snapshot_stats)
    snaps.push_back(Json{{"snapshot", s.snapshot}, {"picks", s.picks}, {"rejected", s.rejected}, {"aligned", s.aligned},
                         {"shift_rms_px", s.shift_rms}, {"residual_rms_px", s.residual_rms}});
  return Json{{"snapshots", ps.snapshots}, {"count", ps.points.size()}, {"pooled_sd_px", ps.pooled_sd},
              {"max_sd_u_px", max_u}, {"max_sd_v_px", max_v}, {"rejected", rej}, {"per_snapshot", snaps},
              {"points", pts}};
}

// ---------------------------------------------------------------- planar model

cv::Point2d PlanarModel::distort(cv::Point2d p) const {
  const double x = p.x, y = p.y, r2 = x * x + y * y;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

cv::Point2d PlanarModel::undistort(cv::Point2d xd) const {
  cv::Point2d x = xd;
  for (int it = 0; it < 30; ++it) {
    const cv::Point2d d0 = distort(x);
    const cv::Point2d f = d0 - xd;
    if (f.x * f.x + f.y * f.y < 1e-26) break;
    const double h = 1e-7;
    const cv::Point2d fx = (distort({x.x + h, x.y}) - d0) * (1.0 / h);
    const cv::Point2d fy = (distort({x.x, x.y + h}) - d0) * (1.0 / h);
    const double det = fx.x * fy.y - fy.x * fx.y;
    if (std::abs(det) < 1e-15) break;
    x.x -= (fy.y * f.x - fy.x * f.y) / det;
    x.y -= (-fx.y * f.x + fx.x * f.y) / det;
  }
  return x;
}

bool PlanarModel::floor_to_pixel(Vec2 f, cv::Point2d& uv, double margin) const {
  const double xn = (f.x - mx) / sc, yn = (f.y - my) / sc;
  const double w = H[6] * xn + H[7] * yn + H[8];
  if (w <= 1e-12) return false;
  const cv::Point2d q((H[0] * xn + H[1] * yn + H[2]) / w, (H[3] * xn + H[4] * yn + H[5]) / w);
  const double r2 = q.x * q.x + q.y * q.y;
  if (r2 > r2_max) return false;
  const double dr = 1 + 3 * k1 * r2 + 5 * k2 * r2 * r2 + 7 * k3 * r2 * r2 * r2;
  if (dr <= 0) return false;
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
  if (1 + 3 * k1 * r2 + 5 * k2 * r2 * r2 + 7 * k3 * r2 * r2 * r2 <= 0) return false;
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
void unpack(const Eigen::Matrix<double, kNP, 1>& p, PlanarModel& m) {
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

PlanarModel fit_planar_model(const std::vector<Vec2>& floor, const std::vector<cv::Point2d>& pixels,
                             int image_width, int image_height, const FitOptions& opt, FitReport* report) {
  const int n = static_cast<int>(floor.size());
  const int need = opt.distortion ? 8 : 4;
  if (n < need || pixels.size() != floor.size())
    throw InputError("too few calibration points for the model fit: " + std::to_string(n) + " (need at least " +
                     std::to_string(need) + ")");
  PlanarModel m0;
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
  const double cx0 = 0.5 * (image_width - 1), cy0 = 0.5 * (image_height - 1);
  m0.cx = cx0;
  m0.cy = cy0;
  std::vector<cv::Point2d> fn(n), q(n);
  for (int i = 0; i < n; ++i) {
    fn[i] = {(floor[i].x - m0.mx) / m0.sc, (floor[i].y - m0.my) / m0.sc};
    q[i] = {(pixels[i].x - cx0) / m0.s, (pixels[i].y - cy0) / m0.s};
  }
  if (!dlt_homography(fn, q, m0.H)) throw InputError("calibration points are degenerate (collinear?)");
  // Free parameters.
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
  const int nf = static_cast<int>(idx.size());
  if (2 * n < nf) throw InputError("too few calibration points for the model fit");
  const int nres = 2 * n + (opt.distortion ? 2 : 0);

  auto residuals = [&](const Eigen::Matrix<double, kNP, 1>& p, Eigen::VectorXd& r) {
    PlanarModel m = m0;
    unpack(p, m);
    r.resize(nres);
    for (int i = 0; i < n; ++i) {
      const double xn = fn[i].x, yn = fn[i].y;
      const double w = m.H[6] * xn + m.H[7] * yn + m.H[8];
      const cv::Point2d qq((m.H[0] * xn + m.H[1] * yn + m.H[2]) / w, (m.H[3] * xn + m.H[4] * yn + m.H[5]) / w);
      const cv::Point2d qd = m.distort(qq);
      r[2 * i] = m.s * qd.x + m.cx - pixels[i].x;
      r[2 * i + 1] = m.s * qd.y + m.cy - pixels[i].y;
    }
    if (opt.distortion) {
      r[2 * n] = (m.cx - cx0) / opt.centre_prior_px;
      r[2 * n + 1] = (m.cy - cy0) / opt.centre_prior_px;
    }
  };

  auto run_lm = [&](Eigen::Matrix<double, kNP, 1> p, double& cost, bool& conv) {
    Eigen::VectorXd r;
    residuals(p, r);
    cost = r.squaredNorm();
    double lambda = 1e-3;
    conv = false;
    for (int it = 0; it < 200; ++it) {
      Eigen::MatrixXd J(nres, nf);
      for (int k = 0; k < nf; ++k) {
        Eigen::Matrix<double, kNP, 1> pp = p;
        const double h = 1e-7 * std::max(1.0, std::abs(p[idx[k]]));
        pp[idx[k]] += h;
        Eigen::VectorXd r2;
        residuals(pp, r2);
        J.col(k) = (r2 - r) / h;
      }
      const Eigen::MatrixXd JtJ = J.transpose() * J;
      const Eigen::VectorXd g = J.transpose() * r;
      bool improved = false;
      for (int tries = 0; tries < 12; ++tries) {
        Eigen::MatrixXd A = JtJ;
        for (int k = 0; k < nf; ++k) A(k, k) += lambda * std::max(JtJ(k, k), 1e-12);
        const Eigen::VectorXd dp = A.ldlt().solve(-g);
        Eigen::Matrix<double, kNP, 1> pn = p;
        for (int k = 0; k < nf; ++k) pn[idx[k]] += dp[k];
        Eigen::VectorXd rn;
        residuals(pn, rn);
        const double cn = rn.allFinite() ? rn.squaredNorm() : std::numeric_limits<double>::infinity();
        if (cn < cost) {
          const double rel = (cost - cn) / std::max(cost, 1e-30);
          p = pn;
          r = rn;
          cost = cn;
          lambda = std::max(lambda * 0.3, 1e-12);
          improved = true;
          if (rel < 1e-12 || dp.norm() < 1e-12) conv = true;
          break;
        }
        lambda *= 10;
      }
      if (!improved || conv) {
        conv = true;
        break;
      }
    }
    return p;
  };

  Eigen::Matrix<double, kNP, 1> p0;
  p0.setZero();
  for (int i = 0; i < 8; ++i) p0[i] = m0.H[i];
  p0[8] = cx0;
  p0[9] = cy0;
  double best = std::numeric_limits<double>::infinity();
  Eigen::Matrix<double, kNP, 1> pbest = p0;
  bool conv_best = false;
  const std::vector<double> starts = opt.distortion ? std::vector<double>{0.0, -0.15, -0.3, 0.15} : std::vector<double>{0.0};
  for (double k1 : starts) {
    Eigen::Matrix<double, kNP, 1> p = p0;
    if (opt.distortion) {
      // Re-fit the homography on points undistorted with this k1 guess.
      PlanarModel mk = m0;
      mk.k1 = k1;
      std::vector<cv::Point2d> qu(n);
      for (int i = 0; i < n; ++i) qu[i] = mk.undistort(q[i]);
      std::array<double, 9> Hk;
      if (!dlt_homography(fn, qu, Hk)) continue;
      for (int i = 0; i < 8; ++i) p[i] = Hk[i];
      p[10] = k1;
    }
    double cost;
    bool conv;
    p = run_lm(p, cost, conv);
    if (std::isfinite(cost) && cost < best) {
      best = cost;
      pbest = p;
      conv_best = conv;
    }
  }
  if (!std::isfinite(best)) throw InputError("the calibration model fit failed");
  PlanarModel m = m0;
  unpack(pbest, m);
  // Usable radius: a little past the outermost point, and never past the fold of the polynomial.
  double r2max = 0;
  for (int i = 0; i < n; ++i) {
    const double xn = fn[i].x, yn = fn[i].y, w = m.H[6] * xn + m.H[7] * yn + m.H[8];
    const double a = (m.H[0] * xn + m.H[1] * yn + m.H[2]) / w, b = (m.H[3] * xn + m.H[4] * yn + m.H[5]) / w;
    r2max = std::max(r2max, a * a + b * b);
  }
  m.r2_max = r2max * 1.3 * 1.3;
  for (double r2 = 1e-4; r2 < m.r2_max; r2 += 1e-3)
    if (1 + 3 * m.k1 * r2 + 5 * m.k2 * r2 * r2 + 7 * m.k3 * r2 * r2 * r2 <= 0.05) {
      m.r2_max = r2;
      break;
    }
  if (report) {
    Eigen::VectorXd r;
    residuals(pbest, r);
    report->points = n;
    report->converged = conv_best;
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
  const PlanGeometry& plan = opt.plan;
  cv::Mat filled(t.image_height, t.image_width, CV_8U, cv::Scalar(0));
  for (const auto& [ij, k00] : lattice) {
    auto f10 = lattice.find({ij.first + 1, ij.second});
    auto f01 = lattice.find({ij.first, ij.second + 1});
    auto f11 = lattice.find({ij.first + 1, ij.second + 1});
    if (f10 == lattice.end() || f01 == lattice.end() || f11 == lattice.end()) continue;
    ++res.quads;
    const CalibPoint &a = pts[k00], &b = pts[f10->second], &c = pts[f01->second], &d = pts[f11->second];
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

// ---------------------------------------------------------------- errors

ErrorStats error_stats(std::vector<double> v) {
  ErrorStats s;
  s.n = static_cast<long>(v.size());
  if (v.empty()) return s;
  double sum = 0, ss = 0;
  for (double e : v) {
    sum += e;
    ss += e * e;
    s.max = std::max(s.max, e);
  }
  s.mean = sum / s.n;
  s.rms = std::sqrt(ss / s.n);
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.95 * v.size())) - 1);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  s.p95 = v[k];
  return s;
}

Json ErrorStats::to_json() const { return Json{{"n", n}, {"mean", mean}, {"rms", rms}, {"p95", p95}, {"max", max}}; }

Json TableError::to_json() const {
  return Json{{"plan_to_image_px", plan_px.to_json()},
              {"image_to_floor_mm", image_mm.to_json()},
              {"plan_cells", {{"valid_truth", plan_valid_truth}, {"valid_table", plan_valid_table},
                              {"valid_both", plan_valid_both}, {"table_only", plan_only_table}}},
              {"image_pixels_valid_both", image_valid_both}};
}

TableError compare_tables(const CalibTable& t, const CalibTable& truth) {
  if (t.plan_to_image.size() != truth.plan_to_image.size() || std::abs(t.plan.x_min - truth.plan.x_min) > 1e-9 ||
      std::abs(t.plan.y_max - truth.plan.y_max) > 1e-9 || std::abs(t.plan.cell - truth.plan.cell) > 1e-12)
    throw InputError("the calibration and the truth have different plan-view geometries");
  truth.check_image_size(t.image_width, t.image_height, "calibration");
  TableError e;
  e.plan_error.create(t.plan_to_image.size(), CV_32F);
  std::vector<double> pe, me;
  for (int r = 0; r < t.plan_to_image.rows; ++r) {
    const auto* a = t.plan_to_image.ptr<cv::Vec2f>(r);
    const auto* b = truth.plan_to_image.ptr<cv::Vec2f>(r);
    float* o = e.plan_error.ptr<float>(r);
    for (int c = 0; c < t.plan_to_image.cols; ++c) {
      const bool va = std::isfinite(a[c][0]), vb = std::isfinite(b[c][0]);
      e.plan_valid_table += va;
      e.plan_valid_truth += vb;
      e.plan_only_table += va && !vb;
      o[c] = kNaNf;
      if (va && vb) {
        ++e.plan_valid_both;
        const double d = std::hypot(a[c][0] - b[c][0], a[c][1] - b[c][1]);
        o[c] = static_cast<float>(d);
        pe.push_back(d);
      }
    }
  }
  for (int v = 0; v < t.image_to_floor.rows; ++v) {
    const auto* a = t.image_to_floor.ptr<cv::Vec2f>(v);
    const auto* b = truth.image_to_floor.ptr<cv::Vec2f>(v);
    for (int u = 0; u < t.image_to_floor.cols; ++u)
      if (std::isfinite(a[u][0]) && std::isfinite(b[u][0])) {
        ++e.image_valid_both;
        me.push_back(1000.0 * std::hypot(a[u][0] - b[u][0], a[u][1] - b[u][1]));
      }
  }
  e.plan_px = error_stats(std::move(pe));
  e.image_mm = error_stats(std::move(me));
  return e;
}

bool table_floor_to_pixel(const CalibTable& t, Vec2 f, cv::Point2d& uv) {
  const double fc = t.plan.x_col(f.x), fr = t.plan.y_row(f.y);
  const int c0 = static_cast<int>(std::floor(fc)), r0 = static_cast<int>(std::floor(fr));
  if (c0 < 0 || r0 < 0 || c0 + 1 >= t.plan_to_image.cols || r0 + 1 >= t.plan_to_image.rows) {
    // On the outer half cell: nearest cell.
    const int c = static_cast<int>(std::lround(fc)), r = static_cast<int>(std::lround(fr));
    if (c < 0 || r < 0 || c >= t.plan_to_image.cols || r >= t.plan_to_image.rows) return false;
    const cv::Vec2f p = t.plan_to_image.at<cv::Vec2f>(r, c);
    if (!std::isfinite(p[0])) return false;
    uv = {p[0], p[1]};
    return true;
  }
  const double a = fc - c0, b = fr - r0;
  const cv::Vec2f p00 = t.plan_to_image.at<cv::Vec2f>(r0, c0), p01 = t.plan_to_image.at<cv::Vec2f>(r0, c0 + 1);
  const cv::Vec2f p10 = t.plan_to_image.at<cv::Vec2f>(r0 + 1, c0), p11 = t.plan_to_image.at<cv::Vec2f>(r0 + 1, c0 + 1);
  if (!std::isfinite(p00[0]) || !std::isfinite(p01[0]) || !std::isfinite(p10[0]) || !std::isfinite(p11[0])) return false;
  uv.x = (1 - a) * (1 - b) * p00[0] + a * (1 - b) * p01[0] + (1 - a) * b * p10[0] + a * b * p11[0];
  uv.y = (1 - a) * (1 - b) * p00[1] + a * (1 - b) * p01[1] + (1 - a) * b * p10[1] + a * b * p11[1];
  return true;
}

// ---------------------------------------------------------------- pictures

namespace {
void draw_colorbar(cv::Mat& img, cv::Rect box, double vmax, const std::string& unit) {
  for (int y = 0; y < box.height; ++y) {
    cv::Mat g(1, 1, CV_8U, cv::Scalar(255 - 255 * y / std::max(1, box.height - 1)));
    cv::Mat col;
    cv::applyColorMap(g, col, cv::COLORMAP_JET);
    cv::line(img, {box.x, box.y + y}, {box.x + box.width - 1, box.y + y}, col.at<cv::Vec3b>(0, 0));
  }
  cv::rectangle(img, box, cv::Scalar(0, 0, 0));
  cv::putText(img, fmt("%.2f", vmax) + " " + unit, {box.x + box.width + 4, box.y + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "0", {box.x + box.width + 4, box.y + box.height}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
}
cv::Vec3b jet(double t) {
  cv::Mat g(1, 1, CV_8U, cv::Scalar(std::clamp(static_cast<int>(std::lround(255 * t)), 0, 255)));
  cv::Mat col;
  cv::applyColorMap(g, col, cv::COLORMAP_JET);
  return col.at<cv::Vec3b>(0, 0);
}
}  // namespace

cv::Mat render_sd_heatmap(const PointSet& ps, const PlanGeometry& plan) {
  // Extent: the plan area and all points, padded; forward (x) to the right, left (y) up.
  double x0 = plan.x_min, x1 = plan.x_max, y0 = plan.y_min, y1 = plan.y_max;
  for (const CalibPoint& p : ps.points) {
    x0 = std::min(x0, p.x - 0.1);
    x1 = std::max(x1, p.x + 0.1);
    y0 = std::min(y0, p.y - 0.1);
    y1 = std::max(y1, p.y + 0.1);
  }
  const double scale = 360.0 / (y1 - y0);  // picture px per metre
  const int pw = static_cast<int>(std::lround((x1 - x0) * scale)), ph = 360;
  const int margin = 30, bar = 90;
  cv::Mat img(ph + 2 * margin, 2 * (pw + bar) + margin, CV_8UC3, cv::Scalar(255, 255, 255));
  double vmax = 0;
  for (const CalibPoint& p : ps.points) {
    if (std::isfinite(p.sd_u)) vmax = std::max(vmax, p.sd_u);
    if (std::isfinite(p.sd_v)) vmax = std::max(vmax, p.sd_v);
  }
  if (vmax <= 0) vmax = 1;
  for (int panel = 0; panel < 2; ++panel) {
    const int ox = margin + panel * (pw + bar), oy = margin;
    auto at = [&](double x, double y) {
      return cv::Point(ox + static_cast<int>(std::lround((x - x0) * scale)), oy + static_cast<int>(std::lround((y1 - y) * scale)));
    };
    cv::rectangle(img, {ox, oy, pw, ph}, cv::Scalar(235, 235, 235), cv::FILLED);
    cv::rectangle(img, at(plan.x_min, plan.y_max), at(plan.x_max, plan.y_min), cv::Scalar(160, 160, 160), 1);
    cv::rectangle(img, {ox, oy, pw, ph}, cv::Scalar(0, 0, 0));
    cv::putText(img, panel == 0 ? "s.d. of u (columns) [px]" : "s.d. of v (rows) [px]", {ox, oy - 10},
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "robot x (forward) ->", {ox + pw - 150, oy + ph + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const int rad = std::max(3, static_cast<int>(std::lround(0.05 * scale)));
    for (const CalibPoint& p : ps.points) {
      const double sd = panel == 0 ? p.sd_u : p.sd_v;
      const cv::Point c = at(p.x, p.y);
      if (!std::isfinite(sd)) {
        cv::circle(img, c, rad, cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
        continue;
      }
      cv::circle(img, c, rad, jet(sd / vmax), cv::FILLED, cv::LINE_AA);
      cv::circle(img, c, rad, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    draw_colorbar(img, {ox + pw + 10, oy, 14, ph}, vmax, "px");
  }
  return img;
}

cv::Mat render_error_map(const cv::Mat& err, const PlanGeometry& plan, const std::string& title) {
  (void)plan;
  double vmax = 0;
  for (int r = 0; r < err.rows; ++r)
    for (int c = 0; c < err.cols; ++c) {
      const float e = err.at<float>(r, c);
      if (std::isfinite(e)) vmax = std::max(vmax, static_cast<double>(e));
    }
  if (vmax <= 0) vmax = 1;
  const int margin = 30, bar = 90;
  cv::Mat img(err.rows + 2 * margin, err.cols + margin + bar, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat g(err.size(), CV_8U), mask(err.size(), CV_8U);
  for (int r = 0; r < err.rows; ++r)
    for (int c = 0; c < err.cols; ++c) {
      const float e = err.at<float>(r, c);
      mask.at<uchar>(r, c) = std::isfinite(e) ? 255 : 0;
      g.at<uchar>(r, c) = std::isfinite(e) ? cv::saturate_cast<uchar>(255.0 * e / vmax) : 0;
    }
  cv::Mat col;
  cv::applyColorMap(g, col, cv::COLORMAP_JET);
  col.setTo(cv::Scalar(90, 90, 90), ~mask);
  col.copyTo(img(cv::Rect(margin, margin, err.cols, err.rows)));
  cv::putText(img, title, {margin, margin - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  draw_colorbar(img, {margin + err.cols + 10, margin, 14, err.rows}, vmax, "px");
  return img;
}

}  // namespace tileloc
