#pragma once
// tilecalib build/check drivers: the whole of `tilecalib build` (picks -> table + reports) and
// `tilecalib check` (reprojection residuals of a table against picks; plan-view rendering of a
// snapshot through the table).
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/calib/calibration.hpp"
#include "tileloc/core/geometry.hpp"

namespace tileloc {

struct CalibBuildOptions {
  std::string picks;        // picks file ("-" = stdin)
  std::string out;          // calibration JSON path (sidecar next to it)
  std::string report;       // JSON report (points, s.d., rejected, fit, errors); empty = none
  std::string sd_map;       // heat map of per-point s.d. (PNG); empty = none
  std::string error_map;    // heat map of the table error vs --truth (PNG); empty = none
  std::string truth;        // true camera JSON (camera.json) or exact calibration (.json with format)
  bool image_size_given = false;
  bool timing = true;       // put "build_ms" in the report
  ReadPicksOptions read;
  GroupOptions group;
  BuildOptions build;
};
struct CalibBuildSummary {
  int points = 0, picks = 0, rejected = 0, snapshots = 0;
  double max_sd_u = 0, max_sd_v = 0;
  std::optional<TableError> error;
};
CalibBuildSummary run_calib_build(const CalibBuildOptions& opt);

// Loads the truth given to --truth: a camera JSON (tilesim camera.json) -> exact table over
// `plan`, or a tileloc-calib JSON (e.g. calib-exact.json) as is.
CalibTable load_truth_table(const std::string& path, const PlanGeometry& plan);

struct CalibCheckOptions {
  std::string calib;        // calibration JSON
  std::string picks;        // picks to check against (optional)
  std::string output = "-"; // residual records
  std::string snapshot;     // image to render through the table (optional)
  std::string plan_image;   // where to write the rendering
  bool grid_overlay = false;
  TileGrid grid;            // overlay lines (robot frame); the tile of the tile-slide test
  double max_residual = 0;  // > 0: exit 3 when the RMS residual exceeds it [px]
  ReadPicksOptions read;
};
struct CheckSummary {
  long picks = 0, outside = 0;
  ErrorStats residual_px;
  // The tile-slide test: the picks' RMS residual with their floor labels moved by one tile
  // (the best of +-x, +-y; over the picks covered both ways). A table whose labels slid by a
  // tile fits the moved labels better than the given ones.
  double slide_rms_px = NAN, slide_base_rms_px = NAN;  // moved; as labelled, same picks
  double slide_dx = 0, slide_dy = 0;  // the best move [m]
  long slide_picks = 0;
};
CheckSummary run_calib_check(const CalibCheckOptions& opt);

// The plan view of an image through the table: cv::remap with plan_to_image (invalid cells 0).
cv::Mat render_plan_view(const CalibTable& t, const cv::Mat& image);

}  // namespace tileloc
