#include "tileloc/calib/detect.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <opencv2/imgproc.hpp>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/order_stats.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/io/image_io.hpp"

namespace tileloc {
namespace fs = std::filesystem;
namespace {
std::string f3(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}
double overlap(double a0, double a1, double b0, double b1) { return std::max(0.0, std::min(a1, b1) - std::max(a0, b0)); }
}  // namespace

bool Predictor::predict(Vec2 f, cv::Point2d& uv) const {
  if (model) return model->floor_to_pixel(f, uv, 50.0);
  if (camera) return camera->floor_to_pixel(f, uv, 50.0);
  return CameraModel().floor_to_pixel(f, uv, 50.0);
}

Predictor predictor_from_picks(const std::vector<Pick>& picks, int width, int height) {
  PointSet ps = group_picks(picks);
  std::vector<Vec2> fl;
  std::vector<cv::Point2d> px;
  for (const CalibPoint& p : ps.points) {
    fl.push_back({p.x, p.y});
    px.push_back({p.u, p.v});
  }
  if (fl.size() < 4) throw InputError("--init: need at least 4 distinct points, got " + std::to_string(fl.size()));
  FitOptions fo;
  fo.distortion = fl.size() >= 8;
  Predictor pr;
  PlanarModel m = fit_planar_model(fl, px, width, height, fo);
  if (!fo.distortion) m.r2_max = 1e9;
  pr.model = m;
  return pr;
}

bool refine_dark_centroid(const cv::Mat& img, cv::Point2d c, double half, double min_contrast, cv::Point2d& out,
                          double* contrast_out, double noise_sigmas) {
  const cv::Point2d start = c;
  // Background and noise: median and MAD of a ring around the window; darkness: the minimum of
  // the 3x3 mean inside (robust to single noisy pixels).
  auto ring_stats = [&](cv::Point2d p, double& med, double& sigma) {
    std::vector<double> v;
    const int r0 = static_cast<int>(std::ceil(half + 1)), r1 = r0 + 2;
    for (int dv = -r1; dv <= r1; ++dv)
      for (int du = -r1; du <= r1; ++du) {
        if (std::max(std::abs(du), std::abs(dv)) < r0) continue;
        const int u = static_cast<int>(std::lround(p.x)) + du, vv = static_cast<int>(std::lround(p.y)) + dv;
        if (u < 0 || vv < 0 || u >= img.cols || vv >= img.rows) continue;
        v.push_back(img.at<uchar>(vv, u));
      }
    if (v.empty()) {
      med = sigma = 0;
      return;
    }
    med = upper_median(v);
    for (double& x : v) x = std::abs(x - med);
    sigma = std::max(0.5, 1.4826 * upper_median(v));
  };
  for (int it = 0; it < 15; ++it) {
    double bg, sigma;
    ring_stats(c, bg, sigma);
    const int u0 = static_cast<int>(std::floor(c.x - half)), u1 = static_cast<int>(std::ceil(c.x + half));
    const int v0 = static_cast<int>(std::floor(c.y - half)), v1 = static_cast<int>(std::ceil(c.y + half));
    if (u0 < 1 || v0 < 1 || u1 >= img.cols - 1 || v1 >= img.rows - 1) return false;
    double darkest = 255;
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        double m = 0;
        for (int a = -1; a <= 1; ++a)
          for (int b = -1; b <= 1; ++b) m += img.at<uchar>(v + a, u + b);
        darkest = std::min(darkest, m / 9.0);
      }
    const double contrast = bg - darkest;
    if (contrast_out) *contrast_out = contrast;
    // The darkest 3x3 mean of pure noise dips by about sigma (3 s.d. of a 3x3 mean): ask for more.
    if (contrast < min_contrast || contrast < noise_sigmas * sigma) return false;
    const double t = std::max(0.5 * contrast, 2.0 * sigma);  // suppresses noise and grout
    double sw = 0, su = 0, sv = 0;
    for (int v = v0; v <= v1; ++v) {
      const double wy = overlap(v - 0.5, v + 0.5, c.y - half, c.y + half);
      if (wy <= 0) continue;
      for (int u = u0; u <= u1; ++u) {
        const double wx = overlap(u - 0.5, u + 0.5, c.x - half, c.x + half);
        if (wx <= 0) continue;
        const double w = std::max(0.0, bg - img.at<uchar>(v, u) - t) * wx * wy;
        sw += w;
        su += w * u;
        sv += w * v;
      }
    }
    if (sw <= 0) return false;
    const cv::Point2d n(su / sw, sv / sw);
    const double shift = std::hypot(n.x - c.x, n.y - c.y);
    c = n;
    if (std::hypot(c.x - start.x, c.y - start.y) > half) return false;  // walked off (along a line)
    if (shift < 0.002) break;
  }
  out = c;
  return true;
}

// Searches one point near its prediction: the darkest spot of the expected size within the radius
// (capped at 0.35 x the neighbour spacing), refined by the darkness centroid.
void detect_one(const cv::Mat& img, DetectedPoint& d, const Predictor& pred, const TileGrid& grid,
                const DetectOptions& opt, double radius, double min_contrast) {
  d.found = false;
  d.reason.clear();
  if (!pred.predict(d.floor, d.predicted)) {
    d.reason = "not in view";
    return;
  }
  // Expected size of the spot and spacing to the neighbours, in pixels.
  cv::Point2d a, b, nx, ny;
  const double ts = std::max(opt.tape_size, 0.004);
  double size = 2.0, spacing = 1e9;
  if (pred.predict({d.floor.x - ts / 2, d.floor.y}, a) && pred.predict({d.floor.x + ts / 2, d.floor.y}, b)) {
    const double sx = std::hypot(a.x - b.x, a.y - b.y);
    if (pred.predict({d.floor.x, d.floor.y - ts / 2}, a) && pred.predict({d.floor.x, d.floor.y + ts / 2}, b))
      size = std::max(1.0, 0.5 * (sx + std::hypot(a.x - b.x, a.y - b.y)));
  }
  if (pred.predict({d.floor.x + grid.period_x, d.floor.y}, nx)) spacing = std::min(spacing, std::hypot(nx.x - d.predicted.x, nx.y - d.predicted.y));
  if (pred.predict({d.floor.x - grid.period_x, d.floor.y}, nx)) spacing = std::min(spacing, std::hypot(nx.x - d.predicted.x, nx.y - d.predicted.y));
  if (pred.predict({d.floor.x, d.floor.y + grid.period_y}, ny)) spacing = std::min(spacing, std::hypot(ny.x - d.predicted.x, ny.y - d.predicted.y));
  if (pred.predict({d.floor.x, d.floor.y - grid.period_y}, ny)) spacing = std::min(spacing, std::hypot(ny.x - d.predicted.x, ny.y - d.predicted.y));
  d.spacing = spacing;
  if (spacing < opt.min_spacing_px) {
    d.reason = "corners closer than " + f3(opt.min_spacing_px) + " px";
    return;
  }
  const double R = std::max(1.0, std::min(radius, 0.35 * spacing));
  const double half = 0.5 * size + 2.0;
  const double border = opt.border_px + half + 3;
  if (d.predicted.x < border || d.predicted.y < border || d.predicted.x > img.cols - 1 - border ||
      d.predicted.y > img.rows - 1 - border) {
    d.reason = "too close to the image border";
    return;
  }
  // Coarse: darkest box of the spot's size within R.
  const int box = std::max(1, static_cast<int>(std::lround(size)));
  const int rr = static_cast<int>(std::ceil(R));
  const cv::Rect roi = cv::Rect(static_cast<int>(std::lround(d.predicted.x)) - rr - box,
                                static_cast<int>(std::lround(d.predicted.y)) - rr - box, 2 * (rr + box) + 1,
                                2 * (rr + box) + 1) &
                       cv::Rect(0, 0, img.cols, img.rows);
  cv::Mat f;
  img(roi).convertTo(f, CV_32F);
  cv::blur(f, f, cv::Size(box, box), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  double best = 1e9;
  cv::Point2d start = d.predicted;
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      const double u = roi.x + x, v = roi.y + y;
      if (std::hypot(u - d.predicted.x, v - d.predicted.y) > R) continue;
      if (f.at<float>(y, x) < best) {
        best = f.at<float>(y, x);
        start = {u, v};
      }
    }
  cv::Point2d uv;
  if (!refine_dark_centroid(img, start, half, min_contrast, uv, &d.contrast, opt.noise_sigmas)) {
    d.reason = "no contrast (" + f3(d.contrast) + " DN)";
    return;
  }
  if (std::hypot(uv.x - d.predicted.x, uv.y - d.predicted.y) > R + 1.5) {
    d.reason = "refinement left the search radius";
    return;
  }
  d.uv = uv;
  d.found = true;
}

std::vector<Vec2> grid_corners(const TileGrid& g, double x_min, double x_max, double y_min, double y_max) {
  std::vector<Vec2> out;
  const long i0 = static_cast<long>(std::ceil((x_min - g.origin_x) / g.period_x - 1e-9));
  const long i1 = static_cast<long>(std::floor((x_max - g.origin_x) / g.period_x + 1e-9));
  const long j0 = static_cast<long>(std::ceil((y_min - g.origin_y) / g.period_y - 1e-9));
  const long j1 = static_cast<long>(std::floor((y_max - g.origin_y) / g.period_y + 1e-9));
  for (long i = i0; i <= i1; ++i)
    for (long j = j0; j <= j1; ++j) out.push_back({g.origin_x + i * g.period_x, g.origin_y + j * g.period_y});
  return out;
}

}  // namespace tileloc
