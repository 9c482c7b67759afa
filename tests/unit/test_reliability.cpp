// Reliability (issue 11): output files under faults (devices, FIFOs, a full disk, an unwritable
// final name) and regression tests of inputs the fuzz targets (tests/fuzz) turned up.
#include <doctest/doctest.h>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/io/records.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

namespace {

// An empty directory of the test's own (tileloc_reliability_<name>_<pid> in the temp directory),
// removed with its contents when the test leaves its scope (a failed REQUIRE included), so that
// test runs leave nothing behind.
struct ScratchDir : fs::path {
  explicit ScratchDir(const std::string& name)
      : fs::path(fs::temp_directory_path() / ("tileloc_reliability_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(*this);
    fs::create_directories(*this);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(*this, ec);
  }
};

long entries(const fs::path& dir) {
  return static_cast<long>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Restores RLIMIT_FSIZE and SIGXFSZ on scope exit.
struct FileSizeLimit {
  rlimit old{};
  void (*old_handler)(int) = SIG_DFL;
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old);
    old_handler = std::signal(SIGXFSZ, SIG_IGN);  // write() fails with EFBIG instead of killing us
    rlimit lim = old;
    lim.rlim_cur = bytes;
    REQUIRE(setrlimit(RLIMIT_FSIZE, &lim) == 0);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, old_handler);
  }
};

}  // namespace

TEST_CASE("reliability: AtomicFile writes a FIFO in place and keeps it a FIFO") {
  const ScratchDir dir("fifo");
  const fs::path fifo = dir / "pipe";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  std::string got, want;
  for (int i = 0; i < 1000; ++i) want += "{\"frame\":" + std::to_string(i) + "}\n";
  std::thread reader([&] { got = slurp(fifo); });
  {
    AtomicFile f(fifo);
    f.stream() << want;  // more than a pipe buffer: the reader must be draining the FIFO itself
    f.commit();
  }
  reader.join();
  CHECK(fs::is_fifo(fifo));
  CHECK(entries(dir) == 1);  // no temporary next to it
  CHECK(got == want);

  // The same through RecordOutput (what -o FILE of every tool uses), record by record.
  std::string got2;
  std::thread reader2([&] { got2 = slurp(fifo); });
  {
    RecordOutput out(fifo.string());
    for (int i = 0; i < 3; ++i) out.write(Json{{"version", 1}, {"frame", i}});
    out.commit();
  }
  reader2.join();
  CHECK(got2 == "{\"version\":1,\"frame\":0}\n{\"version\":1,\"frame\":1}\n{\"version\":1,\"frame\":2}\n");
  CHECK(fs::is_fifo(fifo));
  fs::remove_all(dir);
}

TEST_CASE("reliability: a full disk is reported and the device stays a device") {
  // /dev/full: every write fails with ENOSPC. Only run when the FIFO case above holds (an
  // AtomicFile that renamed over device nodes would replace it), and when /dev/full exists.
  const fs::path dev("/dev/full");
  if (!fs::is_character_file(dev) || ::access(dev.c_str(), W_OK) != 0) return;
  {
    const ScratchDir dir("fullguard");
    const fs::path fifo = dir / "pipe";
    REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
    std::thread reader([&] { (void)slurp(fifo); });
    {
      AtomicFile f(fifo);
      f.stream() << "x\n";
      f.commit();
    }
    reader.join();
    REQUIRE(fs::is_fifo(fifo));
    fs::remove_all(dir);
  }
  {
    AtomicFile f(dev);
    f.stream() << std::string(1 << 16, 'x');
    CHECK_THROWS_AS(f.commit(), IoError);
  }
  CHECK(fs::is_character_file(dev));
  {
    RecordOutput out(dev.string());
    CHECK_THROWS_AS(out.write(Json{{"version", 1}, {"frame", 0}}), IoError);  // flushed per record
  }
  CHECK(fs::is_character_file(dev));
  CHECK_THROWS_AS(write_text_file(dev, "hello\n"), IoError);
  CHECK(fs::is_character_file(dev));
}

TEST_CASE("reliability: a write that runs out of space leaves the old file and no temporary") {
  const ScratchDir dir("efbig");
  const fs::path p = dir / "out.jsonl";
  { std::ofstream(p) << "old\n"; }
  {
    FileSizeLimit limit(4096);  // any file larger than 4 KiB fails like a full disk
    {
      AtomicFile f(p);
      for (int i = 0; i < 2000; ++i) f.stream() << "{\"version\":1,\"frame\":" << i << "}\n";
      CHECK_THROWS_AS(f.commit(), IoError);
    }
    {
      RecordOutput out(p.string());
      bool threw = false;
      try {
        for (int i = 0; i < 2000; ++i) out.write(Json{{"version", 1}, {"frame", i}});
        out.commit();
      } catch (const IoError&) {
        threw = true;
      }
      CHECK(threw);
    }
    CHECK_THROWS_AS(write_text_file(p, std::string(10000, 'x')), IoError);
  }
  CHECK(slurp(p) == "old\n");
  CHECK(entries(dir) == 1);
  fs::remove_all(dir);
}

TEST_CASE("reliability: an unwritable final name is reported and leaves no file behind") {
  const ScratchDir dir("unwritable");
  // The final name is a directory: the rename fails, the temporary goes.
  const fs::path sub = dir / "out.jsonl";
  fs::create_directories(sub);
  {
    AtomicFile f(sub);
    f.stream() << "data\n";
    CHECK_THROWS_AS(f.commit(), IoError);
  }
  CHECK(fs::is_directory(sub));
  CHECK(entries(dir) == 1);
  CHECK(fs::is_empty(sub));
  // A missing directory: nothing is created at all.
  CHECK_THROWS_AS(RecordOutput((dir / "missing" / "out.jsonl").string()), IoError);
  CHECK_THROWS_AS(write_json_file(dir / "missing" / "x.json", Json::object()), IoError);
  CHECK(!fs::exists(dir / "missing"));
  // A file where a directory should be.
  { std::ofstream(dir / "plain") << "x\n"; }
  CHECK_THROWS_AS(AtomicFile(dir / "plain" / "out.jsonl"), IoError);
  CHECK(slurp(dir / "plain") == "x\n");
  CHECK(entries(dir) == 2);
  fs::remove_all(dir);
}

TEST_CASE("reliability: a calibration whose sidecar is shorter than its JSON claims is rejected") {
  // Regression (fuzz_calib_table): the JSON's plan and image sizes were trusted before the
  // sidecar's size was known, so a corrupt calib.json made the loader allocate gigabytes.
  const ScratchDir dir("calib");
  const fs::path json = dir / "calib.json";
  {
    std::ofstream(json) << R"({"format":"tileloc-calib","version":1,"image":{"width":20000,"height":20000},)"
                        << R"("plan":{"x_min":0,"x_max":200,"y_min":0,"y_max":200,"cell":0.01},"table":"calib.bin"})";
    std::ofstream bin(dir / "calib.bin", std::ios::binary);
    const char magic[8] = {'T', 'L', 'C', 'A', 'L', 'I', 'B', '1'};
    const uint32_t dims[4] = {20000, 20000, 20000, 20000};
    bin.write(magic, 8);
    bin.write(reinterpret_cast<const char*>(dims), sizeof dims);
    bin << "short";
  }
  try {
    (void)CalibTable::load(json);
    FAIL("expected an InputError");
  } catch (const InputError& e) {
    const std::string msg = e.what();
    CHECK(msg.find("truncated") != std::string::npos);
    CHECK(msg.find("bytes") != std::string::npos);  // found from the file size, before allocating
  }
  fs::remove_all(dir);
}

TEST_CASE("reliability: a calibration whose format field is not a string is rejected, not a JSON exception") {
  // Regression (fuzz_calib_table): doc.value("format", string) threw nlohmann's type_error for
  // {"format": {}}, which escaped the loader's InputError contract.
  const ScratchDir dir("calib_format");
  for (const std::string format : {"{}", "[1]", "7", "null", "\"other\""}) {
    CAPTURE(format);
    std::ofstream(dir / "calib.json") << R"({"format":)" << format << R"(,"version":1})";
    try {
      (void)CalibTable::load(dir / "calib.json");
      FAIL("expected an InputError");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find("not a tileloc calibration file") != std::string::npos);
    }
  }
  fs::remove_all(dir);
}

TEST_CASE("reliability: an image header past OpenCV's pixel limit is bad input, not an internal error") {
  // Regression (tests/cli/test_reliability_badinput.sh): cv::imread throws cv::Exception for a
  // header of more than 2^30 pixels; it escaped the loaders and tileplan/tilematch exited 6.
  const ScratchDir dir("hugeimg");
  const fs::path p = dir / "huge.pgm";
  { std::ofstream(p, std::ios::binary) << "P5\n100000 100000\n255\n" << std::string(64, '\0'); }
  CHECK_THROWS_AS(load_mono8(p, "mask"), InputError);
  const Json rec = {{"version", 1}, {"frame", 0}, {"image", "huge.pgm"}, {"pixel", "gray8"}};
  try {
    (void)load_frame_gray(rec, Where{"frames.jsonl", 3}, dir);
    FAIL("expected an InputError");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("frames.jsonl:3: image:") != std::string::npos);
  }
  fs::remove_all(dir);
}

// A 64x48 gray ramp, the sound image the structure checks cut and flip.
static cv::Mat ramp_image() {
  cv::Mat img(48, 64, CV_8UC1);
  for (int v = 0; v < img.rows; ++v)
    for (int u = 0; u < img.cols; ++u) img.at<uchar>(v, u) = static_cast<uchar>(u * 3 + v);
  return img;
}

TEST_CASE("reliability: a PNG's chunk structure is checked before libpng decodes it") {
  const cv::Mat img = ramp_image();
  std::vector<uchar> png;
  REQUIRE(cv::imencode(".png", img, png));
  CHECK(png_structure_error(png.data(), png.size()) == "");
  // cut anywhere after the signature: truncated
  for (size_t n : {size_t(8), size_t(20), png.size() / 2, png.size() - 1})
    CHECK(png_structure_error(png.data(), n).find("truncated") == 0);
  // one bit flipped in the image data (past IHDR: 8 + 25 bytes): a CRC error in that chunk
  std::vector<uchar> flipped = png;
  flipped[png.size() / 2] ^= 0x01;
  CHECK(png_structure_error(flipped.data(), flipped.size()).find("CRC error in chunk") == 0);
  // a flipped CRC byte of IHDR itself
  std::vector<uchar> bad_crc = png;
  bad_crc[8 + 8 + 13] ^= 0x80;
  CHECK(png_structure_error(bad_crc.data(), bad_crc.size()) == "CRC error in chunk 0 (IHDR)");
  // a chunk length beyond the file
  std::vector<uchar> long_len = png;
  long_len[8] = 0x7f;
  CHECK(png_structure_error(long_len.data(), long_len.size()) == "truncated in chunk 0 (IHDR)");
  const unsigned char not_png[] = "P5\n1 1\n255\n";
  CHECK(png_structure_error(not_png, sizeof not_png) == "not a PNG signature");

  // read_image_file: the sound file decodes to the same pixels; the damaged ones are one message
  const ScratchDir dir("png_check");
  auto put = [&](const std::string& name, const std::vector<uchar>& bytes) {
    std::ofstream(dir / name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    return dir / name;
  };
  cv::Mat back;
  REQUIRE(read_image_file(put("sound.png", png), back) == "");
  CHECK(cv::norm(back, img, cv::NORM_INF) == 0);
  CHECK(read_image_file(put("flipped.png", flipped), back).rfind("unreadable or corrupt image (PNG CRC error", 0) == 0);
  CHECK(read_image_file(dir / "missing.png", back) == "image not found");
  CHECK(read_image_file(put("empty.png", {}), back) == "unreadable or corrupt image");
}

TEST_CASE("reliability: formats OpenCV cannot decode from memory are refused, leaving no temporary file") {
  const ScratchDir dir("format_check");
  const ScratchDir tmp("format_check_tmp");
  auto put = [&](const std::string& name, const std::vector<uchar>& bytes) {
    std::ofstream(dir / name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    return dir / name;
  };
  const cv::Mat img = ramp_image();
  cv::Mat back;
  for (const std::string ext : {".tiff", ".bmp"}) {  // documented formats still decode
    std::vector<uchar> enc;
    REQUIRE(cv::imencode(ext, img, enc));
    REQUIRE(read_image_file(put("sound" + ext, enc), back) == "");
    CHECK(cv::norm(back, img, cv::NORM_INF) == 0);
  }
  // a damaged PFM header: OpenCV's decoder of it reads from a temporary file and throws
  const char* old = std::getenv("OPENCV_TEMP_PATH");
  const std::string saved = old ? old : "";
  setenv("OPENCV_TEMP_PATH", tmp.c_str(), 1);
  const std::string pfm = "Pf\n9 :\n25:\n";
  const std::string why = read_image_file(put("odd.pfm", std::vector<uchar>(pfm.begin(), pfm.end())), back);
  if (old) setenv("OPENCV_TEMP_PATH", saved.c_str(), 1); else unsetenv("OPENCV_TEMP_PATH");
  CHECK(why == "unreadable or corrupt image (not a PGM, PPM, PNG, TIFF, BMP or JPEG file)");
  CHECK(fs::is_empty(tmp));
}

TEST_CASE("reliability: a PGM's header and raster size and a JPEG's end marker are checked before decoding") {
  const cv::Mat img = ramp_image();
  std::vector<uchar> pgm;
  REQUIRE(cv::imencode(".pgm", img, pgm));
  CHECK(pnm_structure_error(pgm.data(), pgm.size()) == "");
  CHECK(pnm_structure_error(pgm.data(), pgm.size() - 1) == "truncated raster (3071 of 3072 bytes)");
  auto bytes = [](const std::string& s) { return std::vector<uchar>(s.begin(), s.end()); };
  // comments between the fields, a 16-bit raster (two bytes per pixel), trailing bytes allowed
  const auto commented = bytes("P5\n# made by hand\n2 # width\n2\n65535\n" + std::string(8, 'x') + "tail");
  CHECK(pnm_structure_error(commented.data(), commented.size()) == "");
  const auto short16 = bytes("P5 2 2 65535\n" + std::string(7, 'x'));
  CHECK(pnm_structure_error(short16.data(), short16.size()) == "truncated raster (7 of 8 bytes)");
  for (const std::string bad : {"P5\n640 480\n", "P5\n-640 480\n255\n", "P5\n640 480 255", "P5\n0 480\n255\n"}) {
    CAPTURE(bad);
    const auto b = bytes(bad);
    const std::string why = pnm_structure_error(b.data(), b.size());
    CHECK((why.rfind("truncated", 0) == 0 || why.rfind("malformed", 0) == 0));
  }
  const auto huge = bytes("P5\n100000 100000\n255\n" + std::string(64, 'x'));
  CHECK(pnm_structure_error(huge.data(), huge.size()) == "truncated raster (64 of 10000000000 bytes)");
  const auto ppm = bytes("P6\n2 1\n255\n" + std::string(6, 'x'));
  CHECK(pnm_structure_error(ppm.data(), ppm.size()) == "");

  std::vector<uchar> jpg;
  REQUIRE(cv::imencode(".jpg", img, jpg));
  CHECK(jpeg_structure_error(jpg.data(), jpg.size()) == "");
  std::vector<uchar> padded = jpg;
  padded.insert(padded.end(), 16, 0);
  CHECK(jpeg_structure_error(padded.data(), padded.size()) == "");
  CHECK(jpeg_structure_error(jpg.data(), jpg.size() / 2) == "truncated (no end-of-image marker)");

  const ScratchDir dir("pnm_jpeg_check");
  auto put = [&](const std::string& name, const std::vector<uchar>& b, size_t n) {
    std::ofstream(dir / name, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), std::streamsize(n));
    return dir / name;
  };
  cv::Mat back;
  REQUIRE(read_image_file(put("sound.pgm", pgm, pgm.size()), back) == "");
  CHECK(cv::norm(back, img, cv::NORM_INF) == 0);
  CHECK(read_image_file(put("cut.pgm", pgm, pgm.size() / 2), back) ==
        "unreadable or corrupt image (PGM truncated raster (1529 of 3072 bytes))");
  REQUIRE(read_image_file(put("sound.jpg", jpg, jpg.size()), back) == "");
  CHECK(back.size() == img.size());
  CHECK(read_image_file(put("cut.jpg", jpg, jpg.size() / 2), back) ==
        "unreadable or corrupt image (JPEG truncated (no end-of-image marker))");
}

TEST_CASE("reliability: 8-bit PGMs are written and read without OpenCV's codec, byte for byte the same") {
  // write_image and read_image_file take binary 8-bit PGMs (tileplan's plan views, raw frames)
  // straight: the file must be what cv::imencode writes, and reading must give what
  // cv::imdecode gives, also with header comments, a Mat that is not continuous, and a buffer
  // reused across files of different sizes; other maxvals go through OpenCV.
  const ScratchDir dir("pgm_direct");
  const cv::Mat img = ramp_image();
  write_image(dir / "a.pgm", img);
  std::vector<uchar> enc;
  REQUIRE(cv::imencode(".pgm", img, enc));
  std::ifstream in(dir / "a.pgm", std::ios::binary);
  const std::vector<uchar> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(file == enc);
  cv::Mat big(300, 500, CV_8UC1);
  cv::randu(big, 0, 256);
  const cv::Mat roi = big(cv::Rect(7, 11, 123, 45));  // rows not contiguous
  REQUIRE_FALSE(roi.isContinuous());
  write_image(dir / "roi.pgm", roi);
  cv::Mat back = big.clone();  // a buffer of another size, to be reused or replaced
  REQUIRE(read_image_file(dir / "roi.pgm", back) == "");
  CHECK(back.size() == roi.size());
  CHECK(back.type() == CV_8UC1);
  CHECK(cv::norm(back, roi, cv::NORM_INF) == 0);
  REQUIRE(read_image_file(dir / "a.pgm", back) == "");
  CHECK(cv::norm(back, img, cv::NORM_INF) == 0);
  auto put = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return dir / name;
  };
  REQUIRE(read_image_file(put("c.pgm", "P5\n# by hand\n3 # width\n2\n255\n" + std::string("\x01\x02\x03\xfd\xfe\xff")),
                          back) == "");
  const cv::Mat expect = (cv::Mat_<uchar>(2, 3) << 1, 2, 3, 253, 254, 255);
  CHECK(cv::norm(back, expect, cv::NORM_INF) == 0);
  REQUIRE(read_image_file(put("d.pgm", "P5 2 1 65535\n" + std::string("\x01\x00\x00\x02", 4)), back) == "");
  CHECK(back.depth() == CV_16U);  // 16-bit: OpenCV's reader
}
