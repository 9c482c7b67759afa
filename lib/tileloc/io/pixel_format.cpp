#include "tileloc/io/pixel_format.hpp"

namespace tileloc {

const char* pixel_format_name(PixelFormat p) { return p == PixelFormat::bayer_rggb8 ? "bayer_rggb8" : "gray8"; }

std::optional<PixelFormat> parse_pixel_format(const std::string& s) {
  if (s == "gray8") return PixelFormat::gray8;
  if (s == "bayer_rggb8") return PixelFormat::bayer_rggb8;
  return std::nullopt;
}

}  // namespace tileloc
