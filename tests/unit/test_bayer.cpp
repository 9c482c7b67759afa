#include <doctest/doctest.h>

#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/frame_image.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

namespace {
// A scene of known colour: BGR (50, 100, 200), i.e. R = 200, G = 100, B = 50.
cv::Mat uniform_scene(int w = 16, int h = 12) { return cv::Mat(h, w, CV_8UC3, cv::Scalar(50, 100, 200)); }
}  // namespace

TEST_CASE("bayer: RGGB mosaic has R at (0,0) and B at (1,1)") {
  const cv::Mat raw = bgr_to_bayer_rggb(uniform_scene());
  CHECK(raw.at<uchar>(0, 0) == 200);  // R
  CHECK(raw.at<uchar>(0, 1) == 100);  // G
  CHECK(raw.at<uchar>(1, 0) == 100);  // G
  CHECK(raw.at<uchar>(1, 1) == 50);   // B
  CHECK(raw.at<uchar>(2, 2) == 200);
}

TEST_CASE("bayer: OpenCV's BayerBG code is the RGGB sensor pattern (known image)") {
  const cv::Mat raw = bgr_to_bayer_rggb(uniform_scene());
  cv::Mat bgr;
  cv::cvtColor(raw, bgr, cv::COLOR_BayerBG2BGR);
  const cv::Vec3b px = bgr.at<cv::Vec3b>(5, 6);
  CHECK(px[0] == 50);   // B
  CHECK(px[1] == 100);  // G
  CHECK(px[2] == 200);  // R
  // The same-named "RG" code swaps red and blue on this sensor: the trap the test guards.
  cv::Mat wrong;
  cv::cvtColor(raw, wrong, cv::COLOR_BayerRG2BGR);
  CHECK(wrong.at<cv::Vec3b>(5, 6)[2] == 50);
}

TEST_CASE("bayer: demosaic gray is the luma of the known colour, direct gray is (R+2G+B)/4") {
  const cv::Mat raw = bgr_to_bayer_rggb(uniform_scene());
  const double luma = 0.299 * 200 + 0.587 * 100 + 0.114 * 50;  // 124.2
  const cv::Mat dem = bayer_rggb_to_gray(raw, BayerMethod::demosaic);
  REQUIRE(dem.size() == raw.size());
  CHECK(std::abs(dem.at<uchar>(6, 8) - luma) <= 1.0);
  CHECK(std::abs(dem.at<uchar>(5, 7) - luma) <= 1.0);
  // With red and blue swapped it would be 0.299*50 + 58.7 + 0.114*200 = 96.5.
  const cv::Mat dir = bayer_rggb_to_gray(raw, BayerMethod::direct);
  REQUIRE(dir.size() == raw.size());
  REQUIRE(dir.type() == CV_8UC1);
  // (200 + 2*100 + 50) / 4 = 112.5 at every pixel, borders and corners included
  double mn, mx;
  cv::minMaxLoc(dir, &mn, &mx);
  CHECK(mn >= 112);
  CHECK(mx <= 113);
}

TEST_CASE("bayer: direct gray keeps full resolution and is centred on the pixel") {
  // A neutral vertical step (R = G = B): gray must follow it without a half-pixel shift.
  cv::Mat scene(8, 20, CV_8UC3, cv::Scalar(40, 40, 40));
  scene.colRange(10, 20).setTo(cv::Scalar(200, 200, 200));
  const cv::Mat g = bayer_rggb_to_gray(bgr_to_bayer_rggb(scene), BayerMethod::direct);
  for (int v = 0; v < 8; ++v) {
    CHECK(g.at<uchar>(v, 8) == 40);
    CHECK(g.at<uchar>(v, 9) == 80);    // 40 + (200-40)/4
    CHECK(g.at<uchar>(v, 10) == 160);  // 200 - (200-40)/4
    CHECK(g.at<uchar>(v, 11) == 200);
  }
}

TEST_CASE("bayer: the fast direct path equals the plain integer reference on every pixel") {
  cv::RNG rng(7);
  // odd and even sizes, the 2x2 minimum, a thin strip, and a camera-sized frame
  for (const cv::Size sz : {cv::Size(2, 2), cv::Size(3, 2), cv::Size(2, 5), cv::Size(5, 3), cv::Size(17, 9),
                            cv::Size(64, 1), cv::Size(1, 7), cv::Size(641, 481), cv::Size(640, 480)}) {
    cv::Mat raw(sz, CV_8UC1);
    rng.fill(raw, cv::RNG::UNIFORM, 0, 256);
    cv::Mat fast, ref;
    bayer_rggb_to_gray(raw, fast, BayerMethod::direct);
    bayer_direct_reference(raw, ref);
    REQUIRE(fast.size() == sz);
    CHECK_MESSAGE(cv::countNonZero(fast != ref) == 0, "size " << sz.width << "x" << sz.height);
  }
  // extremes (all 255: the rounding must not overflow) and a region of a larger image: the
  // pixels around the region must not leak into its borders
  cv::Mat white(6, 8, CV_8UC1, cv::Scalar(255));
  CHECK(cv::countNonZero(bayer_rggb_to_gray(white, BayerMethod::direct) != 255) == 0);
  cv::Mat big(40, 50, CV_8UC1);
  rng.fill(big, cv::RNG::UNIFORM, 0, 256);
  const cv::Mat roi = big(cv::Rect(7, 5, 30, 20));
  cv::Mat fast, ref;
  bayer_rggb_to_gray(roi, fast, BayerMethod::direct);
  bayer_direct_reference(roi.clone(), ref);
  CHECK(cv::countNonZero(fast != ref) == 0);
}

TEST_CASE("bayer: bad inputs are input errors") {
  CHECK_THROWS_AS(bayer_rggb_to_gray(uniform_scene()), InputError);
  CHECK_THROWS_AS(bayer_rggb_to_gray(cv::Mat()), InputError);
  CHECK(parse_bayer_method("demosaic") == BayerMethod::demosaic);
  CHECK_THROWS_AS(parse_bayer_method("rggb"), UsageError);
}

TEST_CASE("bayer: frame records load as gray; a Bayer flag on a colour image is named") {
  const fs::path dir = fs::temp_directory_path() / "tileloc_test_frame_image";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const cv::Mat raw = bgr_to_bayer_rggb(uniform_scene());
  cv::imwrite((dir / "raw.pgm").string(), raw);
  cv::imwrite((dir / "colour.png").string(), uniform_scene());
  const Where w{"frames.jsonl", 7};

  FrameImage f = load_frame_gray(Json{{"image", "raw.pgm"}, {"pixel", "bayer_rggb8"}}, w, dir);
  CHECK(f.pixel == PixelFormat::bayer_rggb8);
  CHECK(f.gray.at<uchar>(3, 3) == 113);
  f = load_frame_gray(Json{{"image", "raw.pgm"}, {"pixel", "gray8"}}, w, dir);
  CHECK(f.gray.at<uchar>(0, 0) == 200);  // used as is
  f = load_frame_gray(Json{{"image", "raw.pgm"}}, w, dir);  // no "pixel": gray8
  CHECK(f.gray.at<uchar>(1, 1) == 50);

  CHECK_THROWS_WITH_AS(load_frame_gray(Json{{"image", "colour.png"}, {"pixel", "bayer_rggb8"}}, w, dir),
                       doctest::Contains("frames.jsonl:7: pixel: \"bayer_rggb8\" but"), InputError);
  CHECK_THROWS_WITH_AS(load_frame_gray(Json{{"image", "colour.png"}, {"pixel", "gray8"}}, w, dir),
                       doctest::Contains("3 channels"), InputError);
  CHECK_THROWS_WITH_AS(load_frame_gray(Json{{"image", "nope.pgm"}}, w, dir),
                       doctest::Contains("frames.jsonl:7: image: "), InputError);
  CHECK_THROWS_WITH_AS(load_frame_gray(Json{{"image", "raw.pgm"}, {"pixel", "rgb8"}}, w, dir),
                       doctest::Contains("frames.jsonl:7: pixel: unknown pixel format"), InputError);
  std::ofstream(dir / "junk.pgm") << "P5 not really";
  CHECK_THROWS_WITH_AS(load_frame_gray(Json{{"image", "junk.pgm"}}, w, dir), doctest::Contains("unreadable"),
                       InputError);
  CHECK_THROWS_WITH_AS(load_frame_gray(Json{{"frame", 1}}, w, dir), doctest::Contains("image: missing"), InputError);
  fs::remove_all(dir);
}
