#pragma once
// The strong-edge guard of the dual-threshold edge detectors.
//
// The upper threshold drops the very strong gradients (wall feet, baseboards, tape and strip
// borders, tarp edges, tire streaks), but the shoulders of such an edge, where its smoothed
// gradient decays through the [low, high] band, still pass: every strong distracter line comes
// back as two parallel bands of edge points a few pixels to either side of it. Those bands are
// long and straight, so they bias the heading and the offsets more than any speckle does. The
// guard removes them: a pixel within `radius` pixels of a gradient stronger than factor * high
// is never an edge. What it was measured on: doc/design.md.
#include <cstdint>

#include <opencv2/core.hpp>

namespace tileloc {

struct EdgeGuardOptions {
  double factor = 1.5;  // a gradient above factor * high is "strong"; <= 0: guard off
  int radius = 3;       // px: pixels within this (Chebyshev) distance of a strong one are dropped
  bool enabled() const { return factor > 0 && radius >= 0; }
};

// The guard's bound on the squared 3x3 Sobel magnitude: a pixel is strong when
// gx^2 + gy^2 > *t2. False when the guard drops nothing (off, high not finite/positive, or the
// bound above any 8-bit Sobel magnitude). The one definition of "strong" for every guard path.
bool strong_edge_bound(double high, const EdgeGuardOptions& o, int32_t* t2);

// CV_8UC1 mask of the image size, 255 where the guard drops pixels. `smoothed` is the 8-bit image
// the detector works on; `high` the upper threshold in 3x3-Sobel L2 magnitude units. An empty
// matrix when the guard is off or high is not finite/positive.
cv::Mat strong_edge_mask(const cv::Mat& smoothed, double high, const EdgeGuardOptions& o);

// mask | guard (either may be empty; both CV_8UC1 of the same size when present).
cv::Mat combine_masks(const cv::Mat& mask, const cv::Mat& guard);

}  // namespace tileloc
