#pragma once
// Medians. Two conventions, both in use on purpose: the median proper (the mean of the two
// middle values of an even count), for statistics that are reported or compared across runs;
// and the upper median (the element at size / 2), for robust scales inside an iteration, where
// one nth_element is all that is needed. Quantiles other than the median keep their own
// conventions where they are taken (latency.cpp, io/error_stats.cpp's p95).
#include <vector>

namespace tileloc {

// The median of v (NaN when empty); v is taken by value and reordered.
double median(std::vector<double> v);
// The upper median of v (the element at size / 2 once sorted); reorders v, which must not be
// empty.
double upper_median(std::vector<double>& v);

}  // namespace tileloc
