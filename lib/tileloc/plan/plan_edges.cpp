#include "tileloc/plan/plan_edges.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "tileloc/core/units.hpp"

namespace tileloc {

namespace {
constexpr double kTwoPi = 2 * kPi;
constexpr int kAngleSteps = 254;  // gradient image codes 1..254
}  // namespace

PlanEdges plan_edges_from_image(const cv::Mat& img, const PlanGeometry& plan, const cv::Mat* gradient_image) {
  CV_Assert(img.type() == CV_8UC1 && img.rows == plan.rows() && img.cols == plan.cols());
  const bool grad = gradient_image && !gradient_image->empty();
  if (grad) CV_Assert(gradient_image->type() == CV_8UC1 && gradient_image->size() == img.size());
  // the unit vector of each code (0: none), computed once
  static const std::array<cv::Vec2f, 256> dir = [] {
    std::array<cv::Vec2f, 256> d{};
    for (int k = 1; k <= kAngleSteps; ++k) {
      const double a = (k - 1) * kTwoPi / kAngleSteps - 0.5 * kTwoPi;
      d[static_cast<size_t>(k)] = cv::Vec2f(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)));
    }
    return d;
  }();
  PlanEdges e;
  e.plan = plan;
  for (int r = 0; r < img.rows; ++r) {
    const uchar* row = img.ptr<uchar>(r);
    const uchar* grow = grad ? gradient_image->ptr<uchar>(r) : nullptr;
    const float y = static_cast<float>(plan.row_y(r));
    for (int c = 0; c < img.cols; ++c)
      if (row[c]) {
        e.points.push_back({static_cast<float>(plan.col_x(c)), y, row[c] / 255.0f});
        if (grad) e.gradient.push_back(dir[grow[c]]);
      }
  }
  return e;
}

void plan_edges_to_image(const PlanEdges& e, cv::Mat& img, cv::Mat* gradient_image) {
  img.create(e.plan.rows(), e.plan.cols(), CV_8UC1);
  img.setTo(0);
  const bool grad = gradient_image && e.gradient.size() == e.points.size();
  if (gradient_image) {
    gradient_image->create(img.size(), CV_8UC1);
    gradient_image->setTo(0);
  }
  for (size_t i = 0; i < e.points.size(); ++i) {
    const EdgePoint& p = e.points[i];
    const int c = static_cast<int>(std::lround(e.plan.x_col(p.x)));
    const int r = static_cast<int>(std::lround(e.plan.y_row(p.y)));
    if (c < 0 || r < 0 || c >= img.cols || r >= img.rows) continue;
    const int v = std::clamp(static_cast<int>(std::lround(std::clamp(p.w, 0.0f, 1.0f) * 254.0f)) + 1, 1, 255);
    uchar& dst = img.at<uchar>(r, c);
    if (grad && v > dst) {
      const cv::Vec2f g = e.gradient[i];
      uchar code = 0;
      if (g[0] != 0 || g[1] != 0) {
        const double a = std::atan2(static_cast<double>(g[1]), static_cast<double>(g[0]));
        code = static_cast<uchar>(1 + static_cast<int>(std::lround((a + 0.5 * kTwoPi) / kTwoPi * kAngleSteps)) %
                                          kAngleSteps);
      }
      gradient_image->at<uchar>(r, c) = code;
    }
    dst = static_cast<uchar>(std::max<int>(dst, v));
  }
}

}  // namespace tileloc
