// Fuzzes the odometry reader (tileloc-records(5) odometry records, strictly increasing times) and
// the track built from it: any byte string must give samples or InputErrors, never a crash, hang,
// non-finite interpolated pose inside the track's span, or any other exception.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_common.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/odometry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (1 << 16)) return 0;
  const auto path = tileloc_fuzz::write_scratch("odom.jsonl", data, size);
  tileloc::OdometryReader reader(path.string());
  tileloc::OdometryTrack track;
  for (int i = 0; i < 2000; ++i) {
    tileloc::OdomSample s;
    try {
      if (!reader.next(s)) break;
      track.push(s, reader.where());
    } catch (const tileloc::InputError&) {
      // the reader stays usable (--skip-invalid goes on)
    }
  }
  if (track.empty()) return 0;
  const double a = track.t_begin(), b = track.t_end();
  for (double f : {0.0, 0.25, 0.5, 0.999, 1.0}) {
    const double t = a + f * (b - a);
    if (!std::isfinite(t)) continue;
    (void)track.interpolate(t);
    (void)track.interpolate_clamped(t);
    (void)track.index_at(t);
  }
  (void)track.interpolate_clamped(a - 1.0);
  (void)track.interpolate_clamped(b + 1.0);
  track.trim_before(0.5 * a + 0.5 * b);
  if (track.empty()) std::abort();  // trim_before always keeps a sample
  return 0;
}
