#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/sim/motion.hpp"
#include "tileloc/sim/render.hpp"
#include "tileloc/sim/run.hpp"
#include "tileloc/sim/scene.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("tileloc_test_sim_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A shared renderer for the default camera (building one takes ~0.1 s).
const SimRenderer& default_renderer() {
  static const SimRenderer r(sim_default_camera(), 2);
  return r;
}

}  // namespace

TEST_CASE("sim: scene JSON round trip keeps every field") {
  SimScene sc = sim_preset_scene("loop", 3);
  sc.strips.push_back({"wood", 1, 2, 3, 2, 0.08, 0.45});
  sc.tarps.push_back({{{0, 0}, {1, 0}, {1, 1}, {0, 1}}, 0.3, 0.1, 99});
  sc.marks.push_back({0.3048, 0.6096, 0.01, 0.06});
  sc.leds.count = 12;
  sc.grid.period_x = 0.3;
  sc.sensor.read_noise = 4.5;
  sc.supersample = 3;
  REQUIRE(!sc.walls.empty());
  REQUIRE(!sc.stains.empty());
  const Json j = sc.to_json();
  const SimScene back = SimScene::from_json(Json::parse(j.dump()));
  CHECK(back.to_json().dump() == j.dump());
  CHECK(back.strips.back().kind == "wood");
  CHECK(back.camera.mount().roll == doctest::Approx(deg2rad(0.3)));

  // Missing fields keep the defaults; bad fields name themselves.
  const SimScene d = SimScene::from_json(Json::parse(R"({"grid":{"period_x":0.25}})"));
  CHECK(d.grid.period_x == 0.25);
  CHECK(d.grid.period_y == doctest::Approx(12 * kInch));
  CHECK(d.supersample == 2);
  CHECK_THROWS_WITH_AS(SimScene::from_json(Json::parse(R"({"floor":{"grout_width":"wide"}})"), "s.json"),
                       doctest::Contains("floor.grout_width"), InputError);
  CHECK_THROWS_AS(SimScene::from_json(Json::parse(R"({"strips":[{"kind":"carpet"}]})")), InputError);
  CHECK_THROWS_AS(SimScene::from_json(Json::parse(R"({"grid":{"period_x":-1}})")), InputError);
}

TEST_CASE("sim: renderer rays agree with CameraModel") {
  const SimRenderer& r = default_renderer();
  const CameraModel& cam = r.camera();
  for (cv::Point2d uv : {cv::Point2d(0, 0), cv::Point2d(319.5, 239.5), cv::Point2d(639, 479), cv::Point2d(100, 400),
                         cv::Point2d(600, 20)}) {
    cv::Point2d warm(0, 0);
    const cv::Vec3d a = r.ray(uv, warm), b = cam.ray(uv);
    CHECK(cv::norm(a - b) < 1e-9);
  }
}

TEST_CASE("sim: projected tile corners land on the rendered tape squares (sub-pixel)") {
  SimScene sc;
  sc.floor.speckle_amplitude = 0;
  sc.floor.fleck_density = 0;
  sc.floor.tile_variation = 0;
  sc.floor.grout_brightness = sc.floor.tile_brightness;  // only the squares are visible
  sc.sensor.vignetting = 0;
  sc.sensor.psf_sigma = 0;
  const TileGrid& g = sc.grid;
  for (int i = 0; i < 14; ++i)
    for (int j = -8; j <= 8; ++j) sc.marks.push_back({i * g.period_x, j * g.period_y, 0.01, 0.05});
  const Pose2 pose{0.013, -0.021, deg2rad(0.7)};
  SimRenderOptions ro;
  ro.noise = false;
  const cv::Mat img = default_renderer().render(sc, {pose}, ro);
  const double bg = 255.0 * sc.floor.tile_brightness;
  int n = 0;
  double sum_err = 0, max_err = 0;
  for (const auto& m : sc.marks) {
    const Vec2 p = pose.inverse().apply({m.x, m.y});
    if (p.x > 2.6 || std::abs(p.y) > 1.5) continue;  // squares of at least a few pixels
    cv::Point2d uv;
    if (!sc.camera.floor_to_pixel(p, uv, -10)) continue;
    // Centroid of the darkness in a window around the projection.
    const int u0 = static_cast<int>(std::lround(uv.x)), v0 = static_cast<int>(std::lround(uv.y));
    double sw = 0, su = 0, sv = 0;
    for (int v = v0 - 7; v <= v0 + 7; ++v)
      for (int u = u0 - 7; u <= u0 + 7; ++u) {
        const double w = std::max(0.0, bg - img.at<unsigned char>(v, u) - 0.5);
        sw += w;
        su += w * u;
        sv += w * v;
      }
    REQUIRE(sw > 50);
    const double err = std::hypot(su / sw - uv.x, sv / sw - uv.y);
    sum_err += err;
    max_err = std::max(max_err, err);
    ++n;
  }
  MESSAGE("tape squares: " << n << " mean error " << sum_err / n << " px, max " << max_err << " px");
  CHECK(n >= 20);
  CHECK(sum_err / n < 0.12);
  CHECK(max_err < 0.3);
}

TEST_CASE("sim: Bayer output is RGGB with red at (0,0)") {
  SimScene sc;
  sc.floor.speckle_amplitude = 0;
  sc.floor.fleck_density = 0;
  sc.floor.tile_variation = 0;
  sc.sensor.vignetting = 0;
  sc.sensor.gain_r = 0.6;
  sc.sensor.gain_g = 1.0;
  sc.sensor.gain_b = 0.3;
  SimRenderOptions ro;
  ro.bayer = true;
  ro.noise = false;
  const cv::Mat img = default_renderer().render(sc, {Pose2{0.1, 0.1, 0.2}}, ro);
  REQUIRE(img.type() == CV_8U);
  double sum[2][2] = {{0, 0}, {0, 0}};
  for (int v = 300; v < 400; ++v)
    for (int u = 200; u < 440; ++u) sum[v & 1][u & 1] += img.at<unsigned char>(v, u);
  const double g = 0.5 * (sum[0][1] + sum[1][0]);
  CHECK(sum[0][0] / g == doctest::Approx(0.6).epsilon(0.03));  // R at even row, even column
  CHECK(sum[1][1] / g == doctest::Approx(0.3).epsilon(0.05));  // B at odd row, odd column
  CHECK(sum[0][1] == doctest::Approx(sum[1][0]).epsilon(0.02));
  CHECK(bayer_channel(0, 0) == 0);
  CHECK(bayer_channel(1, 0) == 1);
  CHECK(bayer_channel(0, 1) == 1);
  CHECK(bayer_channel(1, 1) == 2);
}

TEST_CASE("sim: loop path closes and odometry integrates back to the truth without errors") {
  const SimTrajectory tr = [] {
    std::vector<PathPiece> path;
    for (double L : {13.0, 6.2, 13.0, 6.2}) {
      path.push_back({L, 0, 0});
      for (const auto& p : smooth_turn(0.5 * kPi, 1.2, 0.8)) path.push_back(p);
    }
    return make_path_trajectory({0.5, 0.7, 0.0}, path, 0.5, 0.5);
  }();
  const Pose2 a = tr.pose_at(tr.t_begin()), b = tr.pose_at(tr.t_end());
  CHECK(std::hypot(b.x - a.x, b.y - a.y) < 0.01);
  CHECK(std::abs(angle_diff(b.theta, a.theta)) < 1e-3);

  const auto exact = simulate_odometry(tr, SimOdometryParams::exact());
  REQUIRE(exact.size() > 4000);
  double max_err = 0;
  for (const auto& s : exact) max_err = std::max(max_err, std::hypot(s.odom.x - s.truth.x, s.odom.y - s.truth.y));
  CHECK(max_err < 0.002);
  CHECK(std::abs(angle_diff(exact.back().odom.theta, exact.back().truth.theta)) < 1e-4);
  CHECK(exact[1].t - exact[0].t == doctest::Approx(0.02));

  // Quantization alone stays within millimetres; the default systematic errors drift > 0.5 m.
  SimOdometryParams q = SimOdometryParams::exact();
  q.ticks_per_rev = 4096;
  const auto quant = simulate_odometry(tr, q);
  CHECK(std::hypot(quant.back().odom.x - quant.back().truth.x, quant.back().odom.y - quant.back().truth.y) < 0.02);
  const auto drift = simulate_odometry(tr, SimOdometryParams{});
  const double d = std::hypot(drift.back().odom.x - drift.back().truth.x, drift.back().odom.y - drift.back().truth.y);
  CHECK(d > 0.5);
  CHECK(d < 5.0);
}

TEST_CASE("sim: same seed gives identical bytes, another seed differs") {
  const fs::path a = scratch("a"), b = scratch("b"), c = scratch("c");
  SimOptions o;
  o.preset = "static";
  o.frames = 2;
  o.calib_exact = false;
  o.threads = 2;
  simulate_run(o, a);
  o.threads = 1;
  simulate_run(o, b);
  o.seed = 2;
  simulate_run(o, c);
  for (const char* f : {"frames/000000.pgm", "frames/000001.pgm", "frames.jsonl", "odom.jsonl", "truth.jsonl",
                        "scene.json", "camera.json", "run.json"}) {
    INFO(f);
    CHECK(slurp(a / f) == slurp(b / f));
  }
  CHECK(slurp(a / "frames/000000.pgm") != slurp(c / "frames/000000.pgm"));
  fs::remove_all(a);
  fs::remove_all(b);
  fs::remove_all(c);
}

TEST_CASE("sim: a run directory has consistent records") {
  const fs::path d = scratch("run");
  SimOptions o;
  o.preset = "loop";
  o.frames = 3;
  o.rate = 0.5;
  o.latency = 0.04;
  o.calib_exact = true;
  const SimSummary s = simulate_run(o, d);
  CHECK(s.frames == 3);
  auto frames = RecordReader::open((d / "frames.jsonl").string())->read_all();
  auto truth = RecordReader::open((d / "truth.jsonl").string())->read_all();
  auto odom = RecordReader::open((d / "odom.jsonl").string())->read_all();
  REQUIRE(frames.size() == 3);
  CHECK(frames[0].begin().key() == "version");
  CHECK(frames[2]["t"].get<double>() == doctest::Approx(4.04));
  CHECK(frames[1]["pixel"] == "gray8");
  CHECK(fs::exists(d / frames[1]["image"].get<std::string>()));
  int nf = 0;
  for (const auto& t : truth)
    if (t["kind"] == "frame") {
      CHECK(t["t"].get<double>() == doctest::Approx(2.0 * t["frame"].get<int>()));
      ++nf;
    }
  CHECK(nf == 3);
  CHECK(odom.size() == 201);
  CHECK(odom.back()["t"].get<double>() == doctest::Approx(4.0));
  const cv::Mat img = load_mono8(d / "frames/000001.pgm");
  CHECK(img.cols == 640);
  CHECK(img.rows == 480);
  const CameraModel cam = CameraModel::from_json(read_json_file(d / "camera.json"));
  CHECK(cam.mount().roll == doctest::Approx(deg2rad(0.3)));
  CHECK(fs::exists(d / "calib-exact.json"));
  CHECK(fs::exists(d / "calib-exact.bin"));
  fs::remove_all(d);
}

TEST_CASE("sim: the LED board shows the millisecond counter of the capture time") {
  SimScene sc;
  sc.leds.count = 12;
  sc.sensor.exposure_time = 0.0002;
  SimRenderOptions ro;
  ro.noise = false;
  ro.capture_time = 0.6875;  // counter 687 = 0b001010101111
  const cv::Mat img = default_renderer().render(sc, {Pose2{1.0, 2.0, 0.5}}, ro);
  for (int i = 0; i < sc.leds.count; ++i) {
    cv::Point2d uv;
    REQUIRE(sc.camera.floor_to_pixel({sc.leds.x, sc.leds.y - i * sc.leds.spacing}, uv));
    const int level = img.at<unsigned char>(static_cast<int>(std::lround(uv.y)), static_cast<int>(std::lround(uv.x)));
    INFO("bit " << i << " level " << level);
    if ((687 >> i) & 1)
      CHECK(level > 200);
    else
      CHECK(level < 60);
  }
  // A long exposure over a counter change lights the low bits partly.
  sc.sensor.exposure_time = 0.002;
  ro.capture_time = 0.6880;  // 687.0 .. 689.0 ms: bit 0 on half the time
  const cv::Mat img2 = default_renderer().render(sc, {Pose2{1.0, 2.0, 0.5}}, ro);
  cv::Point2d uv;
  REQUIRE(sc.camera.floor_to_pixel({sc.leds.x, sc.leds.y}, uv));
  const int level = img2.at<unsigned char>(static_cast<int>(std::lround(uv.y)), static_cast<int>(std::lround(uv.x)));
  CHECK(level > 70);
  CHECK(level < 230);
}

TEST_CASE("sim: motion blur smears edges across the motion") {
  SimScene sc;
  sc.floor.speckle_amplitude = 0;
  sc.floor.fleck_density = 0;
  sc.sensor.psf_sigma = 0;
  sc.floor.grout_brightness = sc.floor.tile_brightness;
  // A dark tape strip across the robot's path, 1.35 m ahead.
  sc.strips.push_back({"tape", 1.35, -1.0, 1.35, 1.0, 0.05, 0.1});
  cv::Point2d c;
  REQUIRE(sc.camera.floor_to_pixel({1.35, 0.0}, c));
  const int vc = static_cast<int>(std::lround(c.y));
  SimRenderOptions ro;
  ro.noise = false;
  auto edge_width = [&](const std::vector<Pose2>& poses) {
    const cv::Mat img = default_renderer().render(sc, poses, ro);
    // Count the intermediate levels on the image's centre column.
    int n = 0;
    for (int v = vc - 30; v <= vc + 30; ++v) {
      const int g = img.at<unsigned char>(v, 320);
      if (g > 40 && g < 120) ++n;
    }
    return n;
  };
  std::vector<Pose2> moving;
  for (int k = 0; k < 16; ++k) moving.push_back({-0.01 + 0.02 * k / 15.0, 0.0, 0.0});  // 2 cm during the exposure
  const int still = edge_width({Pose2{}}), blurred = edge_width(moving);
  MESSAGE("edge pixels: still " << still << ", blurred " << blurred);
  CHECK(blurred >= still + 3);
}
