#include "tileloc/match/overlay.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace tileloc {

namespace {

// Draws the lines x cos(phi) + y sin(phi) = offset + i * period over the plan view.
void draw_family(cv::Mat& img, const PlanGeometry& g, double phi, double offset, double period, const cv::Scalar& colour) {
  const double c = std::cos(phi), s = std::sin(phi);
  const double reach = std::hypot(std::max(std::abs(g.x_min), std::abs(g.x_max)), std::max(std::abs(g.y_min), std::abs(g.y_max)));
  const long i0 = static_cast<long>(std::floor((-reach - offset) / period));
  const long i1 = static_cast<long>(std::ceil((reach - offset) / period));
  constexpr int kShift = 4;  // sub-pixel drawing
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround((g.x_col(x) + 0.5) * (1 << kShift))),
                     static_cast<int>(std::lround((g.y_row(y) + 0.5) * (1 << kShift))));
  };
  for (long i = i0; i <= i1; ++i) {
    const double rho = offset + static_cast<double>(i) * period;
    const double x0 = rho * c, y0 = rho * s;
    cv::line(img, px(x0 - 2 * reach * -s, y0 - 2 * reach * c), px(x0 + 2 * reach * -s, y0 + 2 * reach * c), colour, 1,
             cv::LINE_8, kShift);
  }
}

}  // namespace

cv::Mat match_overlay(const PlanEdges& e, const MatchResult& r, const MatchOptions& o) {
  const PlanGeometry& g = e.plan;
  cv::Mat img = cv::Mat::zeros(g.rows(), g.cols(), CV_8UC3);
  float wmax = 0;
  for (const EdgePoint& p : e.points) wmax = std::max(wmax, p.w);
  for (const EdgePoint& p : e.points) {
    const int c = static_cast<int>(std::lround(g.x_col(p.x))), row = static_cast<int>(std::lround(g.y_row(p.y)));
    if (c < 0 || row < 0 || c >= img.cols || row >= img.rows) continue;
    const int v = wmax > 0 ? std::clamp(static_cast<int>(std::lround(80 + 175 * p.w / wmax)), 80, 255) : 255;
    img.at<cv::Vec3b>(row, c) = cv::Vec3b(static_cast<uchar>(v), static_cast<uchar>(v), static_cast<uchar>(v));
  }
  if (r.has_conf) {
    // x family: normal angle -theta, rho = offset_x + i Px; y family: 90deg - theta.
    draw_family(img, g, -r.pose.theta, r.offset_x, o.grid.period_x, cv::Scalar(40, 40, 255));
    draw_family(img, g, 0.5 * kPi - r.pose.theta, r.offset_y, o.grid.period_y, cv::Scalar(40, 220, 40));
  }
  return img;
}

cv::Mat modspace_heatmap(const MatchResult& r, int scale) {
  if (!r.modspace_x || !r.modspace_y || scale < 1) return {};
  const ModSpace* ms[2] = {r.modspace_x.get(), r.modspace_y.get()};
  float top = 0;
  for (const ModSpace* m : ms)
    if (!m->m.empty()) top = std::max(top, *std::max_element(m->m.begin(), m->m.end()));
  const int gap = 2 * scale;
  const int rows = std::max(ms[0]->nphi, ms[1]->nphi) * scale;
  const int cols = (ms[0]->nr + ms[1]->nr) * scale + gap;
  cv::Mat gray = cv::Mat::zeros(rows, cols, CV_8UC1);
  int x0 = 0;
  for (const ModSpace* m : ms) {
    for (int k = 0; k < m->nphi; ++k)
      for (int j = 0; j < m->nr; ++j) {
        const uchar v = top > 0 ? static_cast<uchar>(std::lround(255.0 * m->at(k, j) / top)) : 0;
        gray(cv::Rect(x0 + j * scale, k * scale, scale, scale)).setTo(v);
      }
    x0 += m->nr * scale + gap;
  }
  cv::Mat img;
  cv::applyColorMap(gray, img, cv::COLORMAP_JET);
  img(cv::Rect(ms[0]->nr * scale, 0, gap, rows)).setTo(cv::Scalar(0, 0, 0));
  if (r.has_conf && r.conf_theta.step > 0) {
    const int k = static_cast<int>(std::lround((r.theta_coarse - r.conf_theta.start) / r.conf_theta.step));
    const int y = std::clamp(k, 0, rows / scale - 1) * scale + scale / 2;
    const double offs[2] = {r.offset_x, r.offset_y};
    int xs = 0;
    for (int f = 0; f < 2; ++f) {
      const int x = xs + static_cast<int>(std::lround(offs[f] / ms[f]->r_step() * scale));
      cv::line(img, {x, std::max(0, y - 3 * scale)}, {x, std::min(rows - 1, y + 3 * scale)}, cv::Scalar(255, 255, 255), 1);
      xs += ms[f]->nr * scale + gap;
    }
  }
  return img;
}

}  // namespace tileloc
