#pragma once
// Elapsed wall-clock time of a stage, for the records' "time_ms" and the logs.
#include <chrono>

namespace tileloc {

// Milliseconds on the steady clock since t0.
inline double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace tileloc
