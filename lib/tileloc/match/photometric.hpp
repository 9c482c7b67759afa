#pragma once
// Photometric refinement of a matched pose: the grout lines located in the gray camera image
// itself, not in its thresholded edges.
//
// The edge stage keeps only the pixels whose smoothed gradient passes two thresholds, so most of
// what the image knows about a grout line's position is thrown away before matching; under
// sensor noise the edge fit is off by several millimetres and tenths of a degree. The grout
// lines are, however, dips (or ridges) of brightness a few millimetres wide that thousands of
// pixels see. Starting from the edge fit's pose, every floor pixel near a predicted grout line
// is binned by its signed distance d from that line, per slice of the line (a stretch of
// `slice` metres along it). Each slice's mean-brightness profile is fitted with
//   g(d) = a + b d - A exp(-(d - c)^2 / (2 s^2)),
// a linear background (vignetting, the two tiles' brightness) and a Gaussian dip at c whose
// width s follows from the nominal grout width and the pixels' footprint on the floor. A
// slice's c is where the pose puts the line wrong by, in world coordinates: for a line of the
// x family (x_w = const) c = -dX + dTheta (y_w - Y), for the y family c = -dY - dTheta (x_w - X).
// A robust (Tukey) weighted least-squares fit of (dX, dY, dTheta) over all slices, weighted by
// each c's standard error, then moves the pose. The dips are fitted where they are, so one
// binning round is enough unless the lines moved by a sizeable part of the window somewhere in
// view; then a second round re-bins the pixels around the moved lines (one round only: noise
// preset position RMS 0.57 -> 1.06 mm). Slices a distracter disturbs (a tape strip beside a
// grout line, a stain) disagree with the others and lose their weight. A dark band lying along a
// predicted line (a wall's baseboard, tape on a line) would not: its slices agree with each
// other and their deep dips have the smallest errors of all, so slices several times deeper than
// the median one are left out before the fit (PhotometricOptions::deep_dip).
//
// Measured on the tilesim presets (seeds 1 and 4; frames the edge fit got within 1/2 in and
// 0.5 deg), position / heading error RMS: loop 0.48-0.50 mm / 0.015-0.016 deg (edge fit 1.8-2.2
// mm / 0.07-0.09), static 0.31-0.41 / 0.011-0.018, noise (read noise up to 12 DN) 0.57-0.68 /
// 0.024-0.030 (edge fit 3.3-4.5 / 0.11-0.15). Every pixel instead of a checkerboard: the same;
// 1 mm bins instead of 0.5: the same to 0.05 mm; only pixels with a footprint under 6 mm: heading
// RMS up to twice as large (the far field's lever arm). Costs about 1 ms per frame on the
// development machine (binning 0.3-0.45 ms per round, the dip fits 0.2-0.3).
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/match/evidence.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/core/tile_lengths.hpp"

namespace tileloc {

// The lengths of PhotometricOptions at a 12 in tile (kReferenceTile), scaled by the tile's shorter
// side for other tiles (as fractions: window 0.049, bin 0.0016, slice 0.49, grout width 0.0098).
struct PhotometricLengths {
  static constexpr double window = 0.015;       // m
  static constexpr double bin = 0.0005;         // m
  static constexpr double slice = 0.15;         // m
  static constexpr double grout_width = 0.003;  // m
};

// The lengths left at kFromTile follow the tile (resolve_tile_lengths).
struct PhotometricOptions {
  double window = kFromTile;       // m: half-width of each line's profile (|d| < window)
  double bin = kFromTile;          // m: profile bin
  double slice = kFromTile;        // m: length of a slice along its line
  double grout_width = kFromTile;  // m: nominal grout width (with the footprint: the dip's width)
  int iterations = 2;          // binning rounds at most (another only when the lines moved)
  int sample = 2;              // 1: every floor pixel, 2: every other one (a checkerboard)
  int min_slices = 3;          // per family; fewer: no photometric result
  int min_slice_pixels = 30;   // a slice with fewer pixels is not fitted
  // A slice whose dip is more than deep_dip times as deep as the median slice's is not grout
  // (a wall's baseboard, a tape strip along a line) and is left out; 0 = keep every slice.
  double deep_dip = 4.0;
};

// The options with every length left at kFromTile set from the tile: its PhotometricLengths
// value scaled by the grid's shorter side.
PhotometricOptions resolve_tile_lengths(const PhotometricOptions& o, const TileGrid& grid);

// Throws UsageError naming the option; lengths still at kFromTile are checked as `grid` sets them.
void validate(const PhotometricOptions& o, const TileGrid& grid = TileGrid{});

// The pixel noise of an 8-bit gray image (a standard deviation, in gray levels), from the
// median of |p(u-1) - 2 p(u) + p(u+1)| along every row_step-th row: a second difference cancels
// the floor's shading and a tile's gradual brightness, the median ignores the grout lines and
// edges, and for white noise the second difference's standard deviation is sqrt(6) sigma. The
// median is interpolated within its histogram bin, since the noise of a good camera is about
// one gray level. What a single frame cannot tell apart from noise is texture at the pixel
// scale, and a Bayer conversion (demosaiced) smooths both away in part; a frame that is gray
// from the camera is smoothed alike (the 3x3 binomial) before it is measured, so that both kinds
// of frame read alike (a tilesim loop frame: 1.35 gray, 1.30 Bayer; 7.3 unsmoothed). The value
// is a level to compare one camera's frames by rather than the sensor's noise, which the
// smoothing has reduced. On the tilesim presets' Bayer frames: 1.09-1.32 on every floor but the
// noise preset's, whose read noise of 0.5 to 12 DN gives 0.90 to 3.0.
double image_noise(const cv::Mat& gray, bool demosaiced = true, int row_step = 16);

// The calibration's floor pixels in a compact form, built once per table: the robot-frame floor
// point of each pixel that sees the floor (all of them, or a checkerboard of them), and a coarse
// map of the pixels' footprint on the floor (the mean of J J^T, J = d floor / d (u, v), per
// cell of `kFootprintCell`), which sets how much a pixel blurs a line.
struct FloorPixels {
  static constexpr double kFootprintCell = 0.05;  // m
  int width = 0, height = 0;
  std::vector<int32_t> index;  // pixel v * width + u
  std::vector<float> x, y;     // robot frame, m
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // m: bounds of the points
  int map_cols = 0, map_rows = 0;
  std::vector<float> map_xx, map_xy, map_yy;  // footprint J J^T per map cell, m^2 (0: no pixel)
  double mean_xx = 0, mean_xy = 0, mean_yy = 0;  // over all pixels (for cells without any)
  static FloorPixels from_calib(const CalibTable& calib, int sample = 2);
  size_t size() const { return index.size(); }
  // The footprint variance along the robot-frame unit direction (nx, ny) at (x, y), m^2.
  double footprint(double x, double y, double nx, double ny) const;
};

struct PhotometricResult {
  bool ok = false;
  std::string reason;          // why not ok
  Pose2 pose;                  // refined world pose (the start pose when not ok)
  Pose2 shift;                 // pose - start (x, y in m, theta in rad)
  FitUncertainty uncertainty;  // of the refined pose: standard errors and correlations
  int slices_x = 0, slices_y = 0;  // slices fitted per family (last round)
  double weight_used = 0;      // fraction of the slices' weight the robust fit kept (last round)
  int rounds = 0;              // binning rounds done
  // per family, the median slice's dip depth (PhotometricSlice::depth in gray levels times mm,
  // signed as the grout; last round): alike for both families where the pose puts both on their
  // grout lines (tilecred's grout-depth balance)
  double depth_x = 0, depth_y = 0;
  double time_ms = 0;
};

// One slice's dip as the robust fit saw it: its centre c (m, where the pose puts the line wrong
// by), c's variance (m^2), the along-line lever of the heading (m), the amplitude A (brightness
// units; > 0 for dark lines) and the depth A s (brightness units times m, s the dip's width):
// what the grout takes out of the profile, the same wherever the line is seen, since a wider
// footprint spreads the same dip thinner.
struct PhotometricSlice {
  double c = 0, var = 0, lever = 0, A = 0, depth = 0;
  bool x_family = true;
};

// Reusable buffers (one per thread), so that a frame allocates nothing in steady state.
struct PhotometricWorkspace {
  std::vector<int32_t> slot;              // per slice of the grid: its bins' slot, -1 = none yet
  std::vector<int32_t> slot_slice;        // per slot: its slice
  std::vector<float> sum, cnt;            // per slot and bin
  std::vector<float> lever;               // per slot: summed along-line position
  std::vector<PhotometricSlice> rows;
  std::vector<double> bins;               // one slice's bin means, for its fit
  std::vector<double> weight, z, zs;
};

// Refines `start` (a world pose within about a window of the truth) on the gray camera image
// (CV_8UC1, the calibration's size). The grid gives the lines' world positions. Fails (ok = false,
// the start pose kept) when too few slices show a dip or the result moved further than the window.
PhotometricResult refine_photometric(const cv::Mat& gray, const FloorPixels& floor, const TileGrid& grid,
                                     const Pose2& start, const PhotometricOptions& o,
                                     PhotometricWorkspace* ws = nullptr);

}  // namespace tileloc
