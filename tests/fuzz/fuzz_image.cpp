// Fuzzes image loading of the formats records reference (PGM headers, wrong sizes, depths,
// truncation) through the suite's own loader, load_mono8 (what tileplan and tilematch use): any
// file must give an 8-bit single-channel image or an InputError, never a crash or other
// exception (an OpenCV exception escaping was exit 6 "internal error" instead of bad input).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include <opencv2/core.hpp>

#include "fuzz_common.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"

// OpenCV allows headers of up to 2^30 pixels (2 GiB for 16-bit) and allocates before it finds the
// data missing; that is its documented limit, not ours, so cap it below libFuzzer's malloc limit.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  setenv("OPENCV_IO_MAX_IMAGE_PIXELS", "67108864", 1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (1 << 20)) return 0;
  // The extension picks nothing (OpenCV sniffs the signature), but keep it realistic.
  const auto path = tileloc_fuzz::write_scratch("frame.pgm", data, size);
  try {
    const cv::Mat img = tileloc::load_mono8(path, "image");
    if (img.empty() || img.depth() != CV_8U || img.channels() != 1) std::abort();
    // touch the last pixel of every row (an undersized buffer shows under ASan)
    int s = 0;
    for (int r = 0; r < img.rows; ++r) s += img.ptr<uchar>(r)[img.cols - 1];
    static volatile int sink;
    sink = s;
  } catch (const tileloc::InputError&) {
  }
  return 0;
}
