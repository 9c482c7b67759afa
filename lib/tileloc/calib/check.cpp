#include "tileloc/calib/check.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>

#include <opencv2/imgproc.hpp>

#include "tileloc/calib/camera.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/core/stopwatch.hpp"

namespace tileloc {
namespace fs = std::filesystem;
namespace {
std::string f2(double v, const char* f = "%.2f") {
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
}  // namespace

CalibTable load_truth_table(const std::string& path, const PlanGeometry& plan) {
  const Json j = read_json_file(path);
  if (j.is_object() && j.value("format", std::string()) == "tileloc-calib") return CalibTable::load(path);
  if (!j.is_object() || !j.contains("fx")) throw InputError(path, 0, "", "not a camera model nor a calibration file");
  return CalibTable::from_camera(CameraModel::from_json(j), plan);
}

CalibBuildSummary run_calib_build(const CalibBuildOptions& opt) {
  if (opt.out.empty()) throw UsageError("--out is required");
  std::vector<Pick> picks = read_picks(opt.picks, opt.read);
  if (picks.empty()) throw InputError(opt.picks, 0, "", "no picks");
  BuildOptions bo = opt.build;
  // Image size: from the snapshots (all must agree), unless given.
  {
    auto reader_base = opt.read.root.empty()
                           ? (opt.picks == "-" ? fs::current_path() : fs::absolute(opt.picks).parent_path())
                           : fs::path(opt.read.root);
    std::map<std::string, cv::Size> sizes;
    for (const Pick& p : picks) {
      if (sizes.count(p.snapshot)) continue;
      if (!opt.read.check_snapshots) break;
      fs::path sp = fs::path(p.snapshot).is_absolute() ? fs::path(p.snapshot) : reader_base / p.snapshot;
      const cv::Mat img = load_mono8(sp, p.where.file + ":" + std::to_string(p.where.line) + ": snapshot");
      sizes[p.snapshot] = img.size();
      if (opt.image_size_given) {
        if (img.cols != bo.image_width || img.rows != bo.image_height)
          throw InputError(p.where.file, p.where.line, "snapshot",
                           sp.string() + " is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                               " but --image-size is " + std::to_string(bo.image_width) + "x" +
                               std::to_string(bo.image_height));
      } else if (bo.image_width <= 0) {
        bo.image_width = img.cols;
        bo.image_height = img.rows;
      } else if (img.cols != bo.image_width || img.rows != bo.image_height) {
        throw InputError(p.where.file, p.where.line, "snapshot",
                         sp.string() + ": snapshots of different sizes (" + std::to_string(img.cols) + "x" +
                             std::to_string(img.rows) + " vs " + std::to_string(bo.image_width) + "x" +
                             std::to_string(bo.image_height) + ")");
      }
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  PointSet ps = group_picks(picks, opt.group);
  for (const RejectedPick& r : ps.rejected)
    log_warn(r.pick.where.file + ":" + std::to_string(r.pick.where.line) + ": rejected pick of (" + f2(r.pick.x, "%.3f") +
             ", " + f2(r.pick.y, "%.3f") + ") in " + r.pick.snapshot + ": " + f2(r.distance) + " px from the median (limit " +
             f2(r.threshold) + " px)");
  BuildResult res = build_calibration(ps, bo);
  res.table.meta["picks"] = opt.picks;
  const double build_ms = ms_since(t0);
  res.table.save(opt.out);

  CalibBuildSummary sum;
  sum.points = static_cast<int>(ps.points.size());
  sum.picks = static_cast<int>(picks.size());
  sum.rejected = static_cast<int>(ps.rejected.size());
  sum.snapshots = ps.snapshots;
  Json pr = points_report(ps);
  sum.max_sd_u = pr["max_sd_u_px"].get<double>();
  sum.max_sd_v = pr["max_sd_v_px"].get<double>();
  log_info(std::to_string(sum.picks) + " picks of " + std::to_string(sum.points) + " points in " +
           std::to_string(sum.snapshots) + " snapshot(s), " + std::to_string(sum.rejected) + " rejected; max s.d. u " +
           f2(sum.max_sd_u) + " px, v " + f2(sum.max_sd_v) + " px");
  if (res.model)
    log_info("model fit: rms " + f2(res.fit.rms_px, "%.3f") + " px, max " + f2(res.fit.max_px, "%.3f") + " px");
  else
    log_info("bilinear: " + std::to_string(res.quads) + " quads" +
             (res.off_grid_points ? ", " + std::to_string(res.off_grid_points) + " points off the corner grid ignored" : ""));
  Json report = {{"version", kRecordVersion}, {"method", method_name(bo.method)}, {"calibration", opt.out},
                 {"image", {{"width", bo.image_width}, {"height", bo.image_height}}}};
  if (opt.timing) report["build_ms"] = build_ms;
  if (res.model)
    report["fit"] = {{"rms_px", res.fit.rms_px}, {"max_px", res.fit.max_px}, {"converged", res.fit.converged},
                     {"model", res.model->to_json()}};
  else
    report["bilinear"] = {{"quads", res.quads}, {"off_grid_points", res.off_grid_points}};
  if (!opt.truth.empty()) {
    const CalibTable truth = load_truth_table(opt.truth, bo.plan);
    TableError e = compare_tables(res.table, truth);
    log_info("vs truth: floor->pixel rms " + f2(e.plan_px.rms, "%.3f") + " px, p95 " + f2(e.plan_px.p95, "%.3f") +
             ", max " + f2(e.plan_px.max, "%.3f") + " px; pixel->floor rms " + f2(e.image_mm.rms) + " mm, max " +
             f2(e.image_mm.max) + " mm; " + std::to_string(e.plan_valid_both) + " of " +
             std::to_string(e.plan_valid_truth) + " visible cells covered");
    report["truth"] = e.to_json();
    if (!opt.error_map.empty())
      write_image(opt.error_map,
                  render_error_map(e.plan_error, bo.plan, std::string("floor->pixel error, ") + method_name(bo.method)));
    sum.error = std::move(e);
  } else if (!opt.error_map.empty()) {
    throw UsageError("--error-map needs --truth");
  }
  report["points"] = pr;
  if (!opt.report.empty()) write_json_file(opt.report, report);
  if (!opt.sd_map.empty()) write_image(opt.sd_map, render_sd_heatmap(ps, bo.plan));
  return sum;
}

cv::Mat render_plan_view(const CalibTable& t, const cv::Mat& image) {
  t.check_image_size(image.cols, image.rows, "image");
  std::vector<cv::Mat> ch;
  cv::split(t.plan_to_image, ch);
  cv::Mat mapx = ch[0].clone(), mapy = ch[1].clone();
  // NaN -> outside the image so that remap gives the border value.
  cv::patchNaNs(mapx, -10.0);
  cv::patchNaNs(mapy, -10.0);
  cv::Mat out;
  cv::remap(image, out, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

namespace {
void slide_test(const CalibTable& t, const std::vector<Pick>& picks, const TileGrid& g, CheckSummary& sum) {
  const std::pair<double, double> moves[4] = {{g.period_x, 0}, {-g.period_x, 0}, {0, g.period_y}, {0, -g.period_y}};
  for (const auto& [dx, dy] : moves) {
    double ss = 0, ss0 = 0;
    long n = 0;
    for (const Pick& p : picks) {
      cv::Point2d a, b;
      if (!table_floor_to_pixel(t, {p.x, p.y}, a) || !table_floor_to_pixel(t, {p.x + dx, p.y + dy}, b)) continue;
      ss += (b.x - p.u) * (b.x - p.u) + (b.y - p.v) * (b.y - p.v);
      ss0 += (a.x - p.u) * (a.x - p.u) + (a.y - p.v) * (a.y - p.v);
      ++n;
    }
    // Compared over the picks covered both ways, against the residual over the same picks.
    if (n < 3) continue;
    const double rms = std::sqrt(ss / n), rms0 = std::sqrt(ss0 / n);
    if (!std::isfinite(sum.slide_rms_px) || rms / std::max(rms0, 1e-9) < sum.slide_rms_px / std::max(sum.slide_base_rms_px, 1e-9)) {
      sum.slide_rms_px = rms;
      sum.slide_base_rms_px = rms0;
      sum.slide_dx = dx;
      sum.slide_dy = dy;
      sum.slide_picks = n;
    }
  }
  if (sum.slide_picks > 0)
    log_info("tile-slide test: labels moved by (" + f2(sum.slide_dx, "%.4f") + ", " + f2(sum.slide_dy, "%.4f") +
             ") m fit " + f2(sum.slide_rms_px, "%.3f") + " px RMS (as labelled " + f2(sum.slide_base_rms_px, "%.3f") +
             " px)");
}
}  // namespace

CheckSummary run_calib_check(const CalibCheckOptions& opt) {
  if (opt.calib.empty()) throw UsageError("--calib is required");
  if (opt.picks.empty() && opt.snapshot.empty()) throw UsageError("give --picks and/or --snapshot");
  if (!opt.snapshot.empty() && opt.plan_image.empty()) throw UsageError("--snapshot needs --plan-image");
  const auto t0 = std::chrono::steady_clock::now();
  const CalibTable t = CalibTable::load(opt.calib);
  log_verbose("loaded " + opt.calib + " in " +
              f2(ms_since(t0)) + " ms");
  CheckSummary sum;
  if (!opt.picks.empty()) {
    std::vector<Pick> picks = read_picks(opt.picks, opt.read);
    RecordOutput out(opt.output);
    std::vector<double> res;
    for (const Pick& p : picks) {
      ++sum.picks;
      if (p.u < -0.5 || p.v < -0.5 || p.u > t.image_width - 0.5 || p.v > t.image_height - 0.5)
        throw InputError(p.where.file, p.where.line, "u", "pick is outside the calibration's " +
                                                               std::to_string(t.image_width) + "x" +
                                                               std::to_string(t.image_height) + " image");
      cv::Point2d uv;
      Json r = pick_to_json(p);
      if (!table_floor_to_pixel(t, {p.x, p.y}, uv)) {
        ++sum.outside;
        r["check"] = {{"covered", false}};
      } else {
        const double e = std::hypot(p.u - uv.x, p.v - uv.y);
        res.push_back(e);
        r["check"] = {{"covered", true}, {"u", uv.x}, {"v", uv.y}, {"du", p.u - uv.x}, {"dv", p.v - uv.y}, {"residual", e}};
      }
      out.write(r);
    }
    out.commit();
    sum.residual_px = error_stats(res);
    slide_test(t, picks, opt.grid, sum);
    log_info(std::to_string(sum.picks) + " picks: residual rms " + f2(sum.residual_px.rms, "%.3f") + " px, p95 " +
             f2(sum.residual_px.p95, "%.3f") + ", max " + f2(sum.residual_px.max, "%.3f") + " px" +
             (sum.outside ? "; " + std::to_string(sum.outside) + " outside the table" : ""));
  }
  if (!opt.snapshot.empty()) {
    const cv::Mat img = load_mono8(opt.snapshot, "--snapshot");
    cv::Mat pv = render_plan_view(t, img);
    if (opt.grid_overlay) {
      cv::Mat col;
      cv::cvtColor(pv, col, cv::COLOR_GRAY2BGR);
      const PlanGeometry& g = t.plan;
      const TileGrid& tg = opt.grid;
      for (double x = tg.origin_x + std::ceil((g.x_min - tg.origin_x) / tg.period_x) * tg.period_x; x < g.x_max; x += tg.period_x) {
        const int c = static_cast<int>(std::lround(g.x_col(x)));
        cv::line(col, {c, 0}, {c, pv.rows - 1}, cv::Scalar(0, 0, 255), 1);
      }
      for (double y = tg.origin_y + std::ceil((g.y_min - tg.origin_y) / tg.period_y) * tg.period_y; y < g.y_max; y += tg.period_y) {
        const int r = static_cast<int>(std::lround(g.y_row(y)));
        cv::line(col, {0, r}, {pv.cols - 1, r}, cv::Scalar(0, 0, 255), 1);
      }
      pv = col;
    }
    write_image(opt.plan_image, pv);
  }
  if (sum.slide_picks > 0 && sum.slide_rms_px < sum.slide_base_rms_px)
    throw RefusedError(opt.calib + ": the table is off by a tile: the picks fit it " + f2(sum.slide_rms_px, "%.2f") +
                       " px RMS with their labels moved by (" + f2(sum.slide_dx, "%.4f") + ", " + f2(sum.slide_dy, "%.4f") +
                       ") m against " + f2(sum.slide_base_rms_px, "%.2f") +
                       " px as labelled: rebuild it from picks with the right floor coordinates (tilecalib detect --init)");
  if (opt.max_residual > 0 && sum.residual_px.n > 0 && sum.residual_px.rms > opt.max_residual)
    throw InputError(opt.picks + ": residual rms " + f2(sum.residual_px.rms, "%.3f") + " px exceeds --max-residual " +
                     f2(opt.max_residual, "%.3f") + " px");
  return sum;
}

}  // namespace tileloc
