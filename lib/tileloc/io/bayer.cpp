#include "tileloc/io/bayer.hpp"

#include <opencv2/imgproc.hpp>

#include "tileloc/core/errors.hpp"

namespace tileloc {

std::string to_string(BayerMethod m) { return m == BayerMethod::direct ? "direct" : "demosaic"; }

BayerMethod parse_bayer_method(const std::string& s) {
  if (s == "direct") return BayerMethod::direct;
  if (s == "demosaic") return BayerMethod::demosaic;
  throw UsageError("unknown Bayer method '" + s + "' (expected direct or demosaic)");
}

void bayer_rggb_to_gray(const cv::Mat& raw, cv::Mat& gray, BayerMethod method) {
  if (raw.type() != CV_8UC1)
    throw InputError("Bayer to gray: expected an 8-bit single-channel raw mosaic, got " +
                     std::to_string(raw.channels()) + " channel(s) of depth " + std::to_string(raw.depth()));
  if (raw.empty()) throw InputError("Bayer to gray: empty image");
  if (method == BayerMethod::demosaic) {
    if (raw.rows < 2 || raw.cols < 2) throw InputError("Bayer to gray: mosaic smaller than 2x2");
    // RGGB sensor = OpenCV "BG" (OpenCV names the pattern by the block at (1,1)).
    cv::cvtColor(raw, gray, cv::COLOR_BayerBG2GRAY);
    return;
  }
  if (raw.cols < 2 || raw.rows < 2) {
    raw.copyTo(gray);
    return;
  }
  // The 3x3 binomial with reflect-101 borders (the mirrored neighbours keep the mosaic's parity,
  // so the (R + 2G + B) / 4 identity also holds on the first and last rows and columns).
  // OpenCV's 8-bit GaussianBlur is a bit-exact fixed-point filter: with the 3x3 kernel (sigma 0:
  // [1/4 1/2 1/4], exact in its 8 fractional bits) it computes (sum + 8) >> 4 exactly like
  // bayer_direct_reference(), with SIMD (about 5x faster than the scalar loops on 640x480).
  // test_bayer.cpp checks the two agree on every pixel of random mosaics of odd and even sizes.
  cv::GaussianBlur(raw, gray, cv::Size(3, 3), 0, 0, cv::BORDER_REFLECT_101 | cv::BORDER_ISOLATED);
}

void bayer_direct_reference(const cv::Mat& raw, cv::Mat& gray) {
  CV_Assert(raw.type() == CV_8UC1 && !raw.empty());
  const int w = raw.cols, h = raw.rows;
  if (w < 2 || h < 2) {
    raw.copyTo(gray);
    return;
  }
  cv::Mat out(h, w, CV_8UC1);
  cv::Mat tmp(h, w, CV_16UC1);
  for (int v = 0; v < h; ++v) {  // horizontal [1 2 1]
    const uchar* s = raw.ptr<uchar>(v);
    ushort* d = tmp.ptr<ushort>(v);
    d[0] = static_cast<ushort>(2 * s[1] + 2 * s[0]);
    for (int u = 1; u < w - 1; ++u) d[u] = static_cast<ushort>(s[u - 1] + 2 * s[u] + s[u + 1]);
    d[w - 1] = static_cast<ushort>(2 * s[w - 2] + 2 * s[w - 1]);
  }
  for (int v = 0; v < h; ++v) {  // vertical [1 2 1], rounded
    const ushort* a = tmp.ptr<ushort>(v == 0 ? 1 : v - 1);
    const ushort* b = tmp.ptr<ushort>(v);
    const ushort* c = tmp.ptr<ushort>(v == h - 1 ? h - 2 : v + 1);
    uchar* d = out.ptr<uchar>(v);
    for (int u = 0; u < w; ++u) d[u] = static_cast<uchar>((a[u] + 2 * b[u] + c[u] + 8) >> 4);
  }
  gray = out;
}

cv::Mat bayer_rggb_to_gray(const cv::Mat& raw, BayerMethod method) {
  cv::Mat g;
  bayer_rggb_to_gray(raw, g, method);
  return g;
}

cv::Mat bgr_to_bayer_rggb(const cv::Mat& bgr) {
  CV_Assert(bgr.type() == CV_8UC3);
  cv::Mat raw(bgr.rows, bgr.cols, CV_8UC1);
  for (int v = 0; v < bgr.rows; ++v) {
    const cv::Vec3b* s = bgr.ptr<cv::Vec3b>(v);
    uchar* d = raw.ptr<uchar>(v);
    for (int u = 0; u < bgr.cols; ++u) {
      // channel index in BGR: R = 2, G = 1, B = 0
      const int ch = (v % 2 == 0) ? (u % 2 == 0 ? 2 : 1) : (u % 2 == 0 ? 1 : 0);
      d[u] = s[u][ch];
    }
  }
  return raw;
}

}  // namespace tileloc
