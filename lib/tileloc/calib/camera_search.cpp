// tilecalib detect's rough-camera seed: dark spots, the height/pitch search, the mounted-camera fit.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "tileloc/calib/detect.hpp"
#include "tileloc/calib/least_squares.hpp"
#include "tileloc/core/order_stats.hpp"

namespace tileloc {

std::vector<cv::Point2d> find_dark_spots(const cv::Mat& img, double min_contrast) {
  cv::Mat f, small, bg;
  img.convertTo(f, CV_32F);
  cv::blur(f, small, cv::Size(3, 3), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::blur(f, bg, cv::Size(15, 15), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  // Noise: MAD of the fine detail (subsampled).
  std::vector<double> dev;
  for (int v = 0; v < f.rows; v += 3)
    for (int u = 0; u < f.cols; u += 3) dev.push_back(std::abs(f.at<float>(v, u) - small.at<float>(v, u)));
  const double sigma = std::max(0.5, 1.4826 * median(dev));
  std::vector<cv::Point2d> out;
  for (int v = 3; v < f.rows - 3; ++v)
    for (int u = 3; u < f.cols - 3; ++u) {
      const float s = small.at<float>(v, u);
      if (bg.at<float>(v, u) - s < std::max(min_contrast, sigma)) continue;
      bool minimum = true;
      for (int a = -2; a <= 2 && minimum; ++a)
        for (int b = -2; b <= 2; ++b)
          if ((a || b) && small.at<float>(v + a, u + b) < s) {
            minimum = false;
            break;
          }
      if (minimum) out.push_back({double(u), double(v)});
    }
  return out;
}

namespace {
// Pixel spacing to the nearest neighbouring corner as the camera sees it.
double spacing_at(const CameraModel& cam, Vec2 f, cv::Point2d uv, const TileGrid& g) {
  double s = 1e9;
  const Vec2 nb[4] = {{f.x + g.period_x, f.y}, {f.x - g.period_x, f.y}, {f.x, f.y + g.period_y}, {f.x, f.y - g.period_y}};
  for (const Vec2& n : nb) {
    cv::Point2d p;
    if (cam.floor_to_pixel(n, p, 50.0)) s = std::min(s, std::hypot(p.x - uv.x, p.y - uv.y));
  }
  return s;
}
}  // namespace

CameraSearch search_camera(const CameraModel& rough, const std::vector<cv::Point2d>& spots,
                           const std::vector<Vec2>& nominal, const TileGrid& grid, double range) {
  CameraSearch best;
  best.camera = rough;
  double best_err = 1e18;
  const int steps = 20;
  const CameraMount m0 = rough.mount();
  for (int a = 0; a <= steps; ++a)
    for (int b = 0; b <= steps; ++b) {
      CameraMount m = m0;
      m.z = m0.z * (1 - range + 2 * range * a / steps);
      m.pitch = m0.pitch * (1 - range + 2 * range * b / steps);
      const CameraModel cam(rough.intrinsics(), m);
      // The nearest visible corners (from the camera's foot), up to 15.
      std::vector<std::pair<double, size_t>> vis;
      for (size_t i = 0; i < nominal.size(); ++i) {
        cv::Point2d uv;
        if (cam.floor_to_pixel(nominal[i], uv, -10.0))
          vis.push_back({std::hypot(nominal[i].x - m.x, nominal[i].y - m.y), i});
      }
      std::sort(vis.begin(), vis.end());
      if (vis.size() > 15) vis.resize(15);
      int matched = 0;
      double err = 0;
      std::vector<Vec2> mf;
      for (const auto& [d, i] : vis) {
        cv::Point2d uv;
        cam.floor_to_pixel(nominal[i], uv, -10.0);
        const double lim = 0.25 * spacing_at(cam, nominal[i], uv, grid);
        double nearest = 1e9;
        for (const cv::Point2d& s : spots) nearest = std::min(nearest, std::hypot(s.x - uv.x, s.y - uv.y));
        if (nearest <= lim) {
          ++matched;
          err += nearest / lim;
          mf.push_back(nominal[i]);
        }
      }
      if (matched > best.matched || (matched == best.matched && err < best_err)) {
        best.camera = cam;
        best.matched = matched;
        best.tried = static_cast<int>(vis.size());
        best.matched_floor = mf;
        best_err = err;
      }
    }
  return best;
}

CameraModel fit_mounted_camera(const CameraModel& start, const std::vector<Vec2>& floor,
                               const std::vector<cv::Point2d>& pixels, double* rms_px) {
  // p: f, k1, k2, x, y, z, yaw, pitch, roll.
  const CameraIntrinsics in0 = start.intrinsics();
  const CameraMount m0 = start.mount();
  auto make = [&](const Eigen::VectorXd& p) {
    CameraIntrinsics in = in0;
    in.fx = in.fy = p[0];
    in.k1 = p[1];
    in.k2 = p[2];
    in.k3 = in.p1 = in.p2 = 0;
    return CameraModel(in, CameraMount{p[3], p[4], p[5], p[6], p[7], p[8]});
  };
  const int n = static_cast<int>(floor.size());
  const ResidualFn residuals = [&](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    const CameraModel cam = make(p);
    r.resize(2 * n);
    for (int i = 0; i < n; ++i) {
      cv::Point2d uv;
      const bool ok = cam.project(cv::Vec3d(floor[i].x, floor[i].y, 0.0), uv, 1e6);
      r[2 * i] = ok ? uv.x - pixels[i].x : 1e3;
      r[2 * i + 1] = ok ? uv.y - pixels[i].y : 1e3;
    }
  };
  Eigen::VectorXd p(9);
  p << in0.fx, in0.k1, in0.k2, m0.x, m0.y, m0.z, m0.yaw, m0.pitch, m0.roll;
  const LmResult r = levenberg_marquardt(residuals, p, {0, 1, 2, 3, 4, 5, 6, 7, 8});
  if (rms_px) *rms_px = n ? std::sqrt(r.cost / n) : 0.0;  // per point (both axes)
  return make(r.p);
}

}  // namespace tileloc
