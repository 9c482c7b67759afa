#include "tileloc/calib/pictures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace tileloc {
namespace {
std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}
}  // namespace

// ---------------------------------------------------------------- pictures

namespace {
void draw_colorbar(cv::Mat& img, cv::Rect box, double vmax, const std::string& unit) {
  for (int y = 0; y < box.height; ++y) {
    cv::Mat g(1, 1, CV_8U, cv::Scalar(255 - 255 * y / std::max(1, box.height - 1)));
    cv::Mat col;
    cv::applyColorMap(g, col, cv::COLORMAP_JET);
    cv::line(img, {box.x, box.y + y}, {box.x + box.width - 1, box.y + y}, col.at<cv::Vec3b>(0, 0));
  }
  cv::rectangle(img, box, cv::Scalar(0, 0, 0));
  cv::putText(img, fmt("%.2f", vmax) + " " + unit, {box.x + box.width + 4, box.y + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "0", {box.x + box.width + 4, box.y + box.height}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
}
cv::Vec3b jet(double t) {
  cv::Mat g(1, 1, CV_8U, cv::Scalar(std::clamp(static_cast<int>(std::lround(255 * t)), 0, 255)));
  cv::Mat col;
  cv::applyColorMap(g, col, cv::COLORMAP_JET);
  return col.at<cv::Vec3b>(0, 0);
}
}  // namespace

cv::Mat render_sd_heatmap(const PointSet& ps, const PlanGeometry& plan) {
  // Extent: the plan area and all points, padded; forward (x) to the right, left (y) up.
  double x0 = plan.x_min, x1 = plan.x_max, y0 = plan.y_min, y1 = plan.y_max;
  for (const CalibPoint& p : ps.points) {
    x0 = std::min(x0, p.x - 0.1);
    x1 = std::max(x1, p.x + 0.1);
    y0 = std::min(y0, p.y - 0.1);
    y1 = std::max(y1, p.y + 0.1);
  }
  const double scale = 360.0 / (y1 - y0);  // picture px per metre
  const int pw = static_cast<int>(std::lround((x1 - x0) * scale)), ph = 360;
  const int margin = 30, bar = 90;
  cv::Mat img(ph + 2 * margin, 2 * (pw + bar) + margin, CV_8UC3, cv::Scalar(255, 255, 255));
  double vmax = 0;
  for (const CalibPoint& p : ps.points) {
    if (std::isfinite(p.sd_u)) vmax = std::max(vmax, p.sd_u);
    if (std::isfinite(p.sd_v)) vmax = std::max(vmax, p.sd_v);
  }
  if (vmax <= 0) vmax = 1;
  for (int panel = 0; panel < 2; ++panel) {
    const int ox = margin + panel * (pw + bar), oy = margin;
    auto at = [&](double x, double y) {
      return cv::Point(ox + static_cast<int>(std::lround((x - x0) * scale)), oy + static_cast<int>(std::lround((y1 - y) * scale)));
    };
    cv::rectangle(img, {ox, oy, pw, ph}, cv::Scalar(235, 235, 235), cv::FILLED);
    cv::rectangle(img, at(plan.x_min, plan.y_max), at(plan.x_max, plan.y_min), cv::Scalar(160, 160, 160), 1);
    cv::rectangle(img, {ox, oy, pw, ph}, cv::Scalar(0, 0, 0));
    cv::putText(img, panel == 0 ? "s.d. of u (columns) [px]" : "s.d. of v (rows) [px]", {ox, oy - 10},
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "robot x (forward) ->", {ox + pw - 150, oy + ph + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const int rad = std::max(3, static_cast<int>(std::lround(0.05 * scale)));
    for (const CalibPoint& p : ps.points) {
      const double sd = panel == 0 ? p.sd_u : p.sd_v;
      const cv::Point c = at(p.x, p.y);
      if (!std::isfinite(sd)) {
        cv::circle(img, c, rad, cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
        continue;
      }
      cv::circle(img, c, rad, jet(sd / vmax), cv::FILLED, cv::LINE_AA);
      cv::circle(img, c, rad, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    draw_colorbar(img, {ox + pw + 10, oy, 14, ph}, vmax, "px");
  }
  return img;
}

cv::Mat render_error_map(const cv::Mat& err, const PlanGeometry& plan, const std::string& title) {
  (void)plan;
  double vmax = 0;
  for (int r = 0; r < err.rows; ++r)
    for (int c = 0; c < err.cols; ++c) {
      const float e = err.at<float>(r, c);
      if (std::isfinite(e)) vmax = std::max(vmax, static_cast<double>(e));
    }
  if (vmax <= 0) vmax = 1;
  const int margin = 30, bar = 90;
  cv::Mat img(err.rows + 2 * margin, err.cols + margin + bar, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat g(err.size(), CV_8U), mask(err.size(), CV_8U);
  for (int r = 0; r < err.rows; ++r)
    for (int c = 0; c < err.cols; ++c) {
      const float e = err.at<float>(r, c);
      mask.at<uchar>(r, c) = std::isfinite(e) ? 255 : 0;
      g.at<uchar>(r, c) = std::isfinite(e) ? cv::saturate_cast<uchar>(255.0 * e / vmax) : 0;
    }
  cv::Mat col;
  cv::applyColorMap(g, col, cv::COLORMAP_JET);
  col.setTo(cv::Scalar(90, 90, 90), ~mask);
  col.copyTo(img(cv::Rect(margin, margin, err.cols, err.rows)));
  cv::putText(img, title, {margin, margin - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  draw_colorbar(img, {margin + err.cols + 10, margin, 14, err.rows}, vmax, "px");
  return img;
}

}  // namespace tileloc
