#pragma once
// tilecalib detect: finds the calibration points (dark tape squares on tile corners) in
// snapshots and labels each with its floor point, or refuses.
//
// The labels come from a seed: a few hand picks (--init) or a rough camera (--camera; its height
// and pitch searched within +-25% for the view the nearest corners agree with). From the seed's
// nearest points outward, each ring of neighbours is predicted by the model fitted to the points
// accepted so far, searched within a third of the local corner spacing, refined (darkness
// centroid) and accepted when it keeps one spot per floor point and agrees with the refitted
// model; so the labels of far points follow from the near ones. A final pass with the final model
// picks up the rest. A snapshot is refused (RefusedError) when its points do not agree with one
// camera: too few or poorly spread points, a residual RMS over the bound, seed picks that disagree
// or whose labels could slide by a tile, a fitted camera far from --camera.
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/calib/calibration.hpp"
#include "tileloc/calib/camera.hpp"

namespace tileloc {

struct DetectOptions {
  double search_px = 20;       // search radius around a prediction (capped at 0.35 x the spacing)
  double refine_px = 3;        // final pass: search radius around the final model's prediction
  double tape_size = 0.01;     // side of the tape square [m]
  double min_contrast = 12;    // DN between the background and the darkest spot (growth)
  double final_contrast = 6;   // DN, final pass (the prediction is then within a pixel)
  double noise_sigmas = 1.6;   // a spot is darker than its ring by this many pixel noise s.d.
  double final_noise_sigmas = 1.2;  // the same in the final pass
  double max_residual = 1.5;   // px from the refitted model, else dropped
  double min_spacing_px = 6;   // corners seen closer together than this are not searched
  double border_px = 3;        // points closer than this to the image border are skipped
  // Refusal bounds.
  double max_rms = 0.8;        // px: RMS residual of the accepted points against the final model
  int min_points = 12;         // accepted points per snapshot
  double min_spread = 0.12;    // convex hull of the points / image area
  double camera_tolerance = 0.25;  // fitted height and pitch within this fraction of --camera's
};

struct DetectedPoint {
  Vec2 floor;
  cv::Point2d predicted, uv;
  double contrast = 0, residual = NAN;
  double spacing = 0;  // px to the nearest neighbouring corner, as predicted
  bool found = false;
  std::string reason;  // why not found
};

// A predictor floor -> pixel: a camera model, or a planar model fitted to initial picks.
struct Predictor {
  std::optional<CameraModel> camera;
  std::optional<PlanarModel> model;
  bool predict(Vec2 f, cv::Point2d& uv) const;
};
// Fits a predictor to initial picks: a homography for 4-7 points, the planar model for 8 or more.
Predictor predictor_from_picks(const std::vector<Pick>& picks, int width, int height);

// Refines one point near `start`: iterated darkness centroid in a window of half-size `half`
// (pixels), exactly centred on the current estimate. Returns false without contrast.
bool refine_dark_centroid(const cv::Mat& img, cv::Point2d start, double half, double min_contrast,
                          cv::Point2d& out, double* contrast = nullptr, double noise_sigmas = 2.5);

// Searches one point (d.floor) near its prediction; fills predicted, spacing, uv, found, reason.
void detect_one(const cv::Mat& img, DetectedPoint& d, const Predictor& pred, const TileGrid& grid,
                const DetectOptions& opt, double radius, double min_contrast);

// The seed of one snapshot: a predictor and the floor points to grow from (nearest first).
struct DetectSeed {
  Predictor predictor;
  std::vector<Vec2> anchors;
};
struct SnapshotDetection {
  std::vector<DetectedPoint> points;  // one per nominal point
  std::optional<PlanarModel> model;   // fitted to the found points
  FitReport fit;
  int dropped = 0;                    // accepted, then dropped for disagreeing with the model
  int found() const;
};
// Grows the detections from the seed (see the header comment). No refusal here.
SnapshotDetection detect_points(const cv::Mat& img, const std::vector<Vec2>& nominal, const DetectSeed& seed,
                                const TileGrid& grid, const DetectOptions& opt);

// Dark spots anywhere in the image (local minima of a 3x3 mean, darker than their surroundings
// by min_contrast and by 3 noise s.d.), for the camera search.
std::vector<cv::Point2d> find_dark_spots(const cv::Mat& img, double min_contrast);
// The rough camera's height and pitch searched over +-`range` for the view in which the most of
// the nearest visible corners have a dark spot within a quarter of their spacing.
struct CameraSearch {
  CameraModel camera;
  int matched = 0, tried = 0;
  std::vector<Vec2> matched_floor;
};
CameraSearch search_camera(const CameraModel& rough, const std::vector<cv::Point2d>& spots,
                           const std::vector<Vec2>& nominal, const TileGrid& grid, double range = 0.25);
// The mounted camera (focal length, k1, k2, position, angles; centre kept) fitted to labelled
// points from a starting camera.
CameraModel fit_mounted_camera(const CameraModel& start, const std::vector<Vec2>& floor,
                               const std::vector<cv::Point2d>& pixels, double* rms_px = nullptr);

// The tile-grid corners (grid origin and periods in the robot frame) in an area of the floor.
std::vector<Vec2> grid_corners(const TileGrid& grid, double x_min, double x_max, double y_min, double y_max);

struct CalibDetectOptions {
  std::vector<std::string> snapshots;  // image files
  std::string frames;                  // or a frames file (its images)
  std::string points;                  // nominal points: unique (x, y) of a picks file
  std::string camera;                  // rough camera JSON (default: the thesis camera)
  std::string init;                    // initial picks (4 or more points) -> the seed
  std::string out = "-";
  std::string truth;                   // exact picks (tilesim picks-truth.jsonl) to report accuracy
  std::string report;
  TileGrid grid;
  double x_min = 0.3, x_max = 4.0, y_min = -2.0, y_max = 2.0;
  DetectOptions detect;
  bool skip_invalid = false;
  std::string root;
};
struct DetectSummary {
  long found = 0, missed = 0, dropped = 0, init_dropped = 0;
  ErrorStats truth_px;  // when truth is given
  long truth_points = 0, truth_found = 0;
};
// Throws RefusedError (exit 7) when a snapshot's points do not agree with one camera; writes
// nothing then.
DetectSummary run_calib_detect(const CalibDetectOptions& opt);

}  // namespace tileloc
