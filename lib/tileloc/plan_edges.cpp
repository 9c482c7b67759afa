#include "tileloc/plan_edges.hpp"

#include <algorithm>
#include <cmath>

namespace tileloc {

PlanEdges plan_edges_from_image(const cv::Mat& img, const PlanGeometry& plan) {
  CV_Assert(img.type() == CV_8UC1 && img.rows == plan.rows() && img.cols == plan.cols());
  PlanEdges e;
  e.plan = plan;
  for (int r = 0; r < img.rows; ++r) {
    const uchar* row = img.ptr<uchar>(r);
    const float y = static_cast<float>(plan.row_y(r));
    for (int c = 0; c < img.cols; ++c)
      if (row[c]) e.points.push_back({static_cast<float>(plan.col_x(c)), y, row[c] / 255.0f});
  }
  return e;
}

void plan_edges_to_image(const PlanEdges& e, cv::Mat& img) {
  img.create(e.plan.rows(), e.plan.cols(), CV_8UC1);
  img.setTo(0);
  for (const EdgePoint& p : e.points) {
    const int c = static_cast<int>(std::lround(e.plan.x_col(p.x)));
    const int r = static_cast<int>(std::lround(e.plan.y_row(p.y)));
    if (c < 0 || r < 0 || c >= img.cols || r >= img.rows) continue;
    const int v = std::clamp(static_cast<int>(std::lround(std::clamp(p.w, 0.0f, 1.0f) * 254.0f)) + 1, 1, 255);
    uchar& dst = img.at<uchar>(r, c);
    dst = static_cast<uchar>(std::max<int>(dst, v));
  }
}

}  // namespace tileloc
