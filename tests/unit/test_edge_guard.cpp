#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "tileloc/plan/edge_guard.hpp"
#include "tileloc/plan/edges.hpp"

using namespace tileloc;

namespace {
// 200x120 gray 120 with a faint dark line (depth 6) at column 50 and a strong step (+100) at
// column 140: the step's shoulders pass a [10, 25] band after smoothing, like a wall foot.
cv::Mat guard_scene() {
  cv::Mat g(120, 200, CV_8UC1, cv::Scalar(120));
  g.col(50).setTo(114);
  g.colRange(140, 200).setTo(220);
  return g;
}
long edges_in_cols(const EdgeMap& e, int c0, int c1) {
  return cv::countNonZero(e.strength(cv::Rect(c0, 5, c1 - c0, e.strength.rows - 10)));
}
}  // namespace

TEST_CASE("edge_guard: the shoulders of a strong edge go, a faint line stays") {
  const cv::Mat g = guard_scene();
  EdgeOptions o;
  o.smooth = 1.0;
  o.auto_threshold = false;
  o.low = 4;
  o.high = 25;
  o.guard.factor = 0;  // off
  const EdgeMap plain = detect_edges(g, o);
  const long line_plain = edges_in_cols(plain, 44, 57), step_plain = edges_in_cols(plain, 128, 152);
  CHECK(line_plain > 100);   // both flanks of the faint line, every row
  CHECK(step_plain > 100);   // the strong step's shoulders pass the band
  o.guard = EdgeGuardOptions{};  // default: factor 1.5, radius 3
  const EdgeMap guarded = detect_edges(g, o);
  CHECK(edges_in_cols(guarded, 44, 57) == line_plain);  // the faint line is untouched
  CHECK(edges_in_cols(guarded, 128, 152) == 0);         // no shoulder survives
}

TEST_CASE("edge_guard: mask geometry, off switch and combine_masks") {
  cv::Mat g(60, 80, CV_8UC1, cv::Scalar(100));
  g.colRange(40, 80).setTo(200);  // step between columns 39 and 40: Sobel 400 there
  EdgeGuardOptions o;
  o.factor = 2.0;
  o.radius = 3;
  const cv::Mat m = strong_edge_mask(g, 50.0, o);  // strong = above 100
  REQUIRE(m.size() == g.size());
  REQUIRE(m.type() == CV_8UC1);
  // Strong pixels are columns 39 and 40; dilated by 3: columns 36..43.
  CHECK(m.at<uchar>(30, 36) == 255);
  CHECK(m.at<uchar>(30, 43) == 255);
  CHECK(m.at<uchar>(30, 35) == 0);
  CHECK(m.at<uchar>(30, 44) == 0);
  CHECK(cv::countNonZero(m.col(10)) == 0);
  // Threshold above any 8-bit Sobel magnitude, or guard off: no mask at all.
  CHECK(strong_edge_mask(g, 1000.0, o).empty());
  o.factor = 0;
  CHECK(strong_edge_mask(g, 50.0, o).empty());
  // combine_masks: union, and either side may be empty.
  cv::Mat a = cv::Mat::zeros(4, 4, CV_8UC1), b = cv::Mat::zeros(4, 4, CV_8UC1);
  a.at<uchar>(0, 0) = 255;
  b.at<uchar>(3, 3) = 255;
  const cv::Mat u = combine_masks(a, b);
  CHECK(cv::countNonZero(u) == 2);
  CHECK(combine_masks(cv::Mat(), b).data == b.data);
  CHECK(combine_masks(a, cv::Mat()).data == a.data);
}
