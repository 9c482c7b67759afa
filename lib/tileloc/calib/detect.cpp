#include "tileloc/calib/detect.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <opencv2/imgproc.hpp>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/order_stats.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/io/image_io.hpp"

namespace tileloc {
namespace fs = std::filesystem;
namespace {
std::string f3(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}
double overlap(double a0, double a1, double b0, double b1) { return std::max(0.0, std::min(a1, b1) - std::max(a0, b0)); }
}  // namespace

bool Predictor::predict(Vec2 f, cv::Point2d& uv) const {
  if (model) return model->floor_to_pixel(f, uv, 50.0);
  if (camera) return camera->floor_to_pixel(f, uv, 50.0);
  return CameraModel().floor_to_pixel(f, uv, 50.0);
}

Predictor predictor_from_picks(const std::vector<Pick>& picks, int width, int height) {
  PointSet ps = group_picks(picks);
  std::vector<Vec2> fl;
  std::vector<cv::Point2d> px;
  for (const CalibPoint& p : ps.points) {
    fl.push_back({p.x, p.y});
    px.push_back({p.u, p.v});
  }
  if (fl.size() < 4) throw InputError("--init: need at least 4 distinct points, got " + std::to_string(fl.size()));
  FitOptions fo;
  fo.distortion = fl.size() >= 8;
  Predictor pr;
  PlanarModel m = fit_planar_model(fl, px, width, height, fo);
  if (!fo.distortion) m.r2_max = 1e9;
  pr.model = m;
  return pr;
}

bool refine_dark_centroid(const cv::Mat& img, cv::Point2d c, double half, double min_contrast, cv::Point2d& out,
                          double* contrast_out) {
  const cv::Point2d start = c;
  // Background and noise: median and MAD of a ring around the window; darkness: the minimum of
  // the 3x3 mean inside (robust to single noisy pixels).
  auto ring_stats = [&](cv::Point2d p, double& med, double& sigma) {
    std::vector<double> v;
    const int r0 = static_cast<int>(std::ceil(half + 1)), r1 = r0 + 2;
    for (int dv = -r1; dv <= r1; ++dv)
      for (int du = -r1; du <= r1; ++du) {
        if (std::max(std::abs(du), std::abs(dv)) < r0) continue;
        const int u = static_cast<int>(std::lround(p.x)) + du, vv = static_cast<int>(std::lround(p.y)) + dv;
        if (u < 0 || vv < 0 || u >= img.cols || vv >= img.rows) continue;
        v.push_back(img.at<uchar>(vv, u));
      }
    if (v.empty()) {
      med = sigma = 0;
      return;
    }
    med = upper_median(v);
    for (double& x : v) x = std::abs(x - med);
    sigma = std::max(0.5, 1.4826 * upper_median(v));
  };
  for (int it = 0; it < 15; ++it) {
    double bg, sigma;
    ring_stats(c, bg, sigma);
    const int u0 = static_cast<int>(std::floor(c.x - half)), u1 = static_cast<int>(std::ceil(c.x + half));
    const int v0 = static_cast<int>(std::floor(c.y - half)), v1 = static_cast<int>(std::ceil(c.y + half));
    if (u0 < 1 || v0 < 1 || u1 >= img.cols - 1 || v1 >= img.rows - 1) return false;
    double darkest = 255;
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        double m = 0;
        for (int a = -1; a <= 1; ++a)
          for (int b = -1; b <= 1; ++b) m += img.at<uchar>(v + a, u + b);
        darkest = std::min(darkest, m / 9.0);
      }
    const double contrast = bg - darkest;
    if (contrast_out) *contrast_out = contrast;
    // The 3x3 mean of pure noise dips by about 3 sigma/3; ask for a clear spot.
    if (contrast < min_contrast || contrast < 2.5 * sigma) return false;
    const double t = std::max(0.5 * contrast, 2.0 * sigma);  // suppresses noise and grout
    double sw = 0, su = 0, sv = 0;
    for (int v = v0; v <= v1; ++v) {
      const double wy = overlap(v - 0.5, v + 0.5, c.y - half, c.y + half);
      if (wy <= 0) continue;
      for (int u = u0; u <= u1; ++u) {
        const double wx = overlap(u - 0.5, u + 0.5, c.x - half, c.x + half);
        if (wx <= 0) continue;
        const double w = std::max(0.0, bg - img.at<uchar>(v, u) - t) * wx * wy;
        sw += w;
        su += w * u;
        sv += w * v;
      }
    }
    if (sw <= 0) return false;
    const cv::Point2d n(su / sw, sv / sw);
    const double shift = std::hypot(n.x - c.x, n.y - c.y);
    c = n;
    if (std::hypot(c.x - start.x, c.y - start.y) > half) return false;  // walked off (along a line)
    if (shift < 0.002) break;
  }
  out = c;
  return true;
}

namespace {
// Pass over all points with a predictor and a search radius; fills uv/found/contrast.
void detect_pass(const cv::Mat& img, std::vector<DetectedPoint>& pts, const Predictor& pred, const TileGrid& grid,
                 const DetectOptions& opt, double radius) {
  for (DetectedPoint& d : pts) {
    d.found = false;
    d.reason.clear();
    if (!pred.predict(d.floor, d.predicted)) {
      d.reason = "not in view";
      continue;
    }
    // Expected size of the spot and spacing to the neighbours, in pixels.
    cv::Point2d a, b, nx, ny;
    const double ts = std::max(opt.tape_size, 0.004);
    double size = 2.0, spacing = 1e9;
    if (pred.predict({d.floor.x - ts / 2, d.floor.y}, a) && pred.predict({d.floor.x + ts / 2, d.floor.y}, b)) {
      const double sx = std::hypot(a.x - b.x, a.y - b.y);
      if (pred.predict({d.floor.x, d.floor.y - ts / 2}, a) && pred.predict({d.floor.x, d.floor.y + ts / 2}, b))
        size = std::max(1.0, 0.5 * (sx + std::hypot(a.x - b.x, a.y - b.y)));
    }
    if (pred.predict({d.floor.x + grid.period_x, d.floor.y}, nx)) spacing = std::min(spacing, std::hypot(nx.x - d.predicted.x, nx.y - d.predicted.y));
    if (pred.predict({d.floor.x - grid.period_x, d.floor.y}, nx)) spacing = std::min(spacing, std::hypot(nx.x - d.predicted.x, nx.y - d.predicted.y));
    if (pred.predict({d.floor.x, d.floor.y + grid.period_y}, ny)) spacing = std::min(spacing, std::hypot(ny.x - d.predicted.x, ny.y - d.predicted.y));
    if (pred.predict({d.floor.x, d.floor.y - grid.period_y}, ny)) spacing = std::min(spacing, std::hypot(ny.x - d.predicted.x, ny.y - d.predicted.y));
    const double R = std::max(1.0, std::min(radius, 0.35 * spacing));
    const double half = 0.5 * size + 2.0;
    const double border = opt.border_px + half + 3;
    if (d.predicted.x < border || d.predicted.y < border || d.predicted.x > img.cols - 1 - border ||
        d.predicted.y > img.rows - 1 - border) {
      d.reason = "too close to the image border";
      continue;
    }
    // Coarse: darkest box of the spot's size within R.
    const int box = std::max(1, static_cast<int>(std::lround(size)));
    const int rr = static_cast<int>(std::ceil(R));
    const cv::Rect roi = cv::Rect(static_cast<int>(std::lround(d.predicted.x)) - rr - box,
                                  static_cast<int>(std::lround(d.predicted.y)) - rr - box, 2 * (rr + box) + 1,
                                  2 * (rr + box) + 1) &
                         cv::Rect(0, 0, img.cols, img.rows);
    cv::Mat f;
    img(roi).convertTo(f, CV_32F);
    cv::blur(f, f, cv::Size(box, box), cv::Point(-1, -1), cv::BORDER_REPLICATE);
    double best = 1e9;
    cv::Point2d start = d.predicted;
    for (int y = 0; y < f.rows; ++y)
      for (int x = 0; x < f.cols; ++x) {
        const double u = roi.x + x, v = roi.y + y;
        if (std::hypot(u - d.predicted.x, v - d.predicted.y) > R) continue;
        if (f.at<float>(y, x) < best) {
          best = f.at<float>(y, x);
          start = {u, v};
        }
      }
    cv::Point2d uv;
    if (!refine_dark_centroid(img, start, half, opt.min_contrast, uv, &d.contrast)) {
      d.reason = "no contrast (" + f3(d.contrast) + " DN)";
      continue;
    }
    if (std::hypot(uv.x - d.predicted.x, uv.y - d.predicted.y) > R + 1.5) {
      d.reason = "refinement left the search radius";
      continue;
    }
    d.uv = uv;
    d.found = true;
  }
}

// Robust planar-model fit to the found points; marks points over the limit.
std::optional<PlanarModel> refit(std::vector<DetectedPoint>& pts, int w, int h, double limit, bool mark) {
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
        if (!m.floor_to_pixel(d.floor, p, 50.0)) continue;
        d.residual = std::hypot(p.x - d.uv.x, p.y - d.uv.y);
        if (mark && d.residual > limit) {
          d.found = false;
          d.reason = "disagrees with the fitted model by " + f3(d.residual) + " px";
        }
      }
      return m;
    }
    use = keep;
  }
  return std::nullopt;
}
}  // namespace

std::vector<DetectedPoint> detect_points(const cv::Mat& img, const std::vector<Vec2>& nominal, const Predictor& pred,
                                         const TileGrid& grid, const DetectOptions& opt) {
  std::vector<DetectedPoint> pts(nominal.size());
  for (size_t i = 0; i < nominal.size(); ++i) pts[i].floor = nominal[i];
  detect_pass(img, pts, pred, grid, opt, opt.search_px);
  // Refit and re-detect until the set settles (the model improves as points are added).
  for (int round = 0; round < 3; ++round) {
    auto m = refit(pts, img.cols, img.rows, 2.0 * opt.max_residual, true);
    if (!m) break;
    Predictor p2;
    p2.model = *m;
    detect_pass(img, pts, p2, grid, opt, opt.refine_px);
  }
  refit(pts, img.cols, img.rows, opt.max_residual, true);
  return pts;
}

std::vector<Vec2> grid_corners(const TileGrid& g, double x_min, double x_max, double y_min, double y_max) {
  std::vector<Vec2> out;
  const long i0 = static_cast<long>(std::ceil((x_min - g.origin_x) / g.period_x - 1e-9));
  const long i1 = static_cast<long>(std::floor((x_max - g.origin_x) / g.period_x + 1e-9));
  const long j0 = static_cast<long>(std::ceil((y_min - g.origin_y) / g.period_y - 1e-9));
  const long j1 = static_cast<long>(std::floor((y_max - g.origin_y) / g.period_y + 1e-9));
  for (long i = i0; i <= i1; ++i)
    for (long j = j0; j <= j1; ++j) out.push_back({g.origin_x + i * g.period_x, g.origin_y + j * g.period_y});
  return out;
}

DetectSummary run_calib_detect(const CalibDetectOptions& opt) {
  // Snapshots: files given, or the images of a frames file.
  std::vector<std::pair<std::string, fs::path>> snaps;  // name as written, resolved path
  for (const std::string& s : opt.snapshots) snaps.push_back({s, s});
  if (!opt.frames.empty()) {
    auto reader = RecordReader::open(opt.frames, opt.root);
    Json rec;
    while (reader->next(rec)) {
      const std::string img = require_string(rec, "image", reader->where());
      snaps.push_back({img, reader->resolve(img)});
    }
  }
  if (snaps.empty()) throw UsageError("no snapshots (give image files or --frames)");
  // Nominal points.
  std::vector<Vec2> nominal;
  if (!opt.points.empty()) {
    ReadPicksOptions ro;
    ro.check_snapshots = false;
    const auto pk = read_picks(opt.points, ro);
    GroupOptions go;
    go.outliers.sigma = 0;
    for (const CalibPoint& p : group_picks(pk, go).points) nominal.push_back({p.x, p.y});
  } else {
    nominal = grid_corners(opt.grid, opt.x_min, opt.x_max, opt.y_min, opt.y_max);
  }
  if (nominal.empty()) throw UsageError("no nominal points in the area");
  // Truth.
  // Snapshots are matched by their absolute paths (picks resolve against their file's directory).
  auto key_of = [&](const std::string& picks_file, const std::string& snap) {
    const fs::path base = opt.root.empty() ? fs::absolute(picks_file).parent_path() : fs::absolute(opt.root);
    return (fs::path(snap).is_absolute() ? fs::path(snap) : base / snap).lexically_normal().string();
  };
  std::map<std::string, std::vector<cv::Point2d>> truth;
  if (!opt.truth.empty()) {
    ReadPicksOptions ro;
    ro.check_snapshots = false;
    for (const Pick& p : read_picks(opt.truth, ro)) truth[key_of(opt.truth, p.snapshot)].push_back({p.u, p.v});
  }
  std::optional<CameraModel> cam;
  if (!opt.camera.empty()) cam = CameraModel::from_json(read_json_file(opt.camera));
  std::vector<Pick> init;
  if (!opt.init.empty()) {
    ReadPicksOptions ro;
    ro.check_snapshots = false;
    ro.root = opt.root;
    init = read_picks(opt.init, ro);
  }

  RecordOutput out(opt.out);
  // Snapshot names in the picks: relative to the output file's directory (picks resolve there).
  const fs::path out_dir = opt.out == "-" ? fs::current_path() : fs::absolute(opt.out).parent_path();
  auto pick_name = [&](const fs::path& p) {
    const fs::path rel = fs::absolute(p).lexically_normal().lexically_relative(out_dir.lexically_normal());
    return rel.empty() ? fs::absolute(p).string() : rel.string();
  };
  DetectSummary sum;
  std::vector<double> errs;
  Json per = Json::array();
  for (const auto& [name, path] : snaps) {
    const cv::Mat img = load_mono8(path, "snapshot");
    Predictor pred;
    if (!init.empty()) {
      std::vector<Pick> mine;
      const std::string key = fs::absolute(path).lexically_normal().string();
      for (const Pick& p : init)
        if (key_of(opt.init, p.snapshot) == key) mine.push_back(p);
      pred = predictor_from_picks(mine.empty() ? init : mine, img.cols, img.rows);
    } else {
      pred.camera = cam ? *cam : CameraModel();
    }
    const auto pts = detect_points(img, nominal, pred, opt.grid, opt.detect);
    long found = 0, missed = 0;
    std::vector<double> serr;
    for (const DetectedPoint& d : pts) {
      if (d.reason == "not in view" || d.reason == "too close to the image border") continue;
      if (!d.found) {
        ++missed;
        log_verbose(name + ": (" + f3(d.floor.x) + ", " + f3(d.floor.y) + "): " + d.reason);
        continue;
      }
      ++found;
      Pick p;
      p.snapshot = pick_name(path);
      p.u = d.uv.x;
      p.v = d.uv.y;
      p.x = d.floor.x;
      p.y = d.floor.y;
      out.write(pick_to_json(p));
      auto it = truth.find(fs::absolute(path).lexically_normal().string());
      if (it != truth.end()) {
        double best = 1e9;
        for (const cv::Point2d& t : it->second) best = std::min(best, std::hypot(t.x - d.uv.x, t.y - d.uv.y));
        if (best < 3.0) {
          serr.push_back(best);
          errs.push_back(best);
        }
      }
    }
    sum.found += found;
    sum.missed += missed;
    Json s = {{"snapshot", name}, {"found", found}, {"missed", missed}};
    if (!serr.empty()) s["truth_px"] = error_stats(serr).to_json();
    per.push_back(s);
    log_verbose(name + ": " + std::to_string(found) + " found, " + std::to_string(missed) + " missed");
  }
  out.commit();
  log_info(std::to_string(sum.found) + " points found, " + std::to_string(sum.missed) + " missed in " +
           std::to_string(snaps.size()) + " snapshot(s)");
  if (!opt.truth.empty()) {
    sum.truth_px = error_stats(errs);
    log_info("vs truth: " + std::to_string(sum.truth_px.n) + " matched, error rms " + f3(sum.truth_px.rms) +
             " px, p95 " + f3(sum.truth_px.p95) + ", max " + f3(sum.truth_px.max) + " px");
  }
  if (!opt.report.empty()) {
    Json r = {{"version", kRecordVersion}, {"found", sum.found}, {"missed", sum.missed}, {"snapshots", per}};
    if (!opt.truth.empty()) r["truth_px"] = sum.truth_px.to_json();
    write_json_file(opt.report, r);
  }
  return sum;
}

}  // namespace tileloc
