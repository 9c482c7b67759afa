#include "tileloc/match/frame_matcher.hpp"

#include <cstdio>
#include <string>
#include <system_error>

#include "tileloc/core/errors.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/match/overlay.hpp"
#include "tileloc/match/record.hpp"
#include "tileloc/plan/plan_edges.hpp"

namespace tileloc {

namespace fs = std::filesystem;

FrameMatcher::FrameMatcher(const FrameMatcherOptions& opt, fs::path base_dir)
    : opt_(opt), base_dir_(std::move(base_dir)) {
  if (opt_.calib) {
    runner_ = std::make_unique<PlanRunner>(*opt_.calib, opt_.plan);
    if (opt_.match.photometric != PhotometricMode::off)
      floor_ = std::make_unique<FloorPixels>(FloorPixels::from_calib(*opt_.calib, opt_.match.photo.sample));
  }
  if (!opt_.overlay_dir.empty()) {
    std::error_code ec;
    fs::create_directories(opt_.overlay_dir, ec);
    if (ec) throw IoError(opt_.overlay_dir.string() + ": cannot create directory: " + ec.message());
  }
}

// heading: the prior's, for the direction filter of the in-process edges
// gray: receives the frame's gray image when it is at hand (in-process edges)
PlanEdges FrameMatcher::edges_of(Json& rec, const Where& w, long index, double heading, PlanWorkspace& ws,
                                  cv::Mat* gray) const {
  if (runner_) return runner_->process(rec, w, base_dir_, index, ws, heading, gray);
  require_frame_id(rec, w);  // frame and t are checked where they are read
  if (!has_field(rec, "plan.image"))
    throw InputError(w.file, w.line, "plan.image",
                     has_field(rec, "image") ? "missing (a frame record: give --calib to find its edges in-process)"
                                             : "missing (run tileplan --save-plan DIR first, or give --calib)");
  PlanGeometry g;
  g.x_min = require_number(rec, "plan.geometry.x_min", w);
  g.x_max = require_number(rec, "plan.geometry.x_max", w);
  g.y_min = require_number(rec, "plan.geometry.y_min", w);
  g.y_max = require_number(rec, "plan.geometry.y_max", w);
  g.cell = require_number(rec, "plan.geometry.cell", w);
  if (!(g.cell > 0) || !(g.x_max > g.x_min) || !(g.y_max > g.y_min) || g.cols() < 1 || g.rows() < 1 ||
      static_cast<double>(g.cols()) * g.rows() > 1e8)
    throw InputError(w.file, w.line, "plan.geometry", "not a valid plan area");
  // a plan-side image named by the record's field, of the plan view's size
  auto load_plan_image = [&](const char* field) {
    const std::string rel = require_string(rec, field, w);
    const fs::path path = rel.empty() || fs::path(rel).is_absolute() ? fs::path(rel) : base_dir_ / rel;
    const std::string where = format_position(w.file, w.line, field, "");
    cv::Mat img = load_mono8(path, where.substr(0, where.size() - 2));
    if (img.cols != g.cols() || img.rows != g.rows())
      throw InputError(w.file, w.line, field,
                       path.string() + " is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                           " but plan.geometry says " + std::to_string(g.cols()) + "x" + std::to_string(g.rows()));
    return img;
  };
  const cv::Mat img = load_plan_image("plan.image");
  // the points' gradient directions, when tileplan saved them (the edge polarity)
  cv::Mat grad;
  if (opt_.use_polarity && has_field(rec, "plan.gradient_image")) grad = load_plan_image("plan.gradient_image");
  return plan_edges_from_image(img, g, grad.empty() ? nullptr : &grad);
}

MatchResult FrameMatcher::match(Json& rec, const Where& w, long index, const Pose2& prior,
                                const std::optional<std::array<double, 9>>& prior_cov, FrameWorkspace& ws) const {
  cv::Mat gray;
  const PlanEdges e = edges_of(rec, w, index, prior.theta, ws.plan, floor_ ? &gray : nullptr);
  MatchResult r = match_frame(e, prior, opt_.match, &ws.match);
  if (floor_)
    refine_match_photometric(r, gray, *floor_, opt_.match, &ws.match.photo,
                             frame_pixel_format(rec, w) == PixelFormat::bayer_rggb8);
  r.prior_cov = prior_cov;
  rec["match"] = to_json(r, opt_.match);
  if (!opt_.overlay_dir.empty()) write_pictures(rec, index, e, r);
  return r;
}

void FrameMatcher::write_pictures(const Json& rec, long index, const PlanEdges& e, const MatchResult& r) const {
  const long frame = rec.contains("frame") && rec["frame"].is_number_integer() ? rec["frame"].get<long>() : index;
  char name[64];
  std::snprintf(name, sizeof name, "%06ld", frame);
  write_image(opt_.overlay_dir / (std::string("match-") + name + ".png"), match_overlay(e, r, opt_.match));
  const cv::Mat heat = modspace_heatmap(r);
  if (!heat.empty()) write_image(opt_.overlay_dir / (std::string("modspace-") + name + ".png"), heat);
}

}  // namespace tileloc
