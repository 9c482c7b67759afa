#pragma once
// The pixel formats of 8-bit frames (a frame record's "pixel" field, tileloc-records(5)): what
// the capture writes and what the image loader converts.
#include <optional>
#include <string>

namespace tileloc {

enum class PixelFormat { gray8, bayer_rggb8 };
// "gray8" / "bayer_rggb8".
const char* pixel_format_name(PixelFormat p);
inline std::string to_string(PixelFormat p) { return pixel_format_name(p); }
// Parses a record's "pixel" value; returns nullopt for an unknown name.
std::optional<PixelFormat> parse_pixel_format(const std::string& s);

}  // namespace tileloc
