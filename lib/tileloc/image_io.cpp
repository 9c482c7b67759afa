#include "tileloc/image_io.hpp"

#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <system_error>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "tileloc/errors.hpp"
#include "tileloc/records.hpp"

namespace tileloc {
namespace fs = std::filesystem;

namespace {

uint32_t be32(const unsigned char* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

// CRC-32 as PNG defines it (ISO 3309, polynomial 0xedb88320, reflected), over type and data.
uint32_t png_crc(const unsigned char* p, size_t n) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

}  // namespace

std::string png_structure_error(const unsigned char* data, size_t size) {
  if (size < 8 || std::memcmp(data, kPngSignature, 8) != 0) return "not a PNG signature";
  size_t at = 8;
  for (int index = 0;; ++index) {
    if (size - at < 12) return "truncated (no IEND chunk)";
    const uint32_t len = be32(data + at);
    const std::string type(reinterpret_cast<const char*>(data + at + 4), 4);
    if (len > 0x7fffffffu || size - at - 12 < len)
      return "truncated in chunk " + std::to_string(index) + " (" + type + ")";
    if (index == 0 && type != "IHDR") return "first chunk is not IHDR";
    if (png_crc(data + at + 4, size_t(len) + 4) != be32(data + at + 8 + len))
      return "CRC error in chunk " + std::to_string(index) + " (" + type + ")";
    at += 12 + size_t(len);
    if (type == "IEND") return "";
  }
}

std::string read_image_file(const fs::path& path, cv::Mat& img) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return "image not found";
  const auto size = fs::file_size(path, ec);
  if (ec) return "unreadable image (" + ec.message() + ")";
  std::vector<unsigned char> buf(static_cast<size_t>(size));
  std::ifstream in(path, std::ios::binary);
  if (!in) return "unreadable image (cannot open it)";
  if (size > 0 && !in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(size)))
    return "unreadable image (read error)";
  if (buf.size() >= 8 && std::memcmp(buf.data(), kPngSignature, 8) == 0) {
    const std::string why = png_structure_error(buf.data(), buf.size());
    if (!why.empty()) return "unreadable or corrupt image (PNG " + why + ")";
  }
  try {
    img = buf.empty() ? cv::Mat() : cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {  // e.g. a header claiming more pixels than OpenCV allows
    return "unreadable or corrupt image (" + e.err + ")";
  }
  if (img.empty()) return "unreadable or corrupt image";
  return "";
}

cv::Mat load_mono8(const fs::path& path, const std::string& what) {
  const std::string pre = what.empty() ? "" : what + ": ";
  cv::Mat img;
  if (const std::string why = read_image_file(path, img); !why.empty())
    throw InputError(pre + path.string() + ": " + why);
  if (img.depth() != CV_8U) throw InputError(pre + path.string() + ": image is not 8-bit");
  if (img.channels() != 1)
    throw InputError(pre + path.string() + ": image has " + std::to_string(img.channels()) +
                     " channels; expected a single-channel gray or raw Bayer image");
  return img;
}

void write_image(const fs::path& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  std::string ext = path.extension().string();
  if (ext.empty()) ext = ".pgm";
  if (!cv::imencode(ext, img, buf)) throw IoError(path.string() + ": cannot encode image as " + ext);
  AtomicFile f(path, std::ios::binary);
  f.stream().write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  f.commit();
}

}  // namespace tileloc
