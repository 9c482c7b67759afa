#include "tileloc/io/error_stats.hpp"

#include <algorithm>
#include <cmath>

namespace tileloc {

ErrorStats error_stats(std::vector<double> v) {
  ErrorStats s;
  s.n = static_cast<long>(v.size());
  if (v.empty()) return s;
  double sum = 0, ss = 0;
  for (double e : v) {
    sum += e;
    ss += e * e;
    s.max = std::max(s.max, e);
  }
  s.mean = sum / s.n;
  s.rms = std::sqrt(ss / s.n);
  s.last = v.back();
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.95 * v.size())) - 1);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  s.p95 = v[k];
  return s;
}

Json ErrorStats::to_json() const { return Json{{"n", n}, {"mean", mean}, {"rms", rms}, {"p95", p95}, {"max", max}}; }

}  // namespace tileloc
