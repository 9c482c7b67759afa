#include "tileloc/calib/table_error.hpp"

#include <cmath>
#include <limits>

#include "tileloc/core/errors.hpp"

namespace tileloc {
namespace {
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
}  // namespace

Json TableError::to_json() const {
  return Json{{"plan_to_image_px", plan_px.to_json()},
              {"image_to_floor_mm", image_mm.to_json()},
              {"plan_cells", {{"valid_truth", plan_valid_truth}, {"valid_table", plan_valid_table},
                              {"valid_both", plan_valid_both}, {"table_only", plan_only_table}}},
              {"image_pixels_valid_both", image_valid_both}};
}

TableError compare_tables(const CalibTable& t, const CalibTable& truth) {
  if (t.plan_to_image.size() != truth.plan_to_image.size() || std::abs(t.plan.x_min - truth.plan.x_min) > 1e-9 ||
      std::abs(t.plan.y_max - truth.plan.y_max) > 1e-9 || std::abs(t.plan.cell - truth.plan.cell) > 1e-12)
    throw InputError("the calibration and the truth have different plan-view geometries");
  truth.check_image_size(t.image_width, t.image_height, "calibration");
  TableError e;
  e.plan_error.create(t.plan_to_image.size(), CV_32F);
  std::vector<double> pe, me;
  for (int r = 0; r < t.plan_to_image.rows; ++r) {
    const auto* a = t.plan_to_image.ptr<cv::Vec2f>(r);
    const auto* b = truth.plan_to_image.ptr<cv::Vec2f>(r);
    float* o = e.plan_error.ptr<float>(r);
    for (int c = 0; c < t.plan_to_image.cols; ++c) {
      const bool va = std::isfinite(a[c][0]), vb = std::isfinite(b[c][0]);
      e.plan_valid_table += va;
      e.plan_valid_truth += vb;
      e.plan_only_table += va && !vb;
      o[c] = kNaNf;
      if (va && vb) {
        ++e.plan_valid_both;
        const double d = std::hypot(a[c][0] - b[c][0], a[c][1] - b[c][1]);
        o[c] = static_cast<float>(d);
        pe.push_back(d);
      }
    }
  }
  for (int v = 0; v < t.image_to_floor.rows; ++v) {
    const auto* a = t.image_to_floor.ptr<cv::Vec2f>(v);
    const auto* b = truth.image_to_floor.ptr<cv::Vec2f>(v);
    for (int u = 0; u < t.image_to_floor.cols; ++u)
      if (std::isfinite(a[u][0]) && std::isfinite(b[u][0])) {
        ++e.image_valid_both;
        me.push_back(1000.0 * std::hypot(a[u][0] - b[u][0], a[u][1] - b[u][1]));
      }
  }
  e.plan_px = error_stats(std::move(pe));
  e.image_mm = error_stats(std::move(me));
  return e;
}

bool table_floor_to_pixel(const CalibTable& t, Vec2 f, cv::Point2d& uv) {
  const double fc = t.plan.x_col(f.x), fr = t.plan.y_row(f.y);
  const int c0 = static_cast<int>(std::floor(fc)), r0 = static_cast<int>(std::floor(fr));
  if (c0 < 0 || r0 < 0 || c0 + 1 >= t.plan_to_image.cols || r0 + 1 >= t.plan_to_image.rows) {
    // On the outer half cell: nearest cell.
    const int c = static_cast<int>(std::lround(fc)), r = static_cast<int>(std::lround(fr));
    if (c < 0 || r < 0 || c >= t.plan_to_image.cols || r >= t.plan_to_image.rows) return false;
    const cv::Vec2f p = t.plan_to_image.at<cv::Vec2f>(r, c);
    if (!std::isfinite(p[0])) return false;
    uv = {p[0], p[1]};
    return true;
  }
  const double a = fc - c0, b = fr - r0;
  const cv::Vec2f p00 = t.plan_to_image.at<cv::Vec2f>(r0, c0), p01 = t.plan_to_image.at<cv::Vec2f>(r0, c0 + 1);
  const cv::Vec2f p10 = t.plan_to_image.at<cv::Vec2f>(r0 + 1, c0), p11 = t.plan_to_image.at<cv::Vec2f>(r0 + 1, c0 + 1);
  if (!std::isfinite(p00[0]) || !std::isfinite(p01[0]) || !std::isfinite(p10[0]) || !std::isfinite(p11[0])) return false;
  uv.x = (1 - a) * (1 - b) * p00[0] + a * (1 - b) * p01[0] + (1 - a) * b * p10[0] + a * b * p11[0];
  uv.y = (1 - a) * (1 - b) * p00[1] + a * (1 - b) * p01[1] + (1 - a) * b * p10[1] + a * b * p11[1];
  return true;
}

}  // namespace tileloc
