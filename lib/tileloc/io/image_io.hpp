#pragma once
// Image files referenced by records: checked loading and atomic writing.
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace tileloc {

// Reads and decodes an image file (any format OpenCV reads, unchanged). Returns "" or what is
// wrong with the file ("image not found", "unreadable or corrupt image ..."), for the caller to
// report with its own context. The structure of PNG, binary PGM/PPM and JPEG files is checked
// before they are decoded: a PNG chunk by chunk (lengths, CRCs, IHDR first, IEND present), a
// PGM/PPM's header and raster size, a JPEG's end-of-image marker. libpng, libjpeg and OpenCV's
// PNM reader report a damaged file on stderr themselves (libjpeg then decodes it anyway), which
// would put a second line of their own beside the tool's one-line error.
// Files that are not regular (a directory, FIFO or device) are refused, and a PNG whose header
// claims more than kMaxImagePixels is refused before it is decoded.
inline constexpr unsigned long long kMaxImagePixels = 1ull << 26;  // 8192 x 8192
std::string read_image_file(const std::filesystem::path& path, cv::Mat& img);
// What is wrong with the bytes of a PNG file ("" when its chunk structure is sound).
std::string png_structure_error(const unsigned char* data, size_t size);
// What is wrong with the bytes of a binary PGM (P5) or PPM (P6) file: its header (width, height,
// maxval, # comments) or a raster shorter than they say ("" when sound).
std::string pnm_structure_error(const unsigned char* data, size_t size);
// What is wrong with the bytes of a JPEG file: no SOI signature, or no EOI marker at its end
// (zero padding after it allowed); "" when both are there.
std::string jpeg_structure_error(const unsigned char* data, size_t size);

// Loads an 8-bit single-channel image (PGM/PNG/TIFF...) unchanged. Throws InputError naming the
// file when it is missing, unreadable, not 8-bit or not single-channel (`what` says which record
// field referenced it, e.g. "frames.jsonl:3: image").
cv::Mat load_mono8(const std::filesystem::path& path, const std::string& what = "");
// Writes an image atomically (temp + rename); the format follows the extension.
void write_image(const std::filesystem::path& path, const cv::Mat& img);

}  // namespace tileloc
