#include <doctest/doctest.h>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/capture/capture.hpp"
#include "tileloc/capture/dc1394.hpp"
#include "tileloc/capture/replay.hpp"
#include "tileloc/capture/v4l2.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/core/signals.hpp"

#include <dc1394/dc1394.h>

using namespace tileloc;
namespace fs = std::filesystem;

namespace {
struct TempDir {
  fs::path p;
  TempDir() {
    p = fs::temp_directory_path() / ("tileloc_capture_" + std::to_string(::getpid()) + "_" +
                                     std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    fs::create_directories(p);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
};

std::vector<Json> parse_lines(const std::string& s) {
  std::istringstream in(s);
  RecordReader r(in, "out", ".");
  return r.read_all();
}

CaptureOptions opts_into(const fs::path& dir) {
  CaptureOptions o;
  o.out_dir = dir.string();
  o.progress = false;
  return o;
}
}  // namespace

TEST_CASE("capture: fake source delivers its pattern with timestamps and ends") {
  FakeSourceOptions fo;
  fo.width = 8;
  fo.height = 4;
  fo.frames = 3;
  fo.fps = 20;
  fo.t0 = 100;
  FakeSource src(fo);
  src.open();
  Frame f;
  for (int i = 0; i < 3; ++i) {
    REQUIRE(src.next(f));
    CHECK(f.image.rows == 4);
    CHECK(f.image.cols == 8);
    CHECK(f.image.type() == CV_8UC1);
    CHECK(f.image.at<unsigned char>(2, 5) == FakeSource::pattern(i, 2, 5));
    CHECK(f.t == doctest::Approx(100 + 0.05 * i));
    CHECK_FALSE(f.t_host.has_value());
  }
  CHECK_FALSE(src.next(f));
  src.close();
  CHECK_FALSE(src.is_open());
}

TEST_CASE("capture: run_capture writes one record per frame after its image") {
  TempDir tmp;
  FakeSourceOptions fo;
  fo.width = 16;
  fo.height = 12;
  fo.frames = 5;
  fo.fps = 10;
  FakeSource src(fo);
  std::ostringstream out;
  RecordWriter w(out);
  auto o = opts_into(tmp.p / "frames");
  const auto st = run_capture(src, o, w, tmp.p);
  CHECK(st.frames == 5);
  CHECK_FALSE(st.stopped);
  CHECK_FALSE(src.is_open());  // closed by the loop
  const auto recs = parse_lines(out.str());
  REQUIRE(recs.size() == 5);
  // Field order of the schema: version first.
  CHECK(out.str().rfind("{\"version\":1,\"frame\":0,\"t\":0.0,\"image\":\"frames/000000.pgm\",\"pixel\":\"gray8\"}\n", 0) == 0);
  for (int i = 0; i < 5; ++i) {
    CHECK(recs[i]["frame"].get<int>() == i);
    CHECK(recs[i]["t"].get<double>() == doctest::Approx(0.1 * i));
    const cv::Mat img = load_mono8(tmp.p / recs[i]["image"].get<std::string>());
    REQUIRE(img.rows == 12);
    CHECK(img.at<unsigned char>(7, 3) == FakeSource::pattern(i, 7, 3));
  }
}

TEST_CASE("capture: --frames and --duration limits") {
  TempDir tmp;
  FakeSourceOptions fo;
  fo.frames = -1;  // endless
  fo.fps = 10;
  {
    FakeSource src(fo);
    std::ostringstream out;
    RecordWriter w(out);
    auto o = opts_into(tmp.p / "a");
    o.frames = 7;
    CHECK(run_capture(src, o, w, tmp.p).frames == 7);
  }
  {
    FakeSource src(fo);
    std::ostringstream out;
    RecordWriter w(out);
    auto o = opts_into(tmp.p / "b");
    o.duration = 0.55;  // frames at t = 0, 0.1, ..., 0.5
    CHECK(run_capture(src, o, w, tmp.p).frames == 6);
  }
}

TEST_CASE("capture: corrupt frames are dropped and counted") {
  TempDir tmp;
  FakeSourceOptions fo;
  fo.frames = 9;
  fo.corrupt_every = 3;
  FakeSource src(fo);
  std::ostringstream out;
  RecordWriter w(out);
  const auto st = run_capture(src, opts_into(tmp.p / "f"), w, tmp.p);
  CHECK(st.frames == 6);
  CHECK(st.dropped == 3);
  const auto recs = parse_lines(out.str());
  REQUIRE(recs.size() == 6);
  CHECK(recs[5]["frame"].get<int>() == 5);  // record numbers stay consecutive
}

TEST_CASE("capture: a camera lost mid-run throws, keeping the complete records in the file") {
  TempDir tmp;
  FakeSourceOptions fo;
  fo.frames = 10;
  fo.fail_at = 4;
  FakeSource src(fo);
  auto o = opts_into(tmp.p / "f");
  o.output = (tmp.p / "frames.jsonl").string();
  CHECK_THROWS_AS(run_capture(src, o), UnavailableError);
  CHECK_FALSE(src.is_open());
  auto r = RecordReader::open(o.output);
  const auto recs = r->read_all();
  REQUIRE(recs.size() == 4);
  CHECK(recs[3]["image"].get<std::string>() == "f/000003.pgm");
  CHECK(fs::exists(tmp.p / "f/000003.pgm"));
}

TEST_CASE("capture: a failure before the first frame leaves no output file") {
  TempDir tmp;
  FakeSourceOptions fo;
  fo.fail_at = 0;
  FakeSource src(fo);
  auto o = opts_into(tmp.p / "f");
  o.output = (tmp.p / "frames.jsonl").string();
  CHECK_THROWS_AS(run_capture(src, o), UnavailableError);
  CHECK_FALSE(fs::exists(o.output));
}

TEST_CASE("capture: raw Bayer frames go to gray through bayer_rggb_to_gray, or stay raw with --raw") {
  TempDir tmp;
  FakeSourceOptions fo;
  fo.width = 20;
  fo.height = 10;
  fo.frames = 2;
  fo.pixel = PixelFormat::bayer_rggb8;
  for (bool raw : {false, true}) {
    FakeSource src(fo);
    std::ostringstream out;
    RecordWriter w(out);
    auto o = opts_into(tmp.p / (raw ? "raw" : "gray"));
    o.raw = raw;
    REQUIRE(run_capture(src, o, w, tmp.p).frames == 2);
    const auto recs = parse_lines(out.str());
    CHECK(recs[1]["pixel"].get<std::string>() == (raw ? "bayer_rggb8" : "gray8"));
    FakeSource ref(fo);
    ref.open();
    Frame f;
    ref.next(f);
    ref.next(f);
    const cv::Mat want = raw ? f.image : bayer_rggb_to_gray(f.image, BayerMethod::direct);
    const cv::Mat got = load_mono8(tmp.p / recs[1]["image"].get<std::string>());
    CHECK(cv::norm(got, want, cv::NORM_INF) == 0);
  }
}

TEST_CASE("capture: a stop request ends a live run with complete output") {
  TempDir tmp;
  reset_stop();
  FakeSourceOptions fo;
  fo.frames = -1;
  fo.fps = 100;
  fo.paced = true;
  FakeSource src(fo);
  std::ostringstream out;
  RecordWriter w(out);
  std::thread stopper([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    request_stop();
  });
  const auto st = run_capture(src, opts_into(tmp.p / "f"), w, tmp.p);
  stopper.join();
  reset_stop();
  CHECK(st.stopped);
  CHECK(st.frames >= 1);
  const auto recs = parse_lines(out.str());
  CHECK(long(recs.size()) == st.frames);
  for (const auto& r : recs) {
    CHECK(r.contains("t_host"));
    CHECK(fs::exists(tmp.p / r["image"].get<std::string>()));
  }
}

TEST_CASE("capture: frame records replay reproduces them byte for byte") {
  TempDir tmp;
  fs::create_directories(tmp.p / "run/frames");
  // Written the way the tools write records (RecordWriter), as tilesim does.
  std::ostringstream ts;
  RecordWriter tw(ts);
  for (int i = 0; i < 3; ++i) {
    cv::Mat img(6, 8, CV_8UC1, cv::Scalar(10 * i));
    write_image(tmp.p / "run/frames" / frame_file_name(i), img);
    tw.write(Json{{"version", 1}, {"frame", i}, {"t", 0.05 * i}, {"image", "frames/" + frame_file_name(i)},
                  {"pixel", "bayer_rggb8"}, {"prior", {{"x", 1.5}, {"y", -0.25}, {"theta", 0.1}}},
                  {"sim", {{"noise", 2}, {"clutter", "walls"}}}});
  }
  const std::string text = ts.str();
  {
    std::ofstream f(tmp.p / "run/frames.jsonl");
    f << text;
  }
  ReplayOptions ro;
  ro.path = (tmp.p / "run/frames.jsonl").string();
  REQUIRE(replay_kind_of(ro.path) == ReplayKind::records);
  {
    auto src = make_replay_source(ro, SensorKind::automatic);
    std::ostringstream out;
    RecordWriter w(out);
    CaptureOptions o;
    o.progress = false;
    CHECK(run_capture(*src, o, w, tmp.p / "run").frames == 3);
    CHECK(out.str() == text);
  }
  {  // copied into another directory: only "image" changes, the bytes of the images are kept
    auto src = make_replay_source(ro, SensorKind::automatic);
    std::ostringstream out;
    RecordWriter w(out);
    auto o = opts_into(tmp.p / "copy/img");
    run_capture(*src, o, w, tmp.p / "copy");
    const auto recs = parse_lines(out.str());
    REQUIRE(recs.size() == 3);
    CHECK(recs[2]["image"].get<std::string>() == "img/000002.pgm");
    CHECK(recs[2]["pixel"].get<std::string>() == "bayer_rggb8");
    CHECK(recs[2]["sim"]["noise"].get<int>() == 2);
    CHECK(fs::file_size(tmp.p / "copy/img/000002.pgm") == fs::file_size(tmp.p / "run/frames/000002.pgm"));
  }
  {  // loop: frame and t keep increasing
    ro.loop = true;
    auto src = make_replay_source(ro, SensorKind::automatic);
    std::ostringstream out;
    RecordWriter w(out);
    CaptureOptions o;
    o.progress = false;
    o.frames = 7;
    run_capture(*src, o, w, tmp.p / "run");
    const auto recs = parse_lines(out.str());
    REQUIRE(recs.size() == 7);
    for (int i = 0; i < 7; ++i) {
      CHECK(recs[i]["frame"].get<int>() == i);
      CHECK(recs[i]["t"].get<double>() == doctest::Approx(0.05 * i));
      CHECK(recs[i]["image"].get<std::string>() == "frames/" + frame_file_name(i % 3));
    }
  }
}

TEST_CASE("capture: a bad frame record is an InputError naming the line, or skipped with skip_invalid") {
  TempDir tmp;
  write_image(tmp.p / "a.pgm", cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)));
  {
    std::ofstream f(tmp.p / "frames.jsonl");
    f << "{\"frame\":0,\"t\":0,\"image\":\"a.pgm\"}\n{\"frame\":1,\"image\":\"a.pgm\"}\n{\"frame\":2,\"t\":0.2,\"image\":\"a.pgm\"}\n";
  }
  ReplayOptions ro;
  ro.path = (tmp.p / "frames.jsonl").string();
  CaptureOptions o;
  o.progress = false;
  {
    auto src = make_replay_source(ro, SensorKind::automatic);
    std::ostringstream out;
    RecordWriter w(out);
    try {
      run_capture(*src, o, w, tmp.p);
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(e.line() == 2);
      CHECK(e.field() == "t");
    }
  }
  ro.skip_invalid = true;
  auto src = make_replay_source(ro, SensorKind::automatic);
  std::ostringstream out;
  RecordWriter w(out);
  CHECK(run_capture(*src, o, w, tmp.p).frames == 2);
}

TEST_CASE("capture: image directory and glob replay in name order with t = i / fps") {
  TempDir tmp;
  fs::create_directories(tmp.p / "imgs");
  for (int i : {2, 0, 1}) write_image(tmp.p / "imgs" / ("im" + std::to_string(i) + ".pgm"), cv::Mat(4, 6, CV_8UC1, cv::Scalar(i)));
  { std::ofstream(tmp.p / "imgs/notes.txt") << "x"; }
  const auto files = expand_image_list((tmp.p / "imgs").string());
  REQUIRE(files.size() == 3);
  CHECK(files[0].filename() == "im0.pgm");
  CHECK(expand_image_list((tmp.p / "imgs/im[12].pgm").string()).size() == 2);
  CHECK_THROWS_AS(expand_image_list((tmp.p / "imgs/*.png").string()), InputError);
  ReplayOptions ro;
  ro.path = (tmp.p / "imgs").string();
  ro.fps = 4;
  auto src = make_replay_source(ro, SensorKind::automatic);
  CHECK(src->frames_are_files());
  std::ostringstream out;
  RecordWriter w(out);
  CaptureOptions o;
  o.progress = false;
  run_capture(*src, o, w, tmp.p);
  const auto recs = parse_lines(out.str());
  REQUIRE(recs.size() == 3);
  CHECK(recs[2]["image"].get<std::string>() == "imgs/im2.pgm");  // referenced, not copied
  CHECK(recs[2]["t"].get<double>() == doctest::Approx(0.5));
}

TEST_CASE("capture: video file replay") {
  TempDir tmp;
  const fs::path video = tmp.p / "v.avi";
  {
    cv::VideoWriter vw(video.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                       cv::Size(32, 24), true);
    REQUIRE(vw.isOpened());
    for (int i = 0; i < 4; ++i) vw.write(cv::Mat(24, 32, CV_8UC3, cv::Scalar::all(40 * i + 20)));
  }
  ReplayOptions ro;
  ro.path = video.string();
  REQUIRE(replay_kind_of(ro.path) == ReplayKind::video);
  auto src = make_replay_source(ro, SensorKind::automatic);
  std::ostringstream out;
  RecordWriter w(out);
  run_capture(*src, opts_into(tmp.p / "f"), w, tmp.p);
  const auto recs = parse_lines(out.str());
  REQUIRE(recs.size() == 4);
  for (size_t i = 0; i < recs.size(); ++i)
    CHECK(recs[i]["t"].get<double>() == doctest::Approx(0.1 * double(i)).epsilon(0.01));
  const cv::Mat img = load_mono8(tmp.p / recs[3]["image"].get<std::string>());
  CHECK(std::abs(int(img.at<unsigned char>(12, 16)) - 140) <= 3);
  // Looping continues the clock after the last frame.
  ro.loop = true;
  auto looped = make_replay_source(ro, SensorKind::automatic);
  std::ostringstream out2;
  RecordWriter w2(out2);
  auto o2 = opts_into(tmp.p / "g");
  o2.frames = 6;
  run_capture(*looped, o2, w2, tmp.p);
  const auto r2 = parse_lines(out2.str());
  REQUIRE(r2.size() == 6);
  CHECK(r2[5]["frame"].get<int>() == 5);
  CHECK(r2[5]["t"].get<double>() == doctest::Approx(0.5).epsilon(0.01));
}

TEST_CASE("capture: dc1394 option parsing") {
  const auto m = parse_dc1394_mode("640x480_mono8");
  CHECK(m.video_mode == DC1394_VIDEO_MODE_640x480_MONO8);
  CHECK_FALSE(m.format7);
  const auto f7 = parse_dc1394_mode("format7_0");
  CHECK(f7.format7);
  CHECK(f7.coding == DC1394_COLOR_CODING_RAW8);
  CHECK(parse_dc1394_mode("format7_2_mono8").video_mode == DC1394_VIDEO_MODE_FORMAT7_2);
  CHECK_THROWS_AS(parse_dc1394_mode("format7_8"), UsageError);
  CHECK_THROWS_AS(parse_dc1394_mode("640x480_rgb8"), UsageError);
  CHECK(dc1394_framerate_for(30) == DC1394_FRAMERATE_30);
  CHECK(dc1394_framerate_for(59.94) == DC1394_FRAMERATE_60);
  CHECK(dc1394_framerate_for(1.875) == DC1394_FRAMERATE_1_875);
  CHECK_THROWS_AS(dc1394_framerate_for(25), UsageError);
  CHECK_THROWS_AS(dc1394_framerate_for(0), UsageError);
  CHECK(dc1394_framerate_value(DC1394_FRAMERATE_7_5) == 7.5);
  CHECK(dc1394_iso_speed_for(400) == DC1394_ISO_SPEED_400);
  CHECK_THROWS_AS(dc1394_iso_speed_for(300), UsageError);
  CHECK(parse_feature_setting("shutter", "auto").kind == FeatureSetting::automatic);
  CHECK(parse_feature_setting("gain", "keep").kind == FeatureSetting::keep);
  const auto raw = parse_feature_setting("gain", "300");
  CHECK(raw.kind == FeatureSetting::raw);
  CHECK(raw.raw_value == 300);
  const auto sh = parse_feature_setting("shutter", "10ms");
  CHECK(sh.kind == FeatureSetting::absolute);
  CHECK(sh.abs_value == doctest::Approx(0.01));
  CHECK(parse_feature_setting("gain", "6.5dB").abs_value == doctest::Approx(6.5));
  CHECK(parse_feature_setting("exposure", "-1EV").abs_value == doctest::Approx(-1));
  CHECK_THROWS_AS(parse_feature_setting("gain", "6ms"), UsageError);
  CHECK_THROWS_AS(parse_feature_setting("gain", "99999"), UsageError);
  CHECK_THROWS_AS(parse_feature_setting("shutter", "fast"), UsageError);
  // Options are checked before any camera is touched.
  Dc1394Options o;
  o.dma_buffers = 1;
  CHECK_THROWS_AS(Dc1394Source(o, SensorKind::automatic), UsageError);
}

TEST_CASE("capture: dc1394 without a camera is UnavailableError with a diagnosis") {
  std::vector<Dc1394CameraInfo> cams;
  try {
    cams = list_dc1394_cameras();
  } catch (const UnavailableError& e) {
    CHECK(std::string(e.what()).find("FireWire") != std::string::npos);
  }
  if (!cams.empty()) return;  // a machine with a camera: nothing to check here
  Dc1394Source src(Dc1394Options{}, SensorKind::automatic);
  try {
    src.open();
    FAIL("open() succeeded without a camera");
  } catch (const UnavailableError& e) {
    const std::string msg = e.what();
    CHECK((msg.find("no IEEE-1394 camera") != std::string::npos || msg.find("libdc1394 cannot start") != std::string::npos));
    CHECK(msg.find(firewire_diagnosis()) != std::string::npos);
  }
  src.close();  // idempotent after a failed open
}

TEST_CASE("capture: a missing V4L2 device is UnavailableError") {
  V4l2Options o;
  o.device = "/dev/video_tileloc_none";
  V4l2Source src(o, SensorKind::automatic);
  CHECK_THROWS_AS(src.open(), UnavailableError);
  o.width = 0;
  CHECK_THROWS_AS(V4l2Source(o, SensorKind::automatic), UsageError);
}

TEST_CASE("capture: V4L2 driver timestamps move onto the realtime clock") {
  const double rt = 1.7e9, mono = 5000;
  CHECK(v4l2_timestamp_to_realtime(4999.98, rt, mono) == doctest::Approx(rt - 0.02));
  CHECK(v4l2_timestamp_to_realtime(rt - 0.03, rt, mono) == doctest::Approx(rt - 0.03));
}

TEST_CASE("capture: source factory and names") {
  CHECK(parse_source_kind("test") == SourceKind::test);
  CHECK_THROWS_AS(parse_source_kind("firewire"), UsageError);
  CHECK(parse_sensor_kind("bayer-rggb") == SensorKind::bayer_rggb);
  CHECK_THROWS_AS(parse_sensor_kind("rggb"), UsageError);
  CHECK(std::string(pixel_format_name(PixelFormat::bayer_rggb8)) == "bayer_rggb8");
  CHECK(parse_pixel_format("gray8") == PixelFormat::gray8);
  CHECK_FALSE(parse_pixel_format("rgb8").has_value());
  SourceOptions so;
  so.kind = SourceKind::test;
  so.sensor = SensorKind::bayer_rggb;
  auto src = make_frame_source(so);
  src->open();
  Frame f;
  REQUIRE(src->next(f));
  CHECK(f.pixel == PixelFormat::bayer_rggb8);
  so.kind = SourceKind::replay;
  CHECK_THROWS_AS(make_frame_source(so), UsageError);
  CHECK(frame_file_name(42) == "000042.pgm");
}

TEST_CASE("signals: SIGINT and SIGTERM set the stop flag, the handlers are restored") {
  reset_stop();
  struct sigaction before {};
  sigaction(SIGINT, nullptr, &before);
  {
    StopSignals guard;
    CHECK_FALSE(stop_requested());
    std::raise(SIGTERM);
    CHECK(stop_requested());
    CHECK(stop_signal() == SIGTERM);
  }
  reset_stop();
  {
    StopSignals guard;
    std::raise(SIGINT);
    CHECK(stop_signal() == SIGINT);
  }
  reset_stop();
  {
    StopSignals guard;
    std::raise(SIGHUP);
    CHECK(stop_signal() == SIGHUP);
  }
  reset_stop();
  request_stop();
  CHECK(stop_requested());
  CHECK(stop_signal() == 0);
  reset_stop();
  struct sigaction now {};
  sigaction(SIGINT, nullptr, &now);
  const bool restored = now.sa_handler == before.sa_handler;
  CHECK(restored);
}
