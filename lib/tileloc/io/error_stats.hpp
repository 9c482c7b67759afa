#pragma once
// A summary of a sample of errors (pixels, millimetres, metres, radians): the one error
// summary of the suite, used by the calibration's checks and by the trajectory errors.
#include <vector>

#include "tileloc/io/records.hpp"

namespace tileloc {

struct ErrorStats {
  long n = 0;
  double mean = 0, rms = 0, p95 = 0, max = 0;
  double last = 0;  // the sample's last value (e.g. the final pose's error)
  // {n, mean, rms, p95, max}: the calibration reports' form.
  Json to_json() const;
};
// Summary of v in its order (last = v.back()); p95 is the ceil(0.95 n)-th smallest value.
ErrorStats error_stats(std::vector<double> v);

}  // namespace tileloc
