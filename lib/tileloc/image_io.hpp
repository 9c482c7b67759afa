#pragma once
// Image files referenced by records: checked loading and atomic writing.
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace tileloc {

// Reads and decodes an image file (any format OpenCV reads, unchanged). Returns "" or what is
// wrong with the file ("image not found", "unreadable or corrupt image ..."), for the caller to
// report with its own context. A PNG file is walked chunk by chunk (lengths, CRCs, IHDR first,
// IEND present) before it is decoded: libpng reports a damaged file on stderr itself, which
// would put a second line of its own beside the tool's one-line error.
std::string read_image_file(const std::filesystem::path& path, cv::Mat& img);
// What is wrong with the bytes of a PNG file ("" when its chunk structure is sound).
std::string png_structure_error(const unsigned char* data, size_t size);

// Loads an 8-bit single-channel image (PGM/PNG/TIFF...) unchanged. Throws InputError naming the
// file when it is missing, unreadable, not 8-bit or not single-channel (`what` says which record
// field referenced it, e.g. "frames.jsonl:3: image").
cv::Mat load_mono8(const std::filesystem::path& path, const std::string& what = "");
// Writes an image atomically (temp + rename); the format follows the extension.
void write_image(const std::filesystem::path& path, const cv::Mat& img);

}  // namespace tileloc
