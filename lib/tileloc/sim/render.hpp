#pragma once
// tilesim's renderer: a SimScene seen by the scene's camera from a robot pose.
//
// The camera is fixed on the robot, so SimRenderer precomputes once, for every (sub)pixel, the
// robot-frame ray, its floor point and the pixel's floor footprint; a frame then only transforms
// those points into the world and shades them (walls need a per-frame ray/segment intersection).
// Thin features (grout, tape, chip edges) are box-filtered analytically over the footprint and
// the image is supersampled `scene.supersample`^2 times on top of that.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/core/geometry.hpp"
#include "tileloc/sim/scene.hpp"

namespace tileloc {

struct SimRenderOptions {
  bool bayer = false;             // raw Bayer RGGB8 (pixel (0,0) is R) instead of gray8
  bool noise = true;              // shot + read noise (off: the exact expected DN, rounded)
  std::uint64_t noise_seed = 0;   // per-frame seed of the sensor noise
  double capture_time = 0.0;      // true capture time (centre of the exposure), drives the LEDs
};

// Fraction of the image's samples covered by each kind of clutter (coverage-weighted).
struct SimRenderStats {
  double stains = 0, streaks = 0, tape = 0, wood = 0, tarp = 0, walls = 0, marks = 0, leds = 0, metal = 0;
  Json to_json() const;  // the kinds seen, {"walls": 0.23, ...}
};

class SimRenderer {
 public:
  SimRenderer(const CameraModel& cam, int supersample);

  // Mean reflectance seen by each pixel (CV_32F, vignetting not applied), averaged over the
  // exposure poses (motion blur: poses spread over the exposure, in time order).
  cv::Mat radiance(const SimScene& scene, const std::vector<Pose2>& exposure_poses, double capture_time,
                   SimRenderStats* stats = nullptr) const;
  // The full sensor model: radiance -> vignetting, lens blur, gain, noise, 8-bit (CV_8U).
  cv::Mat render(const SimScene& scene, const std::vector<Pose2>& exposure_poses,
                 const SimRenderOptions& opt, SimRenderStats* stats = nullptr) const;

  const CameraModel& camera() const { return cam_; }
  int supersample() const { return ss_; }

  // The camera-to-robot rotation (columns: camera axes in the robot frame), as CameraModel uses.
  static cv::Matx33d camera_rotation(const CameraMount& m);
  // Robot-frame unit ray of a distorted pixel; `warm` is a starting guess of the undistorted
  // normalized coordinates (updated), for fast Newton iterations over neighbouring pixels.
  cv::Vec3d ray(cv::Point2d uv, cv::Point2d& warm) const;

 private:
  CameraModel cam_;
  cv::Matx33d R_;
  int ss_, w_, h_;
  // Per sample (pixel-major, subsample-minor): robot ray direction and floor hit.
  std::vector<float> dir_;      // 3 per sample
  std::vector<float> floor_;    // 2 per sample (robot frame), NaN when the ray misses the floor
  std::vector<float> sfloor_;   // ray parameter of the floor hit (inf when missing)
  std::vector<float> jac_;      // 4 per pixel: d(floor)/d(u, v) (robot frame, per pixel)
  std::vector<float> vignette_; // per pixel radial factor r^2/r_max^2
  double range_bbox_[4];
  double az_min_ = -kPi, az_max_ = kPi;  // azimuth range of the rays (robot frame)        // robot-frame bbox of the floor hits within kClutterRange
};

// Convenience (builds a renderer: ~0.1 s): one frame at one pose (no motion blur).
cv::Mat render_frame(const SimScene& scene, const Pose2& robot_pose_world, const SimRenderOptions& opt = {});

// Bayer channel (0 = R, 1 = G, 2 = B) of pixel (u, v) for RGGB with R at (0, 0).
inline int bayer_channel(int u, int v) { return (v & 1) ? ((u & 1) ? 2 : 1) : ((u & 1) ? 1 : 0); }

// World position (x, y) of LED i of the scene's board at a robot pose.
Vec2 sim_led_world(const SimScene& scene, const Pose2& pose, int i);

}  // namespace tileloc
