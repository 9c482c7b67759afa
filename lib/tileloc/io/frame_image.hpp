#pragma once
// Loading the image a frame record points to, as 8-bit gray.
// Frame record fields used: "image" (path, relative to the record file's directory or --root)
// and "pixel": "gray8" (used as is) or "bayer_rggb8" (raw RGGB mosaic, converted with
// bayer_rggb_to_gray). A record without "pixel" is treated as "gray8".
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/io/pixel_format.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

struct FrameImage {
  cv::Mat gray;                // CV_8UC1
  std::filesystem::path path;  // resolved image path
  PixelFormat pixel = PixelFormat::gray8;
};

// Reads "pixel" (absent = gray8). Throws InputError "file:line: pixel: ..." for other values.
PixelFormat frame_pixel_format(const Json& rec, const Where& w);

// Loads and converts the frame's image. Throws InputError "file:line: image: ..." when the field
// is missing, the file does not exist or cannot be decoded, is not 8-bit, or has colour channels
// (a "bayer_rggb8" flag on a 3-channel image is named as such).
FrameImage load_frame_gray(const Json& rec, const Where& w, const RecordReader& reader,
                           BayerMethod bayer = BayerMethod::direct);
// The same with an explicit base directory for relative paths.
FrameImage load_frame_gray(const Json& rec, const Where& w, const std::filesystem::path& base_dir,
                           BayerMethod bayer = BayerMethod::direct);

}  // namespace tileloc
