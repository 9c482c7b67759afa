#pragma once
// The floor calibration table: the dense lookup between plan-view cells and image pixels that
// tileplan uses. Built by `tilecalib build` from picks (or exactly from a camera model, for tests
// and for tilesim). File format (tileloc-records(5), CALIBRATION FILES): a JSON metadata file and a
// binary sidecar with the two dense tables.
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

class CameraModel;

inline constexpr int kCalibFormatVersion = 1;

struct CalibTable {
  PlanGeometry plan;
  int image_width = 0, image_height = 0;
  // CV_32FC2, plan.rows() x plan.cols(): image pixel (u, v) seen at each cell centre.
  // NaN where the cell sees no floor (outside the image, or not covered by the calibration).
  cv::Mat plan_to_image;
  // CV_32FC2, image_height x image_width: robot-frame floor point (x, y) in metres seen at each
  // pixel centre. NaN where the pixel sees no calibrated floor (sky, walls above the horizon,
  // outside the plan area).
  cv::Mat image_to_floor;
  // Free-form metadata (method, source picks, residual statistics); saved with the table.
  Json meta = Json::object();

  bool empty() const { return plan_to_image.empty(); }
  // Throws InputError when an image of this size cannot be used with this table.
  void check_image_size(int width, int height, const std::string& image_name) const;

  // The exact table of a known camera (ground truth for tests and tilesim runs).
  static CalibTable from_camera(const CameraModel& cam, const PlanGeometry& plan);

  // Writes <path> (JSON) and <path without .json>.bin, both atomically.
  void save(const std::filesystem::path& json_path) const;
  // Loads both; throws IoError / InputError naming the file and field.
  static CalibTable load(const std::filesystem::path& json_path);
};

// The sidecar path that belongs to a calibration JSON path ("calib.json" -> "calib.bin").
std::filesystem::path calib_sidecar_path(const std::filesystem::path& json_path);

}  // namespace tileloc
