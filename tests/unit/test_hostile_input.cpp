// Issue 39 (hostile input, round two): the library's side of the fixes.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/signals.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/io/records.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

namespace {
fs::path scratch_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("tileloc_hostile_" + std::to_string(::getpid()) + "_" + name);
  fs::create_directories(d);
  return d;
}
std::string nested(int depth) { return std::string(depth, '[') + std::string(depth, ']'); }
}  // namespace

TEST_CASE("hostile: JSON nesting is bounded before parsing") {
  CHECK(json_nesting_error(nested(kMaxJsonDepth)).empty());
  CHECK(json_nesting_error(nested(kMaxJsonDepth + 1)).find("nested deeper than 64") != std::string::npos);
  // brackets inside strings, also after an escaped quote, do not count
  CHECK(json_nesting_error("{\"a\":\"\\\"" + std::string(1000, '[') + "\"}").empty());
  // a record with 100,000 levels in a pass-through field is an InputError at its line, not a crash
  std::istringstream in("\n{\"frame\":0,\"t\":0,\"x\":" + nested(100000) + "}\n{\"frame\":1,\"t\":1}\n");
  RecordReader r(in, "deep.jsonl", ".");
  Json rec;
  try {
    r.next(rec);
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(e.line() == 2);
    CHECK(std::string(e.what()).find("deep.jsonl:2: malformed JSON: nested deeper") == 0);
  }
  REQUIRE(r.next(rec));  // the reader goes on (--skip-invalid)
  CHECK(rec["frame"] == 1);
}

TEST_CASE("hostile: strings with NUL, frame identity and frame order") {
  const Where w{"f.jsonl", 3};
  const Json nul = Json::parse("{\"image\":\"a.pgm\\u0000.png\"}");
  CHECK_THROWS_WITH_AS(require_string(nul, "image", w), "f.jsonl:3: image: contains a NUL character (\\u0000)",
                       InputError);
  CHECK(require_frame_id(Json::parse("{\"frame\":4,\"t\":0.5}"), w).frame == 4);
  for (const char* bad : {"{\"t\":0.5}", "{\"frame\":4}", "{\"frame\":4,\"t\":\"0.0\"}", "{\"frame\":4,\"t\":true}",
                          "{\"frame\":-1,\"t\":0}", "{\"frame\":\"4\",\"t\":0}"})
    CHECK_THROWS_AS(require_frame_id(Json::parse(bad), w), InputError);
  FrameNumbers seq;
  seq.check(0, {"f.jsonl", 1});
  seq.check(2, {"f.jsonl", 2});
  seq.check(1, {"f.jsonl", 3});  // any order
  CHECK_THROWS_WITH_AS(seq.check(2, w),
                       "f.jsonl:3: frame: frame 2 appears twice (first at line 2); files are named by frame number",
                       InputError);
}

TEST_CASE("hostile: messages are printable") {
  CHECK(printable("plain ascii, ünïcödé") == "plain ascii, ünïcödé");
  CHECK(printable("a\xff\xfe" "b") == "a\\xff\\xfeb");
  CHECK(printable("\x1b[31mred\x07") == "\\x1b[31mred\\x07");
  CHECK(printable("cut \xc3") == "cut \\xc3");  // a sequence cut short
}

TEST_CASE("hostile: odometry beyond the physical bounds is bad input") {
  const fs::path d = scratch_dir("odom");
  auto read = [&](const std::string& text) {
    std::ofstream(d / "o.jsonl") << text;
    return read_odometry_file((d / "o.jsonl").string(), false);
  };
  CHECK(read("{\"t\":0,\"x\":0,\"y\":0,\"theta\":0}\n{\"t\":1,\"x\":1,\"y\":0,\"theta\":1}\n").size() == 2);
  CHECK_THROWS_WITH_AS(read("{\"t\":0,\"x\":1e300,\"y\":0,\"theta\":0}\n"),
                       doctest::Contains("o.jsonl:1: x: 1e+300 m is beyond the odometry bound"), InputError);
  CHECK_THROWS_WITH_AS(read("{\"t\":0,\"x\":0,\"y\":0,\"theta\":0}\n{\"t\":0.1,\"x\":0,\"y\":10,\"theta\":0}\n"),
                       doctest::Contains("o.jsonl:2: x: odometry moves at 100 m/s"), InputError);
  CHECK_THROWS_WITH_AS(read("{\"t\":0,\"x\":0,\"y\":0,\"theta\":0}\n{\"t\":0.01,\"x\":0,\"y\":0,\"theta\":3}\n"),
                       doctest::Contains("o.jsonl:2: theta: odometry turns at 300 rad/s"), InputError);
  fs::remove_all(d);
}

TEST_CASE("hostile: a variance model that overflows does not trust the axis") {
  AxisCredibilityParams p;
  p.variance = 1e-6;
  p.variance_scale = 4.0;
  CHECK(trusted_variance(p, 1e-3, 2.0) == doctest::Approx(4e-6));
  CHECK(trusted_variance(p, 0.0, 2.0) == p.variance);  // no sigma: the constant
  CHECK(std::isnan(trusted_variance(p, 1e215, 2.0)));  // sigma^2 overflows: no information
}

TEST_CASE("hostile: image files: kinds, plain PNM and a PNG header's size before decoding") {
  const fs::path d = scratch_dir("img");
  cv::Mat img;
  CHECK(read_image_file(d / "missing.pgm", img) == "image not found");
  CHECK(read_image_file(d, img) == "not an image file (a directory)");
  if (::access("/dev/zero", R_OK) == 0)
    CHECK(read_image_file("/dev/zero", img).find("not a regular file") != std::string::npos);
  std::ofstream(d / "plain.pgm") << "P2\n2 2\n255\n0 1 2 3\n";
  CHECK(read_image_file(d / "plain.pgm", img).find("plain PNM P2 is not supported") != std::string::npos);
  // a sound 2x2 gray PNG, then its IHDR rewritten to claim 20000x20000 (CRC fixed)
  std::vector<uchar> png;
  cv::imencode(".png", cv::Mat(2, 2, CV_8UC1, cv::Scalar(7)), png);
  std::vector<uchar> big = png;
  for (int k = 0; k < 2; ++k) {
    const uint32_t v = 20000;
    for (int b = 0; b < 4; ++b) big[16 + 4 * k + b] = static_cast<uchar>(v >> (24 - 8 * b));
  }
  uint32_t c = 0xffffffffu;
  for (size_t i = 12; i < 29; ++i) {
    c ^= big[i];
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
  }
  c ^= 0xffffffffu;
  for (int b = 0; b < 4; ++b) big[29 + b] = static_cast<uchar>(c >> (24 - 8 * b));
  std::ofstream(d / "ok.png", std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
  std::ofstream(d / "big.png", std::ios::binary).write(reinterpret_cast<const char*>(big.data()), big.size());
  CHECK(read_image_file(d / "ok.png", img).empty());
  CHECK(img.cols == 2);
  CHECK(read_image_file(d / "big.png", img).find("PNG header claims 20000x20000 pixels") != std::string::npos);
  fs::remove_all(d);
}

TEST_CASE("hostile: registered temporary files are removed by the signal cleanup") {
  const fs::path d = scratch_dir("tmp");
  const fs::path f = d / ".out.jsonl.tmp1";
  std::ofstream(f) << "partial";
  const int slot = register_temp_file(f.c_str());
  REQUIRE(slot >= 0);
  remove_temp_files();
  CHECK(!fs::exists(f));
  unregister_temp_file(slot);
  std::ofstream(f) << "again";
  remove_temp_files();  // unregistered: kept
  CHECK(fs::exists(f));
  {
    AtomicFile a(d / "out.jsonl");
    a.stream() << "x";
    remove_temp_files();  // what a fatal signal does before the AtomicFile is committed
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(d)) n += e.path().filename().string().rfind(".out.jsonl.tmp", 0) == 0;
    CHECK(n == 1);  // only the unregistered one made by hand above
  }
  fs::remove_all(d);
}
