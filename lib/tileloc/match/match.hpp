#pragma once
// The per-frame template matcher (thesis sections 4.5-4.8): plan-view edge points + prior ->
// grid heading and offsets -> world pose, with the three confidence functions that tilecred
// scores. Steps:
//  1. windowed Hough (hough.hpp) for the two line families, centred on the prior heading:
//     x lines (x_w = const) have normal angle -theta, y lines (y_w = const) 90 deg - theta, so
//     the windows resolve the 90/180 degree symmetries directly;
//  2. mod space with the band normalization (modspace.hpp);
//  3. heading = argmax of C_x(theta) + C_y(theta), parabolic sub-bin; offsets = argmax of the
//     cyclically smoothed M(r, theta*) of each family, parabolic sub-cell;
//  4. refinement: robust (Tukey) least squares of the rigid grid (heading + two offsets) on the
//     edge points within `inlier_band` of the grid lines, Newton steps;
//  5. the pose alias nearest the prior (pose.hpp).
// Distracter lines are handled before matching: the band normalization of the mod space
// (modspace.hpp) and the strong-edge guard of the edge stage (edge_guard.hpp), which removes the
// shoulder bands of wall feet, baseboards, tape and strips.
#include <array>
#include <limits>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include "tileloc/match/confidence.hpp"
#include "tileloc/match/evidence.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/match/hough.hpp"
#include "tileloc/match/modspace.hpp"
#include "tileloc/match/photometric.hpp"
#include "tileloc/plan/plan_edges.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

// How the refinement models a grout line's edge points (match.cpp, refine_pair).
enum class LineModel {
  single,     // one line through all of them
  edge_pair,  // two edges at +-h from the line's centre, h fitted per family
};

// When the matched pose is refined on the gray image (photometric.hpp; only where the image is
// at hand: tilematch --calib).
enum class PhotometricMode {
  off,
  automatic,  // where the edge fit is weak: a family's grid-line contrast below photo_contrast,
              // the image's noise (image_noise()) above photo_noise, or a family's edge polarity
              // below photo_polarity
  always,
};

// The matcher's length defaults at a 12 in tile (kReferenceTile); other tiles get them scaled by
// their shorter side (tile_lengths.hpp). As fractions of the tile: smoothing 0.059, inlier band
// 0.082, pair band 0.049.
struct MatchLengths {
  static constexpr double smooth = 0.018;       // m, about a grout line's two edges
  static constexpr double inlier_band = 0.025;  // m
  static constexpr double pair_band = 0.015;    // m
};

struct MatchOptions {
  TileGrid grid;
  double window = deg2rad(2.0);       // half-width of the heading window around the prior (rad)
  double theta_step = deg2rad(0.1);   // heading bin (rad)
  int hough_stride = 1;               // heading search on every n-th point only (speed); the
                                      // offsets and the refinement always use all points
  double rho_step = 0;                // wanted rho bin (m); 0 = the plan cell. The bin used is
                                      // P / round(P / rho_step), so that it divides the period.
  bool weighted = false;              // vote with the edge strength instead of 1
  double alpha = 0.5;                 // band normalization weight
  // The lengths below left at kFromTile follow the tile (resolve_tile_lengths): their value at a
  // 12 in tile (MatchLengths) scaled by the tile's shorter side.
  double smooth = kFromTile;          // m: triangular cyclic smoothing half-width of the offset
                                      // functions (about the grout line width; 0 = none)
  bool refine = true;                 // least-squares refinement on the inlier points
  double inlier_band = kFromTile;     // m: points within this of a grid line are inliers
  int refine_iterations = 10;         // most steps per pass (Newton: usually 2-3; see tilematch(1))
  int refine_passes = 2;              // inlier selections (each around the previous estimate)
  LineModel line_model = LineModel::edge_pair;  // the last pass's model of a grout line's points
  double pair_band = kFromTile;       // m: edge-pair model: Tukey band of |d| - h
  bool balance_sides = true;          // single-line model: offsets where both edges of the lines weigh alike
  size_t min_points = 20;             // fewer edge points: no result
  bool keep_modspace = false;         // keep the mod spaces in the result (for pictures)
  bool timing = true;                 // put "time_ms" in the JSON
  PhotometricMode photometric = PhotometricMode::automatic;
  // automatic: refine when a family's contrast is below this. 1.8 refines 8% of the tilesim
  // loop's frames and 42% of the noise preset's (noise position error RMS 1.5-1.8 mm, against
  // 1.3-1.6 at 2.0, which refines 15-20% of the loop); every refined frame costs about 1 ms,
  // and the share refined moves the median time per frame.
  double photo_contrast = 1.8;
  // automatic: refine also when the gray image's noise is above this (gray levels, image_noise());
  // 0 = never for the noise. Under noise the edge fit can be 7-9 mm and 0.5 deg off on a frame
  // whose edges still stand out (contrast 1.9-2.1; tilesim noise preset, read noise 5-9 DN);
  // 1.6 refines the noise preset's frames from a read noise of about 3.5 DN up, and no frame of
  // the other presets (at most 1.32).
  double photo_noise = 1.6;
  // automatic: refine also when a family's edge polarity, oriented as the grout (the sign of the
  // two families' sum), is below this; -1 = never for the polarity. Such a family's fit sits
  // partly on edges that are not the grout's (a wall's, a strip's), and the heading, which the
  // fit takes from both families, leans with it: on the tilesim runs (seeds 1, 4-7) three of the
  // four trusted headings more than 0.3 deg off, none refined, had a family at 0.13-0.39, and
  // the refinement brought the worst (0.53 deg, a wall over a third of the view) to 0.02 deg.
  // 0.4 refines 1% of the loop's frames and 7% of the distracter preset's.
  double photo_polarity = 0.4;
  PhotometricOptions photo;
};

struct MatchTimes {
  double hough = 0, modspace = 0, refine = 0, photometric = 0, total = 0;  // ms
};

struct MatchResult {
  bool ok = false;
  std::string reason;                  // why not ok
  std::vector<std::string> flags;      // warnings that do not make the result unusable
  Pose2 prior;
  // The prior's error covariance (row-major x, y, theta; m^2, m rad, rad^2) when the caller
  // knows it (tilematch's tracking mode); the match itself does not use it, the credibility
  // test's prior gate does.
  std::optional<std::array<double, 9>> prior_cov;
  Pose2 pose;                          // world pose (valid when ok or has_conf)
  double heading = 0;                  // pose.theta folded to the grid's symmetry
  double offset_x = 0, offset_y = 0;   // mod-space offsets in [0, P)
  bool has_conf = false;
  ConfidenceFunction conf_theta, conf_x, conf_y;
  size_t points = 0;                   // edge points used
  size_t inliers_x = 0, inliers_y = 0; // refinement inliers
  double residual_rms = 0;             // m, of the inliers after refinement
  double edge_offset_x = 0, edge_offset_y = 0;  // m, edge-pair model: fitted h per family (0: not used)
  double theta_coarse = 0;             // heading before refinement
  // Grid-line contrast per family (match.cpp, line_evidence): density of the points on the
  // fitted edges over that of the clutter beside the lines; NaN without refinement.
  double contrast_x = std::numeric_limits<double>::quiet_NaN();
  double contrast_y = std::numeric_limits<double>::quiet_NaN();
  // Edge polarity per family (line_evidence), in [-1, 1]: + when the fitted edges' gradients
  // point away from their lines (dark lines); NaN without refinement or point gradients.
  double polarity_x = std::numeric_limits<double>::quiet_NaN();
  double polarity_y = std::numeric_limits<double>::quiet_NaN();
  // Standard errors of the refined heading (rad) and offsets (m) and the correlations of the
  // world x, y, theta errors, from the fit's robust covariance with the points taken as
  // independent (match.cpp, fit_sigmas); NaN without refinement.
  FitUncertainty uncertainty;
  // The photometric refinement, when it was tried (refine_match_photometric): when ok, `pose`
  // is its pose and tilecred takes its uncertainty instead of the edge fit's.
  std::optional<PhotometricResult> photometric;
  // Why refine_match_photometric refined ("always", "contrast", "noise", "polarity"); null when
  // it did not.
  const char* photo_trigger = nullptr;
  // The gray image's noise (image_noise()) when refine_match_photometric measured it (the
  // automatic mode's second trigger); NaN otherwise.
  double image_noise = std::numeric_limits<double>::quiet_NaN();
  MatchTimes time;
  std::shared_ptr<ModSpace> modspace_x, modspace_y;  // when keep_modspace
};

// Reusable buffers (one per thread) so that a frame allocates nothing in steady state.
struct MatchWorkspace {
  HoughPoints pts, sub;
  HoughWindow hx, hy, hx1, hy1;
  ModSpace mx, my, mx1, my1;
  std::vector<float> in_x, in_y, in_w;  // refinement inliers
  std::vector<float> in_g;              // final pass: sign of their gradient along their family's normal
  std::vector<double> side_hist;        // side balance: binned residuals of one family
  PhotometricWorkspace photo;           // refine_match_photometric
};

// The options with every length left at kFromTile set from the tile (o.grid), the photometric
// ones too (resolve_tile_lengths(PhotometricOptions, TileGrid)); match_frame() does this itself.
MatchOptions resolve_tile_lengths(const MatchOptions& o);

// Checks the options, their lengths as resolve_tile_lengths() sets them (throws UsageError naming
// the option).
void validate(const MatchOptions& o);

// "off", "auto", "always" and back (UsageError for other names).
std::string to_string(PhotometricMode m);
PhotometricMode parse_photometric_mode(const std::string& name);

MatchResult match_frame(const PlanEdges& edges, const Pose2& prior, const MatchOptions& opt,
                        MatchWorkspace* ws = nullptr);

// The photometric refinement of an ok match on its frame's gray image, as the options' mode
// says: replaces m.pose (and m.heading) when it succeeds, records what it did in m.photometric
// either way (a failed refinement keeps the edge fit's pose and says why). demosaiced: the gray
// image is a Bayer frame's conversion (for image_noise()).
void refine_match_photometric(MatchResult& m, const cv::Mat& gray, const FloorPixels& floor, const MatchOptions& opt,
                              PhotometricWorkspace* ws = nullptr, bool demosaiced = true);

// A "no result" match object for a frame that could not be matched.
MatchResult no_result(const Pose2& prior, const std::string& reason);


}  // namespace tileloc
