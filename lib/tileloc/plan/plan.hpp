#pragma once
// The plan-view stage (thesis 3.3 and 4.4): edge pixels of a camera frame -> robot-frame floor
// points through the calibration table.
//
// Instead of remapping the whole edge image into the plan raster (cv::remap of ~0.9 M cells),
// only the edge pixels are mapped, through CalibTable::image_to_floor (pixels without a floor
// point, NaN, are skipped). With PlanOptions::weight_area each point carries the number of plan
// cells its pixel covers (|det J| / cell^2, J = local Jacobian of image -> floor), so the votes
// add up as those of a full remap; by default every edge pixel is one vote.
#include <filesystem>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/calib/table.hpp"
#include "tileloc/plan/edges.hpp"
#include "tileloc/plan/plan_edges.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

struct PlanOptions {
  EdgeOptions edges;
  bool weight_strength = false;  // multiply the vote by min(1, strength / high threshold)
  bool weight_area = false;      // multiply the vote by the pixel's floor area in plan cells
  bool gradients = false;        // PlanEdges::gradient: each point's floor-frame gradient direction
};

struct PlanStats {
  EdgeThresholds thresholds;   // thresholds applied
  long image_edges = 0;        // edge pixels in the image (after the mask)
  long off_floor = 0;          // edge pixels without a floor point (NaN in image_to_floor)
  long direction_rejected = 0; // dropped by the direction filter
  long plan_edges = 0;         // points handed on
  double edges_ms = 0;         // edge detection (in the fused sobel path: edges + mapping)
  double plan_ms = 0;          // mapping to the floor
};

// A calibration table made ready for plan_edges: what the fused pass derives from the table
// (which pixels have a floor point, as bit rows; with gradients, the image-to-floor Jacobian per
// 8x8 pixel block for the points' floor gradients), computed once here (a few ms). Read-only
// afterwards, so threads share one. It refers to calib, which must outlive it unchanged.
class PlanTable {
 public:
  // gradients: also build what PlanOptions::gradients needs (plan_edges throws std::logic_error
  // for such options on a table built without).
  explicit PlanTable(const CalibTable& calib, bool gradients = true);
  ~PlanTable();
  PlanTable(PlanTable&&) noexcept;
  PlanTable& operator=(PlanTable&&) noexcept;
  const CalibTable& calib() const { return *calib_; }

  struct Derived;  // defined in plan.cpp
  const Derived& derived() const { return *derived_; }

 private:
  const CalibTable* calib_;
  std::unique_ptr<const Derived> derived_;
};

// One thread's reusable buffers for the plan stage, owned by the caller and never shared between
// threads: a loop over frames through one workspace touches no fresh memory in steady state.
struct PlanWorkspace {
  cv::Mat smoothed;                        // the fused pass: the smoothed image
  std::vector<int16_t> parts;              // its rows' horizontal Sobel parts
  std::vector<uint64_t> acc, strong, tmp;  // its accepted and strong bit rows
  EdgeMap edges;                           // the other detectors' edge map
  cv::Mat plan_image, gradient_image;      // PlanRunner's --save-plan images
};

// Gray frame -> plan-view edge points, into out, whose buffers are reused. The sobel detector
// runs as one fused integer pass (gradient, dual threshold, mask, strong-edge guard, table lookup)
// whose points, weights and counts equal those of detect_edges() + plan_edges_from_map() bit for
// bit; other detectors go through detect_edges().
// Throws InputError when the image size does not match the table (or the mask).
void plan_edges(const cv::Mat& gray, const PlanTable& table, const PlanOptions& opt, PlanWorkspace& ws,
                PlanEdges& out, PlanStats* stats = nullptr);
// The same with a PlanTable and a workspace of its own (a few ms more per call: for one-off use).
PlanEdges plan_edges(const cv::Mat& gray, const CalibTable& calib, const PlanOptions& opt,
                     PlanStats* stats = nullptr);
// An edge map (any detector) -> plan-view edge points.
PlanEdges plan_edges_from_map(const EdgeMap& edges, const PlanTable& table, const PlanOptions& opt,
                              PlanStats* stats = nullptr);
// The same with a PlanTable of its own.
PlanEdges plan_edges_from_map(const EdgeMap& edges, const CalibTable& calib, const PlanOptions& opt,
                              PlanStats* stats = nullptr);

// The gray plan view (bilinear cv::remap through plan_to_image), CV_8UC1 plan rows x cols,
// 0 where a cell sees no floor. For previews.
cv::Mat plan_view_gray(const cv::Mat& gray, const CalibTable& calib);

// "none", "strength", "area" or "strength+area" for the options' weighting.
std::string weight_name(const PlanOptions& o);

// The tileplan stage on frame records: load the frame's image as gray, plan_edges, optional
// plan-view edge image and gray preview, and the "plan" object (see tileplan(1), RECORD FORMAT).
struct PlanRunOptions {
  PlanOptions plan;
  BayerMethod bayer = BayerMethod::direct;
  // With plan.edges.direction_tolerance > 0 the heading comes from each record's prior.theta.
  std::filesystem::path save_plan_dir;  // empty: do not write plan-view edge images
  std::filesystem::path preview_dir;    // empty: no gray plan-view previews
  bool timing = true;                   // put "time_ms" in the plan object
  std::string calib_name = "calibration";  // for messages
};

class PlanRunner {
 public:
  // Creates the output directories (IoError when that fails) and the PlanTable of calib, which
  // must outlive the runner unchanged. process() is const: threads share one runner, each with
  // its own workspace.
  PlanRunner(const CalibTable& calib, PlanRunOptions opt);
  // Adds (or replaces) rec["plan"], keeping every other field; returns the edge points.
  // index: the record's position in its input (names the images when the record has no
  // "frame"). Paths in rec resolve against base_dir, and the written image paths are stored
  // relative to it. Throws InputError "file:line: field: ..." for bad records/images.
  // heading: the robot's world heading for the direction filter; NaN = the record's prior.theta.
  // gray: when given, receives the frame's gray image (tilematch's photometric refinement).
  PlanEdges process(Json& rec, const Where& w, const std::filesystem::path& base_dir, long index, PlanWorkspace& ws,
                    double heading = std::numeric_limits<double>::quiet_NaN(), cv::Mat* gray = nullptr) const;

 private:
  const CalibTable& calib_;
  PlanRunOptions opt_;
  PlanTable table_;
};

// p relative to base when both are on the same root (lexically, after making them absolute),
// else p absolute. Generic (forward-slash) form.
std::string path_relative_to(const std::filesystem::path& p, const std::filesystem::path& base);

}  // namespace tileloc
