#include "tileloc/calib/picks.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <limits>
#include <numeric>

#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/order_stats.hpp"

namespace tileloc {
namespace {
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
}  // namespace

namespace fs = std::filesystem;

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

namespace {
// The grouping's working state: which picks are one floor point, per snapshot, and the pick
// pixels after each snapshot's alignment with the points' medians.
struct Grouping {
  std::vector<std::vector<size_t>> members;  // per point: pick indices
  std::vector<int> point_of;                 // per pick: point index
  std::map<std::string, int> snap_index;
  std::vector<std::vector<size_t>> snap_picks;
  std::vector<cv::Point2d> aligned, med;
  std::vector<std::vector<double>> dist;     // per point, per member: aligned distance to the median
};

// Clusters floor positions (first-come centres, in x-then-y order) and indexes the snapshots.
Grouping cluster_picks(const std::vector<Pick>& picks, double merge_distance, PointSet& ps) {
  Grouping g;
  std::vector<size_t> order(picks.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return picks[a].x != picks[b].x ? picks[a].x < picks[b].x : picks[a].y < picks[b].y;
  });
  std::vector<Vec2> centres;
  for (size_t idx : order) {
    const Pick& p = picks[idx];
    size_t k = 0;
    for (; k < centres.size(); ++k)
      if (std::hypot(centres[k].x - p.x, centres[k].y - p.y) <= merge_distance) break;
    if (k == centres.size()) {
      centres.push_back({p.x, p.y});
      g.members.emplace_back();
    }
    g.members[k].push_back(idx);
  }
  for (const Pick& p : picks) g.snap_index.emplace(p.snapshot, 0);
  int k = 0;
  for (auto& [name, i] : g.snap_index) {
    i = k++;
    SnapshotStats st;
    st.snapshot = name;
    ps.snapshot_stats.push_back(st);
  }
  ps.snapshots = static_cast<int>(g.snap_index.size());
  g.point_of.assign(picks.size(), -1);
  for (size_t m = 0; m < g.members.size(); ++m)
    for (size_t i : g.members[m]) g.point_of[i] = static_cast<int>(m);
  g.snap_picks.resize(ps.snapshots);
  for (size_t i = 0; i < picks.size(); ++i) g.snap_picks[g.snap_index[picks[i].snapshot]].push_back(i);
  g.aligned.resize(picks.size());
  for (size_t i = 0; i < picks.size(); ++i) g.aligned[i] = {picks[i].u, picks[i].v};
  g.med.resize(g.members.size());
  return g;
}

void compute_medians(Grouping& g) {
  for (size_t k = 0; k < g.members.size(); ++k) {
    std::vector<double> us, vs;
    for (size_t i : g.members[k]) {
      us.push_back(g.aligned[i].x);
      vs.push_back(g.aligned[i].y);
    }
    g.med[k] = {median(us), median(vs)};
  }
}

// Raw shifts of each snapshot, then (with outlier rejection on and 3+ snapshots) two rounds of
// aligning each snapshot to the medians by an image homography.
void align_snapshots(const std::vector<Pick>& picks, const GroupOptions& opt, Grouping& g, PointSet& ps) {
  compute_medians(g);
  for (int s = 0; s < ps.snapshots; ++s) {
    SnapshotStats& st = ps.snapshot_stats[s];
    st.picks = static_cast<int>(g.snap_picks[s].size());
    double ss = 0;
    for (size_t i : g.snap_picks[s]) {
      const cv::Point2d m = g.med[g.point_of[i]];
      ss += (picks[i].u - m.x) * (picks[i].u - m.x) + (picks[i].v - m.y) * (picks[i].v - m.y);
    }
    st.shift_rms = st.picks ? std::sqrt(ss / st.picks) : 0.0;
  }
  if (opt.outliers.sigma <= 0 || ps.snapshots < 3) return;
  for (int pass = 0; pass < 2; ++pass) {
    for (int s = 0; s < ps.snapshots; ++s) {
      std::vector<cv::Point2d> a, b;
      for (size_t i : g.snap_picks[s])
        if (g.members[g.point_of[i]].size() >= 3) {
          a.push_back({picks[i].u, picks[i].v});
          b.push_back(g.med[g.point_of[i]]);
        }
      if (a.size() < 8) continue;
      cv::Matx33d H;
      if (!robust_image_homography(a, b, H)) continue;
      ps.snapshot_stats[s].aligned = true;
      for (size_t i : g.snap_picks[s]) g.aligned[i] = apply_h(H, {picks[i].u, picks[i].v});
    }
    compute_medians(g);
  }
}

// Aligned distances to the medians, the pooled robust s.d. and each snapshot's residual RMS.
void measure_spread(const std::vector<Pick>& picks, Grouping& g, PointSet& ps) {
  g.dist.assign(g.members.size(), {});
  std::vector<double> pooled;
  for (size_t k = 0; k < g.members.size(); ++k) {
    for (size_t i : g.members[k])
      g.dist[k].push_back(std::hypot(g.aligned[i].x - g.med[k].x, g.aligned[i].y - g.med[k].y));
    if (g.members[k].size() >= 3) {
      const double corr = std::sqrt(double(g.members[k].size()) / double(g.members[k].size() - 1));
      for (double d : g.dist[k]) pooled.push_back(d * corr);
    }
  }
  std::vector<double> ss(ps.snapshots, 0.0);
  for (size_t k = 0; k < g.members.size(); ++k)
    for (size_t m = 0; m < g.members[k].size(); ++m)
      ss[g.snap_index[picks[g.members[k][m]].snapshot]] += g.dist[k][m] * g.dist[k][m];
  for (int s = 0; s < ps.snapshots; ++s)
    ps.snapshot_stats[s].residual_rms = ps.snapshot_stats[s].picks ? std::sqrt(ss[s] / ps.snapshot_stats[s].picks) : 0.0;
  ps.pooled_sd = pooled.empty() ? 0.0 : median(pooled) / kRayleighMedian;
}

// Point k: its picks within the rejection threshold, their mean and sample s.d.
CalibPoint make_point(const std::vector<Pick>& picks, const GroupOptions& opt, Grouping& g, size_t k, PointSet& ps) {
  CalibPoint cp;
  cp.median_u = g.med[k].x;
  cp.median_v = g.med[k].y;
  const auto& members = g.members[k];
  double thr = std::numeric_limits<double>::infinity();
  if (opt.outliers.sigma > 0 && members.size() >= 3) {
    const double corr = std::sqrt(double(members.size()) / double(members.size() - 1));
    const double own = corr * median(g.dist[k]) / kRayleighMedian;
    thr = std::max(opt.outliers.sigma * std::max(own, ps.pooled_sd), opt.outliers.min_px);
  }
  double sx = 0, sy = 0;
  for (size_t m = 0; m < members.size(); ++m) {
    const Pick& p = picks[members[m]];
    sx += p.x;
    sy += p.y;
    if (g.dist[k][m] > thr) {
      ps.rejected.push_back({p, g.dist[k][m], thr});
      ++ps.snapshot_stats[g.snap_index[p.snapshot]].rejected;
      ++cp.n_rejected;
      continue;
    }
    cp.us.push_back(p.u);
    cp.vs.push_back(p.v);
    cp.snapshots.push_back(p.snapshot);
  }
  cp.x = sx / double(members.size());
  cp.y = sy / double(members.size());
  cp.n = static_cast<int>(cp.us.size());
  if (cp.n == 0) return cp;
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
  return cp;
}
}  // namespace

PointSet group_picks(const std::vector<Pick>& picks, const GroupOptions& opt) {
  PointSet ps;
  Grouping g = cluster_picks(picks, opt.merge_distance, ps);
  align_snapshots(picks, opt, g, ps);
  measure_spread(picks, g, ps);
  for (size_t k = 0; k < g.members.size(); ++k) {
    CalibPoint cp = make_point(picks, opt, g, k, ps);
    if (cp.n > 0) ps.points.push_back(std::move(cp));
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

}  // namespace tileloc
