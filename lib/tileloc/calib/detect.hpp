#pragma once
// tilecalib detect: finds the calibration points (dark tape squares on tile corners, or plain
// grout crossings) in snapshots, given their nominal floor positions, with sub-pixel refinement.
//
// Pass 1 predicts each point's pixel with a rough camera (the nominal one, or a homography/model
// fitted to a few initial picks), finds the darkest spot of the expected size within a search
// radius, and refines it by an iterated, exactly centred (fractional-window) darkness centroid.
// A planar model (calib.hpp) is then fitted to the pass-1 points (robustly); pass 2 re-predicts
// every point with it and refines again in a small radius. Points whose final position disagrees
// with the refitted model, or that lack contrast, are dropped and reported.
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/calib/calibration.hpp"
#include "tileloc/calib/camera.hpp"

namespace tileloc {

struct DetectOptions {
  double search_px = 20;       // pass-1 search radius (capped at 0.35 x the neighbour spacing)
  double refine_px = 3;        // pass-2 search radius
  double tape_size = 0.01;     // side of the tape square [m] (0: plain grout crossings)
  double min_contrast = 12;    // DN between the background and the darkest spot
  double max_residual = 1.5;   // px from the refitted model, else dropped
  double border_px = 3;        // points closer than this to the image border are skipped
};

struct DetectedPoint {
  Vec2 floor;
  cv::Point2d predicted, uv;
  double contrast = 0, residual = NAN;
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
                          cv::Point2d& out, double* contrast = nullptr);

std::vector<DetectedPoint> detect_points(const cv::Mat& img, const std::vector<Vec2>& nominal, const Predictor& pred,
                                         const TileGrid& grid, const DetectOptions& opt);

// The tile-grid corners (grid origin and periods in the robot frame) in an area of the floor.
std::vector<Vec2> grid_corners(const TileGrid& grid, double x_min, double x_max, double y_min, double y_max);

struct CalibDetectOptions {
  std::vector<std::string> snapshots;  // image files
  std::string frames;                  // or a frames file (its images)
  std::string points;                  // nominal points: unique (x, y) of a picks file
  std::string camera;                  // nominal camera JSON (default: the thesis camera)
  std::string init;                    // initial picks (a few) -> predictor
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
  long found = 0, missed = 0;
  ErrorStats truth_px;  // when truth is given
};
DetectSummary run_calib_detect(const CalibDetectOptions& opt);

}  // namespace tileloc
