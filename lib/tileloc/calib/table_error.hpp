#pragma once
// A table measured against the truth, and sub-cell lookups of a table.
#include <opencv2/core.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/io/error_stats.hpp"

namespace tileloc {

// Error of a table against the truth (normally CalibTable::from_camera of the true camera).
struct TableError {
  ErrorStats plan_px;     // |plan_to_image - truth| over cells valid in both [px]
  ErrorStats image_mm;    // |image_to_floor - truth| over pixels valid in both [mm]
  long plan_valid_truth = 0, plan_valid_table = 0, plan_valid_both = 0;
  long plan_only_table = 0;   // valid in the table but not in the truth (guessed cells)
  long image_valid_both = 0;
  cv::Mat plan_error;     // CV_32F, plan raster, px (NaN where not valid in both)
  Json to_json() const;
};
TableError compare_tables(const CalibTable& table, const CalibTable& truth);

// Sub-cell lookup of plan_to_image at a floor point (bilinear between cell centres); false when
// any of the four cells is invalid or the point is outside the plan.
bool table_floor_to_pixel(const CalibTable& t, Vec2 f, cv::Point2d& uv);

}  // namespace tileloc
