// tilecalib detect's driver: snapshots, seeds, the refusal tests, output and report.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include <opencv2/imgproc.hpp>

#include "tileloc/calib/detect.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/order_stats.hpp"
#include "tileloc/io/image_io.hpp"

namespace tileloc {
namespace fs = std::filesystem;
namespace {
std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
const char* kAdvice = "give --init with 4 or more hand picks of corners near the camera, or a --camera within 20%";

// Pixel spacing to the nearest neighbouring corner under the model.
double model_spacing(const PlanarModel& m, Vec2 f, const TileGrid& g) {
  cv::Point2d c, p;
  if (!m.floor_to_pixel(f, c, 200.0)) return 0;
  double s = 1e9;
  const Vec2 nb[4] = {{f.x + g.period_x, f.y}, {f.x - g.period_x, f.y}, {f.x, f.y + g.period_y}, {f.x, f.y - g.period_y}};
  for (const Vec2& n : nb)
    if (m.floor_to_pixel(n, p, 200.0)) s = std::min(s, std::hypot(p.x - c.x, p.y - c.y));
  return s;
}

// Residual RMS of labelled pixels against the model with the labels shifted by (dx, dy).
double shifted_rms(const PlanarModel& m, const std::vector<Pick>& picks, double dx, double dy) {
  double ss = 0;
  for (const Pick& p : picks) {
    cv::Point2d uv;
    const double e = m.floor_to_pixel({p.x + dx, p.y + dy}, uv, 200.0) ? std::hypot(uv.x - p.u, uv.y - p.v) : 1e4;
    ss += e * e;
  }
  return picks.empty() ? 0 : std::sqrt(ss / picks.size());
}

// The refusal tests of one snapshot's detections (see detect.hpp). `seed` holds the labelled
// pixels the labels grew from (hand picks, or the previous snapshot's points); returns how many of
// them were dropped.
int check_snapshot(const std::string& name, const cv::Size& size, const SnapshotDetection& det,
                   const std::vector<Pick>& seed, const std::optional<CameraModel>& prior, const TileGrid& grid,
                   const DetectOptions& opt) {
  const int n = det.found();
  if (n < opt.min_points || !det.model)
    throw RefusedError(name + ": only " + std::to_string(n) + " points agree with one camera model (need " +
                       std::to_string(opt.min_points) + "): " + kAdvice);
  std::vector<cv::Point2f> uv;
  std::vector<Vec2> fl;
  std::vector<cv::Point2d> px;
  for (const DetectedPoint& d : det.points)
    if (d.found) {
      uv.push_back(cv::Point2f(d.uv));
      fl.push_back(d.floor);
      px.push_back(d.uv);
    }
  std::vector<cv::Point2f> hull;
  cv::convexHull(uv, hull);
  const double spread = cv::contourArea(hull) / (double(size.width) * size.height);
  if (spread < opt.min_spread)
    throw RefusedError(name + ": the " + std::to_string(n) + " points cover only " + fmt("%.0f", 100 * spread) +
                       "% of the image (need " + fmt("%.0f", 100 * opt.min_spread) + "%): " + kAdvice);
  if (det.fit.rms_px > opt.max_rms)
    throw RefusedError(name + ": the points disagree with one camera model (residual RMS " + fmt("%.2f", det.fit.rms_px) +
                       " px > " + fmt("%.2f", opt.max_rms) + " px): " + kAdvice);
  int dropped = 0;
  if (!seed.empty()) {
    std::vector<Pick> kept;
    double worst = 0;
    for (const Pick& p : seed) {
      cv::Point2d q;
      const double e = det.model->floor_to_pixel({p.x, p.y}, q, 200.0) ? std::hypot(q.x - p.u, q.y - p.v) : 1e4;
      worst = std::max(worst, e);
      if (e <= std::max(3.0, 0.2 * model_spacing(*det.model, {p.x, p.y}, grid)))
        kept.push_back(p);
      else
        ++dropped;
    }
    if (kept.size() < 4 || 4 * dropped > static_cast<int>(seed.size()))
      throw RefusedError(name + ": " + std::to_string(dropped) + " of the " + std::to_string(seed.size()) +
                         " seed picks disagree with the detected points (up to " + fmt("%.1f", worst) +
                         " px from the fitted model): check the picks' floor coordinates (x, y) and pixels");
    const double r0 = shifted_rms(*det.model, kept, 0, 0);
    double rs = 1e18;
    for (const auto& [dx, dy] : {std::pair{grid.period_x, 0.0}, {-grid.period_x, 0.0}, {0.0, grid.period_y}, {0.0, -grid.period_y}})
      rs = std::min(rs, shifted_rms(*det.model, kept, dx, dy));
    if (rs < std::max(3 * r0, 5.0))
      throw RefusedError(name + ": the labels can slide by a tile (the seed picks fit " + fmt("%.1f", r0) + " px as labelled, " +
                         fmt("%.1f", rs) + " px a tile over): give init picks spread over more corners");
  }
  if (prior) {
    // Started from heights and pitches around the prior's: LM from one start can stall.
    double rms = 1e18;
    CameraModel fit = *prior;
    for (double fz : {0.6, 0.8, 1.0, 1.25, 1.6})
      for (double fp : {0.6, 0.8, 1.0, 1.25, 1.6}) {
        CameraMount m = prior->mount();
        m.z *= fz;
        m.pitch *= fp;
        double r = 0;
        const CameraModel c = fit_mounted_camera(CameraModel(prior->intrinsics(), m), fl, px, &r);
        if (r < rms) rms = r, fit = c;
      }
    if (rms > std::max(2.0, 3 * opt.max_rms))
      throw RefusedError(name + ": the points do not fit a camera mounted like --camera (residual RMS " + fmt("%.1f", rms) +
                         " px): fix --camera or give --init picks");
    const CameraMount &a = fit.mount(), &b = prior->mount();
    const double dz = std::abs(b.z / a.z - 1), dp = std::abs(b.pitch / a.pitch - 1);
    if (dz > opt.camera_tolerance || dp > opt.camera_tolerance)
      throw RefusedError(name + ": the points fit a camera " + fmt("%.3f", a.z) + " m high pitched " +
                         fmt("%.1f", rad2deg(a.pitch)) + " deg, more than " + fmt("%.0f", 100 * opt.camera_tolerance) +
                         "% from --camera (" + fmt("%.3f", b.z) + " m, " + fmt("%.1f", rad2deg(b.pitch)) +
                         " deg): fix --camera or give --init picks");
    if (std::abs(a.x - b.x) > 0.3 * grid.period_x || std::abs(a.y - b.y) > 0.3 * grid.period_y)
      throw RefusedError(name + ": the labels slid by a tile: the points put the camera at (" + fmt("%.3f", a.x) + ", " +
                         fmt("%.3f", a.y) + ") m, --camera says (" + fmt("%.3f", b.x) + ", " + fmt("%.3f", b.y) +
                         "): give --init picks");
    log_verbose(name + ": fitted camera " + fit.to_json().dump() + ", rms " + fmt("%.3f", rms) + " px");
  }
  return dropped;
}
}  // namespace

namespace {
struct DetectInputs {
  std::vector<std::pair<std::string, fs::path>> snaps;  // name as written, resolved path
  std::vector<Vec2> nominal;
  std::map<std::string, std::vector<Pick>> truth;       // by absolute snapshot path
  std::optional<CameraModel> camera;
  std::map<std::string, std::vector<Pick>> init;        // by absolute snapshot path
  std::vector<Pick> init_all;
};

// Snapshots are matched by their absolute paths (picks resolve against their file's directory).
std::string snapshot_key(const CalibDetectOptions& opt, const std::string& picks_file, const std::string& snap) {
  const fs::path base = opt.root.empty() ? fs::absolute(picks_file).parent_path() : fs::absolute(opt.root);
  return (fs::path(snap).is_absolute() ? fs::path(snap) : base / snap).lexically_normal().string();
}

DetectInputs load_inputs(const CalibDetectOptions& opt) {
  DetectInputs in;
  for (const std::string& s : opt.snapshots) in.snaps.push_back({s, s});
  if (!opt.frames.empty()) {
    auto reader = RecordReader::open(opt.frames, opt.root);
    Json rec;
    while (reader->next(rec)) {
      const std::string img = require_string(rec, "image", reader->where());
      in.snaps.push_back({img, reader->resolve(img)});
    }
  }
  if (in.snaps.empty()) throw UsageError("no snapshots (give image files or --frames)");
  ReadPicksOptions ro;
  ro.check_snapshots = false;
  if (!opt.points.empty()) {
    GroupOptions go;
    go.outliers.sigma = 0;
    for (const CalibPoint& p : group_picks(read_picks(opt.points, ro), go).points) in.nominal.push_back({p.x, p.y});
  } else {
    in.nominal = grid_corners(opt.grid, opt.x_min, opt.x_max, opt.y_min, opt.y_max);
  }
  if (in.nominal.empty()) throw UsageError("no nominal points in the area");
  if (!opt.truth.empty())
    for (const Pick& p : read_picks(opt.truth, ro)) in.truth[snapshot_key(opt, opt.truth, p.snapshot)].push_back(p);
  if (!opt.camera.empty()) in.camera = CameraModel::from_json(read_json_file(opt.camera));
  if (!opt.init.empty()) {
    ro.root = opt.root;
    in.init_all = read_picks(opt.init, ro);
    for (const Pick& p : in.init_all) in.init[snapshot_key(opt, opt.init, p.snapshot)].push_back(p);
  }
  return in;
}

// Found points vs the exact picks: a truth point counts as found when a detection lies within
// 1.5 px of it; a detection whose nearest truth point has another floor point is mislabelled.
void score_truth(const SnapshotDetection& det, const std::vector<Pick>& truth, double period, DetectSummary& sum,
                 std::vector<double>& errs, long& mislabelled) {
  for (const Pick& t : truth) {
    ++sum.truth_points;
    for (const DetectedPoint& d : det.points)
      if (d.found && std::hypot(d.uv.x - t.u, d.uv.y - t.v) < 1.5) {
        ++sum.truth_found;
        break;
      }
  }
  for (const DetectedPoint& d : det.points) {
    if (!d.found) continue;
    const Pick* best = nullptr;
    double bd = 1e9;
    for (const Pick& t : truth) {
      const double e = std::hypot(d.uv.x - t.u, d.uv.y - t.v);
      if (e < bd) bd = e, best = &t;
    }
    if (!best || bd > 3.0) continue;
    if (std::hypot(best->x - d.floor.x, best->y - d.floor.y) > 0.3 * period)
      ++mislabelled;
    else
      errs.push_back(bd);
  }
}
}  // namespace

DetectSummary run_calib_detect(const CalibDetectOptions& opt) {
  const DetectInputs in = load_inputs(opt);
  RecordOutput out(opt.out);
  // Snapshot names in the picks: relative to the output file's directory (picks resolve there).
  const fs::path out_dir = opt.out == "-" ? fs::current_path() : fs::absolute(opt.out).parent_path();
  auto pick_name = [&](const fs::path& p) {
    const fs::path rel = fs::absolute(p).lexically_normal().lexically_relative(out_dir.lexically_normal());
    return rel.empty() ? fs::absolute(p).string() : rel.string();
  };
  const CameraModel rough = in.camera ? *in.camera : CameraModel();
  DetectSummary sum;
  std::vector<double> errs;
  long mislabelled = 0;
  Json per = Json::array();
  std::vector<Pick> carried;  // the previous snapshot's points: the seed of the next one
  std::optional<PlanarModel> carried_model;
  for (const auto& [name, path] : in.snaps) {
    const cv::Mat img = load_mono8(path, "snapshot");
    const std::string key = fs::absolute(path).lexically_normal().string();
    DetectSeed seed;
    std::vector<Pick> seed_picks;
    auto own = in.init.find(key);
    if (own != in.init.end() || (!in.init_all.empty() && !carried_model)) {
      seed_picks = own != in.init.end() ? own->second : in.init_all;
      seed.predictor = predictor_from_picks(seed_picks, img.cols, img.rows);
    } else if (carried_model) {
      seed_picks = carried;
      seed.predictor.model = carried_model;
    } else {
      const CameraSearch cs = search_camera(rough, find_dark_spots(img, opt.detect.min_contrast), in.nominal, opt.grid);
      log_verbose(name + ": camera search: " + std::to_string(cs.matched) + " of the " + std::to_string(cs.tried) +
                  " nearest corners matched at height " + fmt("%.3f", cs.camera.mount().z) + " m, pitch " +
                  fmt("%.1f", rad2deg(cs.camera.mount().pitch)) + " deg");
      if (cs.matched < 6)
        throw RefusedError(name + ": only " + std::to_string(cs.matched) + " of the " + std::to_string(cs.tried) +
                           " nearest corners have a tape square where the camera predicts them at any height and "
                           "pitch within 25% of --camera's: " + kAdvice);
      seed.predictor.camera = cs.camera;
      seed.anchors = cs.matched_floor;
    }
    for (const Pick& p : seed_picks) seed.anchors.push_back({p.x, p.y});
    const SnapshotDetection det = detect_points(img, in.nominal, seed, opt.grid, opt.detect);
    for (const DetectedPoint& d : det.points)
      if (!d.found && !d.reason.empty())
        log_verbose(name + ": (" + fmt("%.3f", d.floor.x) + ", " + fmt("%.3f", d.floor.y) + "): " + d.reason);
    const bool camera_seeded = seed_picks.empty() || in.camera;
    const int seed_dropped = check_snapshot(name, img.size(), det, seed_picks,
                                            camera_seeded ? std::optional<CameraModel>(rough) : std::nullopt,
                                            opt.grid, opt.detect);
    if (own != in.init.end() || carried.empty()) sum.init_dropped += seed_dropped;
    long found = 0, missed = 0;
    carried.clear();
    for (const DetectedPoint& d : det.points) {
      if (d.reason == "not in view" || d.reason == "too close to the image border") continue;
      if (!d.found) {
        ++missed;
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
      carried.push_back(p);
    }
    carried_model = det.model;
    sum.found += found;
    sum.missed += missed;
    sum.dropped += det.dropped;
    Json s = {{"snapshot", name}, {"found", found}, {"missed", missed}, {"dropped", det.dropped},
              {"seed_dropped", seed_dropped}, {"fit_rms_px", det.fit.rms_px}};
    auto it = in.truth.find(key);
    if (it != in.truth.end()) score_truth(det, it->second, std::min(opt.grid.period_x, opt.grid.period_y), sum, errs, mislabelled);
    per.push_back(s);
    log_verbose(name + ": " + std::to_string(found) + " found, " + std::to_string(missed) + " missed, fit rms " +
                fmt("%.3f", det.fit.rms_px) + " px");
  }
  out.commit();
  log_info(std::to_string(sum.found) + " points found, " + std::to_string(sum.missed) + " missed, " +
           std::to_string(sum.dropped) + " dropped for disagreeing with the model, " + std::to_string(sum.init_dropped) +
           " init picks dropped in " + std::to_string(in.snaps.size()) + " snapshot(s)");
  Json r = {{"version", kRecordVersion}, {"found", sum.found}, {"missed", sum.missed}, {"dropped", sum.dropped},
            {"init_dropped", sum.init_dropped}, {"snapshots", per}};
  if (!opt.truth.empty()) {
    sum.truth_px = error_stats(errs);
    log_info("vs truth: " + std::to_string(sum.truth_found) + " of " + std::to_string(sum.truth_points) +
             " visible corners found, " + std::to_string(mislabelled) + " mislabelled; error rms " +
             fmt("%.3f", sum.truth_px.rms) + " px, p95 " + fmt("%.3f", sum.truth_px.p95) + ", max " +
             fmt("%.3f", sum.truth_px.max) + " px");
    r["truth_px"] = sum.truth_px.to_json();
    r["truth"] = {{"visible", sum.truth_points}, {"found", sum.truth_found}, {"mislabelled", mislabelled}};
  }
  if (!opt.report.empty()) write_json_file(opt.report, r);
  return sum;
}

}  // namespace tileloc
