// Fuzzes the picks reader of tilecalib (tileloc-records(5) picks) and the grouping / outlier
// rejection / averaging that follows it: any byte string must give picks or InputErrors, never a
// crash, hang or other exception.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_common.hpp"
#include "tileloc/calib/calibration.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/core/errors.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  tileloc::set_log_level(tileloc::LogLevel::quiet);  // --skip-invalid warnings on every input
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (1 << 14)) return 0;  // a few hundred picks at most: grouping is quadratic
  const auto path = tileloc_fuzz::write_scratch("picks.jsonl", data, size);
  for (bool skip : {false, true}) {
    tileloc::ReadPicksOptions opt;
    opt.skip_invalid = skip;
    opt.check_snapshots = false;
    std::vector<tileloc::Pick> picks;
    try {
      picks = tileloc::read_picks(path.string(), opt);
    } catch (const tileloc::InputError&) {
      if (skip) std::abort();  // with skip_invalid every record-level error is a warning
      continue;
    }
    try {
      const tileloc::PointSet ps = tileloc::group_picks(picks);
      (void)tileloc::points_report(ps).dump();
    } catch (const tileloc::InputError&) {
    }
  }
  return 0;
}
