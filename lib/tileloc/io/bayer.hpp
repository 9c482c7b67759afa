#pragma once
// Raw Bayer RGGB frames straight to 8-bit gray (thesis 4.2 and appendix A).
//
// Sensor pattern RGGB: pixel (row 0, col 0) = R, (0,1) = G, (1,0) = G, (1,1) = B.
// OpenCV names its Bayer codes after the 2x2 block starting at (row 1, col 1), so an RGGB sensor
// is OpenCV's "BayerBG" (cv::COLOR_BayerBG2GRAY); test_bayer.cpp checks this on a known image.
#include <string>

#include <opencv2/core.hpp>

namespace tileloc {

enum class BayerMethod {
  // Full-resolution gray without building RGB: every output pixel is the 3x3 binomial
  // ([1 2 1] x [1 2 1] / 16) weighted sum of its neighbourhood. On any Bayer mosaic that sum
  // holds exactly one R share of 1/4, G shares of 1/2 and one B share of 1/4, whatever the
  // pixel's own colour, so gray = (R + 2G + B) / 4 centred on the pixel (no half-pixel shift,
  // no half resolution). One separable pass; it also smooths sensor noise slightly.
  direct,
  // OpenCV's demosaic to gray (bilinear interpolation of R, G, B, then the ITU-R 601 luma
  // 0.299 R + 0.587 G + 0.114 B), via cv::COLOR_BayerBG2GRAY.
  demosaic,
};

std::string to_string(BayerMethod m);
// "direct" or "demosaic"; throws UsageError otherwise.
BayerMethod parse_bayer_method(const std::string& s);

// raw: CV_8UC1 mosaic with the RGGB pattern (pixel (0,0) = R). Returns CV_8UC1 of the same size.
// Throws InputError when raw is not 8-bit single-channel, or (demosaic) smaller than 2x2.
cv::Mat bayer_rggb_to_gray(const cv::Mat& raw, BayerMethod method = BayerMethod::direct);
// Same, writing into gray (reallocated only when the size changes).
void bayer_rggb_to_gray(const cv::Mat& raw, cv::Mat& gray, BayerMethod method);

// The direct method written out as two plain integer passes (horizontal then vertical [1 2 1],
// (sum + 8) >> 4, reflect-101 borders): the clear reference the fast path is tested against.
void bayer_direct_reference(const cv::Mat& raw, cv::Mat& gray);

// Builds an RGGB mosaic from a BGR image (CV_8UC3): each pixel keeps the channel its filter
// passes. For tilesim-style rendering and for tests.
cv::Mat bgr_to_bayer_rggb(const cv::Mat& bgr);

}  // namespace tileloc
