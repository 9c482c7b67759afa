#pragma once
// Image files referenced by records: checked loading and atomic writing.
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace tileloc {

// Loads an 8-bit single-channel image (PGM/PNG/TIFF...) unchanged. Throws InputError naming the
// file when it is missing, unreadable, not 8-bit or not single-channel (`what` says which record
// field referenced it, e.g. "frames.jsonl:3: image").
cv::Mat load_mono8(const std::filesystem::path& path, const std::string& what = "");
// Writes an image atomically (temp + rename); the format follows the extension.
void write_image(const std::filesystem::path& path, const cv::Mat& img);

}  // namespace tileloc
