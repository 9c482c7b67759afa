#pragma once
// The floor-plane camera model of a calibration (a floor homography with OpenCV's lens distortion
// about a fitted centre: the pinhole camera restricted to the floor) and its least-squares fit.
#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/core/geometry.hpp"
#include "tileloc/calib/camera.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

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
  LensDistortion lens() const { return {k1, k2, k3, p1, p2}; }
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

}  // namespace tileloc
