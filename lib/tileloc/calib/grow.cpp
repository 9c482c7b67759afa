// tilecalib detect's growth: points accepted nearest first, the model refitted as they come.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "tileloc/calib/detect.hpp"
#include "tileloc/core/errors.hpp"

namespace tileloc {
namespace {
std::string f3(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

// Robust planar-model fit to the found points: a homography below 12 points, with distortion
// from 12; three rounds dropping residuals over max(limit, 3 x RMS); then every found point over
// `limit` is dropped (counted in *dropped).
std::optional<PlanarModel> refit(std::vector<DetectedPoint>& pts, int w, int h, double limit, FitReport* report,
                                 int* dropped) {
  std::vector<size_t> use;
  for (size_t i = 0; i < pts.size(); ++i)
    if (pts[i].found) use.push_back(i);
  for (int round = 0; round < 3; ++round) {
    if (use.size() < 4) return std::nullopt;
    std::vector<Vec2> fl;
    std::vector<cv::Point2d> px;
    for (size_t i : use) {
      fl.push_back(pts[i].floor);
      px.push_back(pts[i].uv);
    }
    FitOptions fo;
    fo.distortion = use.size() >= 12;
    PlanarModel m;
    FitReport rep;
    try {
      m = fit_planar_model(fl, px, w, h, fo, &rep);
    } catch (const InputError&) {
      return std::nullopt;
    }
    if (!fo.distortion) m.r2_max = 1e9;
    const double lim = std::max(limit, 3.0 * rep.rms_px);
    std::vector<size_t> keep;
    for (size_t k = 0; k < use.size(); ++k)
      if (rep.residuals[k] <= lim) keep.push_back(use[k]);
    if (keep.size() == use.size() || round == 2) {
      for (DetectedPoint& d : pts) {
        if (!d.found) continue;
        cv::Point2d p;
        d.residual = m.floor_to_pixel(d.floor, p, 50.0) ? std::hypot(p.x - d.uv.x, p.y - d.uv.y) : 1e9;
        if (d.residual > limit) {
          d.found = false;
          d.reason = "disagrees with the fitted model by " + f3(d.residual) + " px";
          if (dropped) ++*dropped;
        }
      }
      if (report) *report = rep;
      return m;
    }
    use = keep;
  }
  return std::nullopt;
}

// Two accepted points on one spot: the later goes (one detection per floor point and vice versa).
void drop_shared_spots(std::vector<DetectedPoint>& pts, const std::vector<size_t>& fresh) {
  for (size_t i : fresh) {
    if (!pts[i].found) continue;
    for (size_t j = 0; j < pts.size(); ++j) {
      if (j == i || !pts[j].found) continue;
      const double lim = 0.25 * std::min(pts[i].spacing, pts[j].spacing);
      if (std::hypot(pts[i].uv.x - pts[j].uv.x, pts[i].uv.y - pts[j].uv.y) < std::max(lim, 1.0)) {
        pts[i].found = false;
        pts[i].reason = "shares its spot with another floor point";
        break;
      }
    }
  }
}
}  // namespace

int SnapshotDetection::found() const {
  return static_cast<int>(std::count_if(points.begin(), points.end(), [](const DetectedPoint& d) { return d.found; }));
}

SnapshotDetection detect_points(const cv::Mat& img, const std::vector<Vec2>& nominal, const DetectSeed& seed,
                                const TileGrid& grid, const DetectOptions& opt) {
  SnapshotDetection out;
  auto& pts = out.points;
  pts.resize(nominal.size());
  for (size_t i = 0; i < nominal.size(); ++i) pts[i].floor = nominal[i];
  const double reach = 1.5 * std::max(grid.period_x, grid.period_y);
  auto dist2 = [](Vec2 a, Vec2 b) { return (a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y); };
  // First ring: the nominal points nearest the anchors.
  std::vector<bool> tried(pts.size(), false);
  Predictor pred = seed.predictor;
  std::vector<size_t> ring;
  for (size_t i = 0; i < pts.size(); ++i)
    for (const Vec2& a : seed.anchors)
      if (dist2(a, pts[i].floor) < 0.25 * reach * reach) {
        ring.push_back(i);
        break;
      }
  for (int round = 0; round < 200 && !ring.empty(); ++round) {
    std::vector<size_t> fresh;
    for (size_t i : ring) {
      tried[i] = true;
      detect_one(img, pts[i], pred, grid, opt, opt.search_px, opt.min_contrast);
      if (pts[i].found) fresh.push_back(i);
    }
    drop_shared_spots(pts, fresh);
    if (auto m = refit(pts, img.cols, img.rows, 2.0 * opt.max_residual, nullptr, &out.dropped)) {
      pred.model = *m;
      pred.camera.reset();
    }
    // Next ring: untried neighbours of the accepted points.
    ring.clear();
    for (size_t i = 0; i < pts.size(); ++i) {
      if (tried[i]) continue;
      for (size_t j = 0; j < pts.size(); ++j)
        if (pts[j].found && dist2(pts[i].floor, pts[j].floor) <= reach * reach) {
          ring.push_back(i);
          break;
        }
    }
  }
  // Final pass: every point with the final model, then the final robust fit.
  DetectOptions final_opt = opt;
  final_opt.noise_sigmas = opt.final_noise_sigmas;
  if (pred.model) {
    for (DetectedPoint& d : pts) {
      if (d.found) continue;
      detect_one(img, d, pred, grid, final_opt, opt.refine_px, opt.final_contrast);
    }
    std::vector<size_t> all(pts.size());
    std::iota(all.begin(), all.end(), 0);
    drop_shared_spots(pts, all);
    for (int round = 0; round < 2; ++round) {
      auto m = refit(pts, img.cols, img.rows, opt.max_residual, &out.fit, &out.dropped);
      if (!m) break;
      out.model = *m;
      if (round == 0) {
        Predictor p2;
        p2.model = *m;
        for (DetectedPoint& d : pts)
          if (d.found) detect_one(img, d, p2, grid, final_opt, opt.refine_px, opt.final_contrast);
      }
    }
  }
  return out;
}

}  // namespace tileloc
