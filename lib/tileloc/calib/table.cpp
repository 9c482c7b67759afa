#include "tileloc/calib/table.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>

#include "tileloc/calib/camera.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/log.hpp"

namespace tileloc {
namespace fs = std::filesystem;
namespace {
constexpr char kMagic[8] = {'T', 'L', 'C', 'A', 'L', 'I', 'B', '1'};
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kMaxTablePixel = 1e6f;  // px: far outside any image
constexpr float kMaxTableFloor = 1e4f;  // m: far outside any plan view

// Sets every entry of a CV_32FC2 table that is infinite or beyond `bound` to NaN; returns how many.
long mark_unusable(cv::Mat& m, float bound) {
  long n = 0;
  for (int r = 0; r < m.rows; ++r)
    for (cv::Vec2f& e : cv::Mat_<cv::Vec2f>(m.row(r)))
      if (!std::isnan(e[0]) && !std::isnan(e[1]) && !(std::abs(e[0]) <= bound && std::abs(e[1]) <= bound)) {
        e = cv::Vec2f(kNaN, kNaN);
        ++n;
      }
  return n;
}

struct SidecarHeader {
  char magic[8];
  uint32_t plan_cols, plan_rows, image_width, image_height;
};
}  // namespace

fs::path calib_sidecar_path(const fs::path& json_path) {
  fs::path p = json_path;
  p.replace_extension(".bin");
  return p;
}

void CalibTable::check_image_size(int width, int height, const std::string& image_name) const {
  if (width != image_width || height != image_height)
    throw InputError(image_name + ": image is " + std::to_string(width) + "x" + std::to_string(height) +
                     " but the calibration is for " + std::to_string(image_width) + "x" +
                     std::to_string(image_height));
}

CalibTable CalibTable::from_camera(const CameraModel& cam, const PlanGeometry& plan) {
  CalibTable t;
  t.plan = plan;
  t.image_width = cam.intrinsics().width;
  t.image_height = cam.intrinsics().height;
  t.plan_to_image.create(plan.rows(), plan.cols(), CV_32FC2);
  for (int r = 0; r < plan.rows(); ++r) {
    auto* row = t.plan_to_image.ptr<cv::Vec2f>(r);
    for (int c = 0; c < plan.cols(); ++c) {
      cv::Point2d uv;
      if (cam.floor_to_pixel({plan.col_x(c), plan.row_y(r)}, uv))
        row[c] = cv::Vec2f(static_cast<float>(uv.x), static_cast<float>(uv.y));
      else
        row[c] = cv::Vec2f(kNaN, kNaN);
    }
  }
  t.image_to_floor.create(t.image_height, t.image_width, CV_32FC2);
  for (int v = 0; v < t.image_height; ++v) {
    auto* row = t.image_to_floor.ptr<cv::Vec2f>(v);
    for (int u = 0; u < t.image_width; ++u) {
      Vec2 f;
      const bool ok = cam.pixel_to_floor({double(u), double(v)}, f) && f.x >= plan.x_min &&
                      f.x < plan.x_max && f.y > plan.y_min && f.y <= plan.y_max;
      row[u] = ok ? cv::Vec2f(static_cast<float>(f.x), static_cast<float>(f.y)) : cv::Vec2f(kNaN, kNaN);
    }
  }
  t.meta = Json{{"method", "exact"}, {"camera", cam.to_json()}};
  return t;
}

void CalibTable::save(const fs::path& json_path) const {
  const fs::path bin = calib_sidecar_path(json_path);
  {
    AtomicFile f(bin, std::ios::binary);
    SidecarHeader h{};
    std::memcpy(h.magic, kMagic, sizeof kMagic);
    h.plan_cols = static_cast<uint32_t>(plan.cols());
    h.plan_rows = static_cast<uint32_t>(plan.rows());
    h.image_width = static_cast<uint32_t>(image_width);
    h.image_height = static_cast<uint32_t>(image_height);
    f.stream().write(reinterpret_cast<const char*>(&h), sizeof h);
    for (const cv::Mat* m : {&plan_to_image, &image_to_floor}) {
      CV_Assert(m->isContinuous() && m->type() == CV_32FC2);
      f.stream().write(reinterpret_cast<const char*>(m->data), static_cast<std::streamsize>(m->total() * m->elemSize()));
    }
    f.commit();
  }
  Json doc = {{"format", "tileloc-calib"},
              {"version", kCalibFormatVersion},
              {"image", {{"width", image_width}, {"height", image_height}}},
              {"plan", {{"x_min", plan.x_min}, {"x_max", plan.x_max}, {"y_min", plan.y_min},
                        {"y_max", plan.y_max}, {"cell", plan.cell}, {"cols", plan.cols()}, {"rows", plan.rows()}}},
              {"table", bin.filename().string()},
              {"meta", meta}};
  write_json_file(json_path, doc);
}

CalibTable CalibTable::load(const fs::path& json_path) {
  const Json doc = read_json_file(json_path);
  const Where w{json_path.string(), 0};
  // (a "format" of another type is the same error, not a JSON type exception escaping)
  const auto format = doc.is_object() ? doc.find("format") : doc.end();
  if (format == doc.end() || !format->is_string() || format->get<std::string>() != "tileloc-calib")
    throw InputError(w.file, 0, "format", "not a tileloc calibration file (expected \"tileloc-calib\")");
  const long long ver = require_int(doc, "version", w);
  if (ver != kCalibFormatVersion)
    throw InputError(w.file, 0, "version", "unsupported calibration format version " + std::to_string(ver));
  CalibTable t;
  t.image_width = static_cast<int>(require_int(doc, "image.width", w));
  t.image_height = static_cast<int>(require_int(doc, "image.height", w));
  t.plan.x_min = require_number(doc, "plan.x_min", w);
  t.plan.x_max = require_number(doc, "plan.x_max", w);
  t.plan.y_min = require_number(doc, "plan.y_min", w);
  t.plan.y_max = require_number(doc, "plan.y_max", w);
  t.plan.cell = require_number(doc, "plan.cell", w);
  if (t.image_width <= 0 || t.image_height <= 0 || t.image_width > 20000 || t.image_height > 20000)
    throw InputError(w.file, 0, "image", "image size out of range");
  if (!(t.plan.cell > 0) || !(t.plan.x_max > t.plan.x_min) || !(t.plan.y_max > t.plan.y_min) ||
      t.plan.cols() > 20000 || t.plan.rows() > 20000 || t.plan.cols() < 1 || t.plan.rows() < 1)
    throw InputError(w.file, 0, "plan", "plan-view geometry out of range");
  // cols and rows, when given, are what x_min..x_max and y_min..y_max in cells make
  for (const auto& [field, n] : {std::pair{"plan.cols", t.plan.cols()}, std::pair{"plan.rows", t.plan.rows()}})
    if (has_field(doc, field) && require_int(doc, field, w) != n)
      throw InputError(w.file, 0, field, "does not match the plan area and cell (" + std::to_string(n) + ")");
  if (doc.contains("meta")) t.meta = doc["meta"];
  const fs::path bin = json_path.parent_path() / require_string(doc, "table", w);
  std::ifstream in(bin, std::ios::binary);
  if (!in) throw IoError(bin.string() + ": cannot open calibration table");
  SidecarHeader h{};
  in.read(reinterpret_cast<char*>(&h), sizeof h);
  if (!in || std::memcmp(h.magic, kMagic, sizeof kMagic) != 0)
    throw InputError(bin.string() + ": not a tileloc calibration table (bad magic)");
  if (int(h.plan_cols) != t.plan.cols() || int(h.plan_rows) != t.plan.rows() ||
      int(h.image_width) != t.image_width || int(h.image_height) != t.image_height)
    throw InputError(bin.string() + ": table dimensions do not match " + json_path.string());
  // Check the sidecar's size before allocating the tables (a corrupt JSON must not make us
  // allocate gigabytes); a FIFO or other file without a size is just read.
  const std::uintmax_t need =
      sizeof h + (std::uintmax_t(t.plan.rows()) * std::uintmax_t(t.plan.cols()) +
                  std::uintmax_t(t.image_width) * std::uintmax_t(t.image_height)) * sizeof(cv::Vec2f);
  std::error_code size_ec;
  const std::uintmax_t have = fs::file_size(bin, size_ec);
  if (!size_ec && have < need)
    throw InputError(bin.string() + ": truncated calibration table (" + std::to_string(have) + " bytes, expected " +
                     std::to_string(need) + ")");
  t.plan_to_image.create(t.plan.rows(), t.plan.cols(), CV_32FC2);
  t.image_to_floor.create(t.image_height, t.image_width, CV_32FC2);
  for (cv::Mat* m : {&t.plan_to_image, &t.image_to_floor}) {
    in.read(reinterpret_cast<char*>(m->data), static_cast<std::streamsize>(m->total() * m->elemSize()));
    if (!in) throw InputError(bin.string() + ": truncated calibration table");
  }
  // Entries no camera produces (inf, 1e30) are cells and pixels that see no floor, as NaN says.
  const long odd = mark_unusable(t.plan_to_image, kMaxTablePixel) + mark_unusable(t.image_to_floor, kMaxTableFloor);
  if (odd > 0)
    log_warn(bin.string() + ": " + std::to_string(odd) + " table entries not finite or out of bounds, taken as off-floor");
  return t;
}

}  // namespace tileloc
