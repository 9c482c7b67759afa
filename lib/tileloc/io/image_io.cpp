#include "tileloc/io/image_io.hpp"

#include <array>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <system_error>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "tileloc/core/errors.hpp"
#include "tileloc/io/records.hpp"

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

// The signatures the structure checks know (file format sniffing, as OpenCV does).
bool png_signature(const unsigned char* d, size_t n) { return n >= 8 && std::memcmp(d, kPngSignature, 8) == 0; }
bool pnm_signature(const unsigned char* d, size_t n) { return n >= 2 && d[0] == 'P' && (d[1] == '5' || d[1] == '6'); }
bool jpeg_signature(const unsigned char* d, size_t n) { return n >= 3 && d[0] == 0xff && d[1] == 0xd8 && d[2] == 0xff; }
bool tiff_signature(const unsigned char* d, size_t n) {
  return n >= 4 && ((d[0] == 'I' && d[1] == 'I' && d[2] == 42 && d[3] == 0) || (d[0] == 'M' && d[1] == 'M' && d[2] == 0 && d[3] == 42));
}
bool bmp_signature(const unsigned char* d, size_t n) { return n >= 2 && d[0] == 'B' && d[1] == 'M'; }

}  // namespace

std::string png_structure_error(const unsigned char* data, size_t size) {
  if (!png_signature(data, size)) return "not a PNG signature";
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

namespace {

// A binary PGM/PPM header: the sizes and where the raster starts.
struct PnmHeader {
  unsigned long long width = 0, height = 0, maxval = 0;
  size_t raster = 0;
};

std::string pnm_header(const unsigned char* data, size_t size, PnmHeader& header) {
  if (!pnm_signature(data, size)) return "not a binary PGM/PPM signature";
  size_t at = 2;
  // width, height, maxval: decimal numbers separated by whitespace and # comments
  unsigned long long v[3] = {0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    for (;;) {
      while (at < size && std::isspace(data[at])) ++at;
      if (at < size && data[at] == '#') {
        while (at < size && data[at] != '\n' && data[at] != '\r') ++at;
        continue;
      }
      break;
    }
    if (at >= size) return "truncated header";
    if (!std::isdigit(data[at])) return "malformed header";
    const size_t first = at;
    while (at < size && std::isdigit(data[at])) {
      if (at - first >= 9) return "malformed header (a number of more than 9 digits)";
      v[k] = v[k] * 10 + (data[at++] - '0');
    }
  }
  if (at >= size || !std::isspace(data[at])) return "malformed header";
  ++at;  // the single whitespace character before the raster
  if (v[0] == 0 || v[1] == 0 || v[2] == 0 || v[2] > 65535) return "malformed header (zero size or maxval)";
  const unsigned long long need = v[0] * v[1] * (data[1] == '6' ? 3 : 1) * (v[2] > 255 ? 2 : 1);
  if (size - at < need)
    return "truncated raster (" + std::to_string(size - at) + " of " + std::to_string(need) + " bytes)";
  header = PnmHeader{v[0], v[1], v[2], at};
  return "";
}

}  // namespace

std::string pnm_structure_error(const unsigned char* data, size_t size) {
  PnmHeader header;
  return pnm_header(data, size, header);
}

std::string jpeg_structure_error(const unsigned char* data, size_t size) {
  if (!jpeg_signature(data, size)) return "not a JPEG signature";
  // libjpeg decodes a file cut short with a warning of its own on stderr and grey filler rows;
  // the end-of-image marker (past any zero padding) tells that it is whole.
  size_t end = size;
  while (end > 4 && data[end - 1] == 0) --end;
  if (end < 4 || data[end - 2] != 0xff || data[end - 1] != 0xd9) return "truncated (no end-of-image marker)";
  return "";
}

namespace {

// A PNG with only its critical chunks (IHDR, PLTE, IDAT, IEND): the ancillary ones (colour
// profiles, text, gamma; a lower-case first letter) mean nothing to a gray frame, and libpng,
// reached through OpenCV, prints its own warnings about bad ones on stderr.
std::vector<unsigned char> png_critical_chunks(const unsigned char* data, size_t size) {
  std::vector<unsigned char> out(data, data + 8);
  for (size_t at = 8; at + 12 <= size;) {
    const size_t len = be32(data + at);
    if (!(data[at + 4] & 0x20)) out.insert(out.end(), data + at, data + at + 12 + len);
    at += 12 + len;
  }
  return out;
}

// The size a PNG's IHDR claims, checked against kMaxImagePixels before anything is decoded.
std::string png_size_error(const unsigned char* d, size_t n) {
  if (n < 24) return "";
  const unsigned long long w = be32(d + 16), h = be32(d + 20);
  if (w == 0 || h == 0) return "PNG header claims a zero size";
  if (w * h > kMaxImagePixels)
    return "PNG header claims " + std::to_string(w) + "x" + std::to_string(h) + " pixels, more than the " +
           std::to_string(kMaxImagePixels) + " an image may have";
  return "";
}

std::string file_kind_error(const fs::path& path) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return "image not found";
  if (fs::is_directory(st)) return "not an image file (a directory)";
  return "not an image file (not a regular file: a FIFO, socket or device)";
}

}  // namespace

std::string read_image_file(const fs::path& path, cv::Mat& img) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return file_kind_error(path);
  const auto size = fs::file_size(path, ec);
  if (ec) return "unreadable image (" + ec.message() + ")";
  // One buffer per thread for the file's bytes: tools read an image per frame, and a fresh
  // buffer of the file's size each time (900 KB for a plan view) cost more in page faults than
  // the reading itself.
  thread_local std::vector<unsigned char> buf;
  buf.resize(static_cast<size_t>(size));
  std::ifstream in(path, std::ios::binary);
  if (!in) return "unreadable image (cannot open it)";
  if (size > 0 && !in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(size)))
    return "unreadable image (read error)";
  const unsigned char* d = buf.data();
  const size_t n = buf.size();
  std::string format, why;
  PnmHeader pnm;
  if (n >= 2 && d[0] == 'P' && d[1] >= '1' && d[1] <= '4')
    return std::string("unreadable image (plain PNM P") + char(d[1]) +
           " is not supported: write binary PGM P5, e.g. with pnmtopnm or convert)";
  if (png_signature(d, n)) {
    format = "PNG", why = png_structure_error(d, n);
    if (why.empty()) {
      if (const std::string big = png_size_error(d, n); !big.empty()) return "unreadable or corrupt image (" + big + ")";
      buf = png_critical_chunks(d, n);
    }
  }
  else if (pnm_signature(d, n))
    format = d[1] == '5' ? "PGM" : "PPM", why = pnm_header(d, n, pnm);
  else if (jpeg_signature(d, n))
    format = "JPEG", why = jpeg_structure_error(d, n);
  if (!why.empty()) return "unreadable or corrupt image (" + format + " " + why + ")";
  // Only formats OpenCV decodes from memory reach it: for the others (PFM, Sun raster, ...) it
  // writes the bytes to a temporary file, and a decoder that throws leaves that file behind.
  if (format.empty() && n > 0 && !tiff_signature(d, n) && !bmp_signature(d, n))
    return "unreadable or corrupt image (not a PGM, PPM, PNG, TIFF, BMP or JPEG file)";
  if (format == "PGM" && pnm.maxval == 255) {  // 8-bit binary PGM (plan views, raw frames): as is
    const int w = static_cast<int>(pnm.width), h = static_cast<int>(pnm.height);
    img.create(h, w, CV_8UC1);
    for (int r = 0; r < h; ++r) std::memcpy(img.ptr<uchar>(r), d + pnm.raster + static_cast<size_t>(r) * w, w);
    return "";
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
  std::string ext = path.extension().string();
  if (ext.empty()) ext = ".pgm";
  if ((ext == ".pgm" || ext == ".PGM") && img.type() == CV_8UC1 && !img.empty()) {
    // Binary PGM written row by row: cv::imencode builds the file in a fresh buffer of the
    // image's size first, and for tileplan --save-plan (a 900 KB plan view per frame) the page
    // faults of that buffer and of its copy were most of the 6 ms per frame that saving took.
    AtomicFile f(path, std::ios::binary);
    f.stream() << "P5\n" << img.cols << ' ' << img.rows << "\n255\n";
    for (int r = 0; r < img.rows; ++r)
      f.stream().write(reinterpret_cast<const char*>(img.ptr<uchar>(r)), static_cast<std::streamsize>(img.cols));
    f.commit();
    return;
  }
  std::vector<uchar> buf;
  if (!cv::imencode(ext, img, buf)) throw IoError(path.string() + ": cannot encode image as " + ext);
  AtomicFile f(path, std::ios::binary);
  f.stream().write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  f.commit();
}

}  // namespace tileloc
