// Fuzzes the calibration table loader: the input is the JSON metadata file, a NUL byte, then the
// binary TLCALIB1 sidecar. Any byte string must give a table or an InputError/IoError, never a
// crash, a huge allocation, or any other exception.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "fuzz_common.hpp"
#include "tileloc/calib/table.hpp"
#include "tileloc/core/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (1 << 20)) return 0;
  const void* nul = std::memchr(data, 0, size);
  const size_t json_size = nul ? static_cast<size_t>(static_cast<const uint8_t*>(nul) - data) : size;
  const size_t bin_off = nul ? json_size + 1 : size;
  tileloc_fuzz::write_scratch("calib.bin", data + bin_off, size - bin_off);
  const auto json = tileloc_fuzz::write_scratch("calib.json", data, json_size);
  try {
    const tileloc::CalibTable t = tileloc::CalibTable::load(json);
    if (t.plan_to_image.rows != t.plan.rows() || t.plan_to_image.cols != t.plan.cols() ||
        t.image_to_floor.rows != t.image_height || t.image_to_floor.cols != t.image_width)
      std::abort();
    try {
      t.check_image_size(t.image_width, t.image_height, "fuzz.pgm");
    } catch (const tileloc::InputError&) {
      std::abort();  // the table's own size must be accepted
    }
  } catch (const tileloc::InputError&) {
  } catch (const tileloc::IoError&) {
  }
  return 0;
}
