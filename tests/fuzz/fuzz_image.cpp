// Fuzzes image decoding of the formats records reference (PGM headers, wrong sizes, truncation)
// through the same checks load_mono8 applies.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/imgcodecs.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (1 << 20)) return 0;
  std::vector<uchar> buf(data, data + size);
  cv::Mat img;
  try {
    img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    return 0;
  }
  if (!img.empty() && img.depth() == CV_8U && img.channels() == 1) {
    volatile int s = 0;
    for (int r = 0; r < img.rows; ++r) s += img.ptr<uchar>(r)[img.cols - 1];
  }
  return 0;
}
