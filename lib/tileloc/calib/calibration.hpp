#pragma once
// Floor calibration from picks (tilecalib build): reading picks, grouping the same floor point
// across snapshots, averaging, per-point standard deviations, robust outlier rejection, and the
// two ways of filling the dense CalibTable:
//  - bilinear: the thesis's method, bilinear interpolation inside each tile-corner quad whose four
//    corners were picked (inverse bilinear per quad for image -> floor);
//  - model: a fitted planar model (floor homography + radial/tangential distortion about a fitted
//    centre; exactly the pinhole + OpenCV distortion model restricted to the floor plane), used to
//    interpolate and to extrapolate a little past the outer picked points.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

class CameraModel;

// One picked point: pixel (u, v) (integer = pixel centre) of robot-frame floor point (x, y) [m].
struct Pick {
  std::string snapshot;  // as written in the record
  double u = 0, v = 0, x = 0, y = 0;
  Where where;  // file and line of the record
};

struct ReadPicksOptions {
  bool skip_invalid = false;     // bad records become counted warnings
  std::string root;              // base directory for snapshot paths (default: the picks file's)
  bool check_snapshots = true;   // the snapshot file must exist
};
// Reads a picks file (tileloc-records(5)); throws InputError for bad records, unknown snapshots.
std::vector<Pick> read_picks(const std::string& path, const ReadPicksOptions& opt = {});
Json pick_to_json(const Pick& p);

struct OutlierOptions {
  // Each snapshot's picks are first aligned to the points' medians by a homography of the image
  // (a robot re-aligned a little differently moves all its picks coherently: that is alignment
  // error, reported per snapshot, not a bad pick). A pick is then rejected when its aligned
  // distance to its point's median pixel exceeds
  // max(sigma * robust_sd, min_px); robust_sd = max(the point's, the pooled one) from the
  // median distance (Rayleigh: median = 1.1774 sd),
  // corrected for the n-1 degrees of freedom left after taking the point's median. sigma <= 0 disables rejection.
  double sigma = 5.0;
  double min_px = 2.0;
};

struct GroupOptions {
  double merge_distance = 0.005;  // picks of floor points closer than this are the same point [m]
  OutlierOptions outliers;
};

struct RejectedPick {
  Pick pick;
  double distance = 0;   // px from the point's median
  double threshold = 0;  // px
};

// A floor point with all its picks.
struct CalibPoint {
  double x = 0, y = 0;           // floor position [m] (mean of the grouped picks' x, y)
  double u = 0, v = 0;           // mean pixel over the kept picks
  double sd_u = NAN, sd_v = NAN; // sample standard deviation (n-1) of the kept picks; NaN if n < 2
  double median_u = 0, median_v = 0;
  int n = 0;                     // kept picks
  int n_rejected = 0;
  std::vector<double> us, vs;    // kept pick pixels
  std::vector<std::string> snapshots;
};

struct SnapshotStats {
  std::string snapshot;
  int picks = 0, rejected = 0;
  bool aligned = false;      // enough picks (8) for the alignment homography
  double shift_rms = 0;      // RMS displacement of its picks from the medians, raw [px]
  double residual_rms = 0;   // RMS after the alignment homography [px]
};

struct PointSet {
  std::vector<CalibPoint> points;
  std::vector<RejectedPick> rejected;
  std::vector<SnapshotStats> snapshot_stats;  // sorted by name
  int snapshots = 0;
  double pooled_sd = 0;  // robust per-axis pick s.d. after alignment, over all points [px]
};

// Groups, rejects outliers, averages. Deterministic (points sorted by x, then y).
PointSet group_picks(const std::vector<Pick>& picks, const GroupOptions& opt = {});

// The planar model: floor (x, y) -> normalized floor (xn = (x - mx)/sc, yn = (y - my)/sc)
// -> q = dehom(H [xn yn 1]) (H(2,2) = 1) -> distortion d(q) (k1, k2, k3, p1, p2 as OpenCV)
// -> pixel = s * d(q) + (cx, cy). s is a fixed scale (the nominal focal length); the fit absorbs it.
struct PlanarModel {
  double mx = 0, my = 0, sc = 1;
  std::array<double, 9> H{1, 0, 0, 0, 1, 0, 0, 0, 1};
  double s = 400, cx = 0, cy = 0;
  double k1 = 0, k2 = 0, k3 = 0, p1 = 0, p2 = 0;
  double r2_max = 4.0;  // largest usable squared radius of q (past it the polynomial may fold)
  int image_width = 0, image_height = 0;

  // Floor -> pixel; false behind the camera, past r2_max or outside the image (+margin).
  bool floor_to_pixel(Vec2 f, cv::Point2d& uv, double margin = 0.0) const;
  // Pixel -> floor; false when the pixel does not see the floor.
  bool pixel_to_floor(cv::Point2d uv, Vec2& f) const;
  cv::Point2d distort(cv::Point2d q) const;
  cv::Point2d undistort(cv::Point2d qd) const;
  Json to_json() const;
  static PlanarModel from_json(const Json& j);
};

struct FitOptions {
  bool distortion = true;    // fit k1, k2 (and p1, p2 when tangential)
  bool tangential = true;
  bool k3 = false;
  double centre_prior_px = 60;  // weak prior keeping (cx, cy) near the image centre
};
struct FitReport {
  double rms_px = 0, max_px = 0;
  int points = 0;
  bool converged = false;
  std::vector<double> residuals;  // px, per point
};
// Fits the planar model to floor/pixel pairs (at least 8 points; 4 for distortion = false, which
// is a pure homography). Throws InputError when there are too few points or the fit fails.
PlanarModel fit_planar_model(const std::vector<Vec2>& floor, const std::vector<cv::Point2d>& pixels,
                             int image_width, int image_height, const FitOptions& opt = {},
                             FitReport* report = nullptr);

enum class CalibMethod { bilinear, model };
const char* method_name(CalibMethod m);
CalibMethod parse_method(const std::string& s);  // throws UsageError

struct BuildOptions {
  CalibMethod method = CalibMethod::model;
  PlanGeometry plan;
  TileGrid grid;      // periods = spacing of the corner grid used by the bilinear method
  int image_width = 0, image_height = 0;  // 0 = from the snapshots (or 640x480 when unknown)
  double extrapolate = 0.15;  // model: how far past the convex hull of the points [m]
  FitOptions fit;
};

struct BuildResult {
  CalibTable table;
  std::optional<PlanarModel> model;
  FitReport fit;
  int quads = 0;               // bilinear: complete quads
  int off_grid_points = 0;     // bilinear: points not on the corner grid (ignored by it)
};

// Builds the dense table from averaged points. Throws InputError when there are too few points
// for the method (bilinear: no complete quad; model: fewer than 8 points).
BuildResult build_calibration(const PointSet& points, const BuildOptions& opt);

// Error of a table against the truth (normally CalibTable::from_camera of the true camera).
struct ErrorStats {
  long n = 0;
  double mean = 0, rms = 0, p95 = 0, max = 0;
  Json to_json() const;
};
struct TableError {
  ErrorStats plan_px;     // |plan_to_image - truth| over cells valid in both [px]
  ErrorStats image_mm;    // |image_to_floor - truth| over pixels valid in both [mm]
  long plan_valid_truth = 0, plan_valid_table = 0, plan_valid_both = 0;
  long plan_only_table = 0;   // valid in the table but not in the truth (guessed cells)
  long image_valid_both = 0;
  cv::Mat plan_error;     // CV_32F, plan raster, px (NaN where not valid in both)
  Json to_json() const;
};
TableError compare_tables(const CalibTable& table, const CalibTable& truth);
ErrorStats error_stats(std::vector<double> v);

// Sub-cell lookup of plan_to_image at a floor point (bilinear between cell centres); false when
// any of the four cells is invalid or the point is outside the plan.
bool table_floor_to_pixel(const CalibTable& t, Vec2 f, cv::Point2d& uv);

// Pictures. A heat map of per-point standard deviations (u and v panels, like the thesis's
// figures 4-5) and a heat map of a plan-raster error (px), both as 8-bit BGR images.
cv::Mat render_sd_heatmap(const PointSet& ps, const PlanGeometry& plan);
cv::Mat render_error_map(const cv::Mat& plan_error, const PlanGeometry& plan, const std::string& title);

// The JSON report of the points (the per-point table) and rejected picks.
Json points_report(const PointSet& ps);

}  // namespace tileloc
