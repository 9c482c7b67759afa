#pragma once
// A pinhole camera with OpenCV's radial/tangential distortion, mounted on the robot.
// Used by tilesim to render, and by tests and `tilecalib` to compare a table with the truth.
// The localizer itself never needs it: it uses the calibration table only.
#include <opencv2/core.hpp>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

// OpenCV's radial/tangential lens distortion (k1, k2, p1, p2, k3) in normalized coordinates: the
// one implementation, used by the pinhole camera and by a calibration's floor-plane model.
struct LensDistortion {
  double k1 = 0, k2 = 0, k3 = 0, p1 = 0, p2 = 0;
  cv::Point2d distort(cv::Point2d x) const;
  // The numeric inverse: Newton iterations on distort(x) = xd, from `start` (by default xd;
  // a neighbouring pixel's answer makes it faster). Converges in a few steps for mild to strong
  // barrel, where the fixed-point iteration can stall.
  cv::Point2d undistort(cv::Point2d xd) const { return undistort(xd, xd); }
  cv::Point2d undistort(cv::Point2d xd, cv::Point2d start) const;
  // Slope d(r_distorted)/d(r) of the radial part at squared radius r2; <= 0 past the radius where
  // the polynomial folds back (no longer one-to-one).
  double radial_slope(double r2) const { return 1 + 3 * k1 * r2 + 5 * k2 * r2 * r2 + 7 * k3 * r2 * r2 * r2; }
};

struct CameraIntrinsics {
  int width = 640, height = 480;
  // The thesis camera: 2.5 mm lens on 6 um pixels -> f = 416.7 px.
  double fx = 2.5e-3 / 6e-6, fy = 2.5e-3 / 6e-6;
  double cx = 319.5, cy = 239.5;  // pixel-centre convention: integer (u, v) = pixel centre
  // OpenCV distortion (k1, k2, p1, p2, k3): strong barrel of a wide lens by default.
  double k1 = -0.28, k2 = 0.07, p1 = 0.0, p2 = 0.0, k3 = 0.0;
  LensDistortion lens() const { return {k1, k2, k3, p1, p2}; }
};

// Pose of the camera on the robot. Position in the robot frame (metres, z = height above the
// floor). Angles (radians): yaw about robot z (left positive), pitch down positive, roll about
// the optical axis (clockwise in the image positive). Zero angles: optical axis along robot x,
// image right = robot -y, image down = robot -z.
struct CameraMount {
  double x = 0.0, y = 0.0, z = 1.0;
  double yaw = 0.0, pitch = deg2rad(36.0), roll = 0.0;
};

class CameraModel {
 public:
  CameraModel() { update(); }
  CameraModel(CameraIntrinsics in, CameraMount mount) : in_(in), mount_(mount) { update(); }

  const CameraIntrinsics& intrinsics() const { return in_; }
  const CameraMount& mount() const { return mount_; }

  // Robot-frame 3-D point -> distorted pixel. False when behind the camera or outside the image
  // (by more than `margin` pixels).
  bool project(const cv::Vec3d& p_robot, cv::Point2d& uv, double margin = 0.0) const;
  // Distorted pixel -> unit ray direction in the robot frame (from origin()).
  cv::Vec3d ray(cv::Point2d uv) const;
  cv::Vec3d origin() const { return {mount_.x, mount_.y, mount_.z}; }
  // Pixel -> floor point (z = 0) in the robot frame. False if the ray does not reach the floor.
  bool pixel_to_floor(cv::Point2d uv, Vec2& floor) const;
  // Floor point (robot frame) -> pixel. False if not visible.
  bool floor_to_pixel(Vec2 floor, cv::Point2d& uv, double margin = 0.0) const;

  // Distortion in normalized coordinates (and its numeric inverse).
  cv::Point2d distort(cv::Point2d xn) const;
  cv::Point2d undistort(cv::Point2d xd) const;

  Json to_json() const;
  static CameraModel from_json(const Json& j);  // missing fields keep the defaults

 private:
  void update();
  CameraIntrinsics in_;
  CameraMount mount_;
  cv::Matx33d R_robot_cam_;  // columns: camera axes in the robot frame
};

}  // namespace tileloc
