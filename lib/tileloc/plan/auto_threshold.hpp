#pragma once
// Automatic edge thresholds from a frame's own response histogram, one per detector and in the
// detector's own strength units (edges.hpp), and the strong-edged-floor rule.
//
// Every histogram samples every fourth pixel of every second row of the smoothed image (outside
// the mask); its median is a robust measure of the floor's speckle and the sensor noise, and the
// thresholds are fixed multiples of it (auto_factors):
//  sobel   : the 3x3 Sobel magnitude of every sample (the fused pass's own bins: edges.cpp)
//  canny   : the Sobel magnitude of the samples that are a maximum across their edge (the
//            non-maximum suppression Canny's hysteresis runs on), so that the pair is Canny's own
//  laplace : the Laplacian's jump at the zero crossings between a sample and its right and lower
//            neighbours (what the detector compares)
//  wlv     : the weighted local standard deviation of every sample
// Strong-edged floors (checkerboard tiles, dark grout on white tiles): on tilesim's floor a
// fifth of the samples lie above 2.1 times the median Sobel magnitude at most, even with walls
// and tape in view, while where the grid lines are the strongest edges that quantile is above
// 3.2 times it; above strong_edge_ratio the frame is taken as such a floor and the upper
// threshold and the sobel guard, which would drop the grid itself, are off.
#include <cstddef>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/plan/edges.hpp"

namespace tileloc {

// A response histogram: bin k counts the samples with floor(response / bin) == k.
struct ResponseHistogram {
  double bin = 1.0;
  std::vector<long> count;
  long total() const;
  // The q-quantile (0 < q < 1) with linear interpolation inside its bin; 0 when empty.
  double quantile(double q) const;
};

// The default (low, high) multiples of the histogram median per detector.
EdgeThresholds auto_factors(EdgeDetector d);

// The histogram auto_thresholds() reads for o.detector on the smoothed image.
ResponseHistogram response_histogram(const cv::Mat& smoothed, const EdgeOptions& o);

// Whether the Sobel-magnitude histogram is that of a strong-edged floor (see above): its
// strong_quantile is above ratio times its median. ratio <= 0: never.
constexpr double kStrongEdgeQuantile = 0.8;
// On a strong-edged floor the lower threshold is at least this quantile of the detector's
// response (0.9; canny's histogram, of ridge samples only, 0.85): the speckle of bright tiles
// reaches several times the median there.
double strong_edge_low_quantile(EdgeDetector d);
// Canny's automatic upper (seed) threshold is at most this quantile of its ridge histogram.
constexpr double kCannySeedQuantile = 0.99;
bool strong_edged_floor(const ResponseHistogram& sobel, double ratio);

// low/high = the factors (o's, or auto_factors' where NaN) times the median of hist; the
// detector's fixed defaults when hist is empty. Does not apply the strong-edge rule.
EdgeThresholds thresholds_from_histogram(const ResponseHistogram& hist, const EdgeOptions& o);

}  // namespace tileloc
