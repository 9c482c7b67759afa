#pragma once
// Pictures of a calibration. A heat map of per-point standard deviations (u and v panels, like
// the thesis's figures 4-5) and a heat map of a plan-raster error (px), both as 8-bit BGR images.
#include <string>

#include <opencv2/core.hpp>

#include "tileloc/calib/picks.hpp"
#include "tileloc/calib/table.hpp"

namespace tileloc {

cv::Mat render_sd_heatmap(const PointSet& ps, const PlanGeometry& plan);
cv::Mat render_error_map(const cv::Mat& plan_error, const PlanGeometry& plan, const std::string& title);

}  // namespace tileloc
