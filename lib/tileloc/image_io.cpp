#include "tileloc/image_io.hpp"

#include <opencv2/imgcodecs.hpp>
#include <system_error>
#include <vector>

#include "tileloc/errors.hpp"
#include "tileloc/records.hpp"

namespace tileloc {
namespace fs = std::filesystem;

cv::Mat load_mono8(const fs::path& path, const std::string& what) {
  const std::string pre = what.empty() ? "" : what + ": ";
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(pre + path.string() + ": image not found");
  cv::Mat img;
  try {
    img = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {  // e.g. a header claiming more pixels than OpenCV allows
    throw InputError(pre + path.string() + ": unreadable or corrupt image (" + e.err + ")");
  }
  if (img.empty()) throw InputError(pre + path.string() + ": unreadable or corrupt image");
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
