#include "tileloc/io/frame_image.hpp"

#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"

namespace tileloc {
namespace fs = std::filesystem;

PixelFormat frame_pixel_format(const Json& rec, const Where& w) {
  if (!rec.contains("pixel")) return PixelFormat::gray8;
  const std::string s = require_string(rec, "pixel", w);
  if (const std::optional<PixelFormat> p = parse_pixel_format(s)) return *p;
  throw_field_error(w, "pixel", "unknown pixel format \"" + s + "\" (expected \"gray8\" or \"bayer_rggb8\")");
}

FrameImage load_frame_gray(const Json& rec, const Where& w, const RecordReader& reader, BayerMethod bayer) {
  return load_frame_gray(rec, w, reader.base_dir(), bayer);
}

FrameImage load_frame_gray(const Json& rec, const Where& w, const fs::path& base_dir, BayerMethod bayer) {
  FrameImage f;
  f.pixel = frame_pixel_format(rec, w);
  const std::string rel = require_string(rec, "image", w);
  if (rel.empty()) throw_field_error(w, "image", "empty image path");
  const fs::path p(rel);
  f.path = p.is_absolute() ? p : base_dir / p;
  const std::string name = f.path.string();
  cv::Mat img;
  if (const std::string why = read_image_file(f.path, img); !why.empty())
    throw_field_error(w, "image", name + ": " + why);
  if (img.depth() != CV_8U) throw_field_error(w, "image", name + ": image is not 8-bit");
  if (img.channels() != 1) {
    if (f.pixel == PixelFormat::bayer_rggb8)
      throw_field_error(w, "pixel", "\"bayer_rggb8\" but " + name + " has " + std::to_string(img.channels()) +
                                        " channels (a colour image, not a raw mosaic)");
    throw_field_error(w, "image", name + ": image has " + std::to_string(img.channels()) +
                                      " channels; \"gray8\" needs a single-channel image");
  }
  if (f.pixel == PixelFormat::bayer_rggb8) {
    if (img.cols < 2 || img.rows < 2) throw_field_error(w, "image", name + ": Bayer mosaic smaller than 2x2");
    bayer_rggb_to_gray(img, f.gray, bayer);
  } else {
    f.gray = img;
  }
  return f;
}

}  // namespace tileloc
