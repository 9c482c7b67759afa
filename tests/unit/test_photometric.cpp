#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>

#include <opencv2/core.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/calib/table.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/match/record.hpp"
#include "tileloc/match/photometric.hpp"
#include "tileloc/plan/plan.hpp"
#include "tileloc/sim/render.hpp"
#include "tileloc/sim/run.hpp"
#include "tileloc/sim/scene.hpp"

using namespace tileloc;

namespace {

struct Frame {
  SimScene scene;
  CalibTable table;
  cv::Mat gray;
};

// A tilesim frame of the static preset's floor at `pose`, with the sensor's read noise set.
Frame render(const Pose2& pose, double read_noise, std::uint64_t seed) {
  Frame f{sim_preset_scene("static", 1), {}, {}};
  f.scene.sensor.read_noise = read_noise;
  f.table = CalibTable::from_camera(f.scene.camera, PlanGeometry{});
  SimRenderOptions ro;
  ro.bayer = true;
  ro.noise_seed = seed;
  f.gray = bayer_rggb_to_gray(render_frame(f.scene, pose, ro), BayerMethod::direct);
  return f;
}

double pos_err_mm(const Pose2& a, const Pose2& b) { return 1000 * std::hypot(a.x - b.x, a.y - b.y); }
double head_err_deg(const Pose2& a, const Pose2& b) { return rad2deg(std::abs(angle_diff(a.theta, b.theta))); }

// A frame under heavy sensor noise (read noise 11 DN), its edges matched from a prior 36 mm and
// 0.5 deg off.
struct NoisyMatch {
  Pose2 truth{-0.77, 3.02, -2.05};
  Frame f;
  MatchOptions mo;
  MatchResult m;
};
NoisyMatch noisy_match() {
  NoisyMatch n;
  n.f = render(n.truth, 11.0, 9);
  const PlanEdges e = plan_edges(n.f.gray, n.f.table, PlanOptions{});
  n.mo.grid = n.f.scene.grid;
  n.m = match_frame(e, Pose2{n.truth.x + 0.03, n.truth.y - 0.02, n.truth.theta + deg2rad(0.5)}, n.mo);
  return n;
}

}  // namespace

TEST_CASE("photometric: the grout lines' brightness brings a start 6 mm and 0.3 deg off to within 1 mm and 0.05 deg") {
  const Pose2 truth{2.13, -1.41, 0.37};
  const Frame f = render(truth, 1.2, 3);
  const FloorPixels fp = FloorPixels::from_calib(f.table);
  CHECK(fp.size() > 50000);
  const Pose2 start{truth.x + 0.004, truth.y - 0.0045, truth.theta + deg2rad(0.3)};
  const PhotometricResult r = refine_photometric(f.gray, fp, f.scene.grid, start, PhotometricOptions{});
  REQUIRE(r.ok);
  CHECK(pos_err_mm(r.pose, truth) < 1.0);
  CHECK(head_err_deg(r.pose, truth) < 0.05);
  CHECK(r.slices_x >= 10);
  CHECK(r.slices_y >= 10);
  // the shift is what moved the start
  CHECK(r.pose.x == doctest::Approx(start.x + r.shift.x));
  // the sigmas are small and positive; the refinement's error is within a few of them
  CHECK(r.uncertainty.photometric);
  CHECK(r.uncertainty.x > 0);
  CHECK(r.uncertainty.x < 0.001);
  CHECK(r.uncertainty.theta > 0);
  CHECK(r.uncertainty.theta < deg2rad(0.05));
}

TEST_CASE("photometric: under heavy sensor noise it still lands within 1.5 mm, where the edge fit is several mm off") {
  const NoisyMatch n = noisy_match();
  const Pose2& truth = n.truth;
  const MatchResult& m = n.m;
  REQUIRE(m.ok);
  const FloorPixels fp = FloorPixels::from_calib(n.f.table);
  const PhotometricResult r = refine_photometric(n.f.gray, fp, n.f.scene.grid, m.pose, PhotometricOptions{});
  REQUIRE(r.ok);
  CHECK(pos_err_mm(r.pose, truth) < 1.5);
  CHECK(head_err_deg(r.pose, truth) < 0.08);
  CHECK(pos_err_mm(r.pose, truth) < pos_err_mm(m.pose, truth));
}

TEST_CASE("photometric: a wall's dark baseboard along a grout line does not turn the heading") {
  // A tilesim distracter frame (seed 2, frame 44): a wall over 3/4 of the view, its baseboard
  // 0.9 deg off the y lines and within a few millimetres of one of them. Its dips, 5-15 times as
  // deep as the grout's, agreed with each other and turned the heading by 0.67 deg until deep
  // dips were left out.
  const Pose2 truth{10.63168, 23.83711, 2.395294};
  Frame f{sim_preset_scene("distracters", 2), {}, {}};
  SimWall wall;
  wall.x0 = 12.91131, wall.y0 = 24.25196, wall.x1 = 2.91264, wall.y1 = 24.08859;
  wall.base_height = 0.12378;
  f.scene.walls.push_back(wall);
  SimStrip tape, wood;
  tape.x0 = tape.x1 = 9.1313, tape.y0 = 24.48861, tape.y1 = 26.46447, tape.width = 0.0508, tape.brightness = 0.178;
  wood.kind = "wood", wood.x0 = 7.60662, wood.x1 = 10.71991, wood.y0 = wood.y1 = 25.52694, wood.width = 0.0748,
  wood.brightness = 0.445;
  f.scene.strips = {tape, wood};
  f.table = CalibTable::from_camera(f.scene.camera, PlanGeometry{});
  SimRenderOptions ro;
  ro.bayer = true;
  ro.noise_seed = 5;
  f.gray = bayer_rggb_to_gray(render_frame(f.scene, truth, ro), BayerMethod::direct);
  const FloorPixels fp = FloorPixels::from_calib(f.table);
  // the edge fit's pose on that frame: x an alias 64 mm off (its credibility rejects it), so the x
  // lines' dips say little, and the heading hangs on the y lines
  const Pose2 start{10.69606, 23.83683, 2.391526};
  PhotometricOptions keep_all;
  keep_all.deep_dip = 0;
  const PhotometricResult all = refine_photometric(f.gray, fp, f.scene.grid, start, keep_all);
  const PhotometricResult r = refine_photometric(f.gray, fp, f.scene.grid, start, PhotometricOptions{});
  MESSAGE("heading error keeping every slice ", head_err_deg(all.pose, truth), " deg, without the deep ones ",
          head_err_deg(r.pose, truth), " deg");
  REQUIRE(all.ok);
  CHECK(head_err_deg(all.pose, truth) > 0.3);  // the failure this guards against
  REQUIRE(r.ok);
  CHECK(head_err_deg(r.pose, truth) < 0.1);
  CHECK(std::abs(r.pose.y - truth.y) < 0.002);
}

TEST_CASE("photometric: a frame without grout lines is no result, and the start pose is kept") {
  const Frame f = render(Pose2{0.5, 0.5, 0.1}, 1.2, 1);
  const FloorPixels fp = FloorPixels::from_calib(f.table);
  const cv::Mat flat(f.gray.size(), CV_8UC1, cv::Scalar(120));
  const Pose2 start{0.5, 0.5, 0.1};
  const PhotometricResult r = refine_photometric(flat, fp, f.scene.grid, start, PhotometricOptions{});
  CHECK_FALSE(r.ok);
  CHECK_FALSE(r.reason.empty());
  CHECK(r.pose.x == start.x);
  CHECK(r.pose.theta == start.theta);
  // an image of another size is refused, not read out of bounds
  const cv::Mat small(100, 100, CV_8UC1, cv::Scalar(0));
  const PhotometricResult s = refine_photometric(small, fp, f.scene.grid, start, PhotometricOptions{});
  CHECK_FALSE(s.ok);
}

TEST_CASE("photometric: light grout lines are found as well as dark ones") {
  const Pose2 truth{1.0, 0.2, 0.9};
  const Frame f = render(truth, 1.2, 4);
  const FloorPixels fp = FloorPixels::from_calib(f.table, 1);
  cv::Mat negative;
  cv::bitwise_not(f.gray, negative);
  const Pose2 start{truth.x - 0.003, truth.y + 0.003, truth.theta - deg2rad(0.2)};
  const PhotometricResult r = refine_photometric(negative, fp, f.scene.grid, start, PhotometricOptions{});
  REQUIRE(r.ok);
  CHECK(pos_err_mm(r.pose, truth) < 1.0);
  CHECK(head_err_deg(r.pose, truth) < 0.05);
}

TEST_CASE("photometric: the footprint map grows with range, and bad options are usage errors") {
  const Frame f = render(Pose2{}, 1.2, 1);
  const FloorPixels fp = FloorPixels::from_calib(f.table);
  // along the robot's x (range), a pixel covers more floor far away than near
  CHECK(fp.footprint(3.0, 0.0, 1, 0) > 4 * fp.footprint(0.8, 0.0, 1, 0));
  PhotometricOptions o;
  o.window = 0;
  CHECK_THROWS_AS(validate(o), UsageError);
  o = PhotometricOptions{};
  o.grout_width = 0.05;
  CHECK_THROWS_AS(validate(o), UsageError);
  o = PhotometricOptions{};
  o.sample = 3;
  CHECK_THROWS_AS(validate(o), UsageError);
  CHECK_THROWS_AS(parse_photometric_mode("sometimes"), UsageError);
  CHECK(parse_photometric_mode("always") == PhotometricMode::always);
}

TEST_CASE("photometric: refine_match_photometric follows the mode and the contrast trigger") {
  const Pose2 truth{2.13, -1.41, 0.37};
  const Frame f = render(truth, 1.2, 3);
  const FloorPixels fp = FloorPixels::from_calib(f.table);
  const PlanEdges e = plan_edges(f.gray, f.table, PlanOptions{});
  MatchOptions mo;
  mo.grid = f.scene.grid;
  const MatchResult m0 = match_frame(e, Pose2{truth.x + 0.02, truth.y, truth.theta}, mo);
  REQUIRE(m0.ok);
  REQUIRE(std::min(m0.contrast_x, m0.contrast_y) > 1.0);
  MatchResult m = m0;
  mo.photometric = PhotometricMode::off;
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK_FALSE(m.photometric.has_value());
  mo.photometric = PhotometricMode::automatic;
  mo.photo_contrast = 1.0;  // the frame's edges stand out more than that, its noise is low: not refined
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK_FALSE(m.photometric.has_value());
  CHECK(&pose_uncertainty(m) == &m.uncertainty);
  CHECK(m.image_noise == doctest::Approx(image_noise(f.gray)));  // measured for the second trigger
  CHECK(m.image_noise < mo.photo_noise);
  CHECK(to_json(m, mo)["image_noise"].get<double>() == doctest::Approx(m.image_noise));
  mo.photometric = PhotometricMode::always;
  refine_match_photometric(m, f.gray, fp, mo);
  REQUIRE(m.photometric.has_value());
  REQUIRE(m.photometric->ok);
  CHECK(pos_err_mm(m.pose, truth) < 1.0);
  CHECK(pose_uncertainty(m).photometric);
  const Json j = to_json(m, mo);
  CHECK(j["photometric"]["ok"].get<bool>());
  CHECK(j["photometric"]["sigma_x"].get<double>() > 0);
  CHECK(j["pose"]["x"].get<double>() == doctest::Approx(m.pose.x));
}

TEST_CASE("photometric: automatic mode refines a frame with a family whose edges disagree with the grout") {
  const Pose2 truth{2.13, -1.41, 0.37};
  const Frame f = render(truth, 1.2, 3);
  const FloorPixels fp = FloorPixels::from_calib(f.table);
  PlanOptions po;
  po.gradients = true;
  const PlanEdges e = plan_edges(f.gray, f.table, po);
  MatchOptions mo;
  mo.grid = f.scene.grid;
  mo.photo_contrast = 1.0;  // neither the contrast nor the noise calls for it
  const MatchResult m0 = match_frame(e, Pose2{truth.x + 0.02, truth.y, truth.theta}, mo);
  REQUIRE(m0.ok);
  REQUIRE(std::min(m0.contrast_x, m0.contrast_y) > mo.photo_contrast);
  // a clean floor: both families' edges are the grout's
  REQUIRE(std::min(m0.polarity_x, m0.polarity_y) > mo.photo_polarity);
  MatchResult m = m0;
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK_FALSE(m.photometric.has_value());
  CHECK(m.photo_trigger == nullptr);
  CHECK_FALSE(to_json(m, mo).contains("photometric"));
  // one family's fit on other edges (polarity 0.13, as on the tilesim loop frame a wall took
  // the heading of, 0.53 deg off): refined, and the record says why
  m = m0;
  m.polarity_y = 0.13;
  refine_match_photometric(m, f.gray, fp, mo);
  REQUIRE(m.photometric.has_value());
  CHECK(m.photometric->ok);
  CHECK(std::string(m.photo_trigger) == "polarity");
  CHECK(to_json(m, mo)["photometric"]["trigger"] == "polarity");
  CHECK(pos_err_mm(m.pose, truth) < 1.0);
  // the polarity is oriented as the grout: the same magnitudes of the other sign (light grout,
  // or gradients of the other convention) are alike
  m = m0;
  m.polarity_x = -m0.polarity_x, m.polarity_y = -m0.polarity_y;
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK_FALSE(m.photometric.has_value());
  // the trigger off; no gradients (NaN polarity): not refined
  m = m0;
  m.polarity_y = 0.13;
  mo.photo_polarity = -1;
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK_FALSE(m.photometric.has_value());
  mo.photo_polarity = 0.4;
  m = m0;
  m.polarity_x = m.polarity_y = std::numeric_limits<double>::quiet_NaN();
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK_FALSE(m.photometric.has_value());
  // the other triggers name themselves
  m = m0;
  mo.photo_contrast = 10;
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK(std::string(m.photo_trigger) == "contrast");
  m = m0;
  mo.photometric = PhotometricMode::always;
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK(std::string(m.photo_trigger) == "always");
  mo.photo_polarity = 1.5;
  CHECK_THROWS_AS(validate(mo), UsageError);
}

TEST_CASE("photometric: image_noise measures the pixel noise, not the floor's shading or its grout") {
  // a ramp (shading) with Gaussian noise of 2.5 gray levels
  cv::Mat ramp(480, 640, CV_8UC1);
  cv::Mat noise(480, 640, CV_32F);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 2.5);
  for (int v = 0; v < ramp.rows; ++v)
    for (int u = 0; u < ramp.cols; ++u)
      ramp.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(60 + 0.2 * u + 0.1 * v + noise.at<float>(v, u));
  CHECK(image_noise(ramp, true, 1) == doctest::Approx(2.5).epsilon(0.06));
  CHECK(image_noise(ramp) == doctest::Approx(2.5).epsilon(0.1));
  // a flat image: no noise but the median's rounding within its bin
  CHECK(image_noise(cv::Mat(100, 100, CV_8UC1, cv::Scalar(90))) < 0.2);
  CHECK_THROWS_AS(image_noise(cv::Mat(10, 10, CV_32F)), UsageError);
  CHECK_THROWS_AS(image_noise(ramp, true, 0), UsageError);
  // rendered floors: the preset's read noise of 1.2 DN and a noisy sensor's 11 DN
  const Pose2 pose{2.13, -1.41, 0.37};
  const double quiet = image_noise(render(pose, 1.2, 3).gray), noisy = image_noise(render(pose, 11.0, 3).gray);
  MESSAGE("image noise: read noise 1.2 DN -> ", quiet, ", 11 DN -> ", noisy);
  CHECK(quiet < 1.4);
  CHECK(noisy > 2.0);
  // the same floor as a gray camera sees it: its pixel-scale texture reads as noise unless the
  // frame is smoothed as a Bayer conversion would
  Frame g{sim_preset_scene("static", 1), {}, {}};
  SimRenderOptions ro;
  ro.bayer = false;
  ro.noise_seed = 3;
  const cv::Mat gray = render_frame(g.scene, pose, ro);
  MESSAGE("gray frame: ", image_noise(gray, false), " smoothed, ", image_noise(gray, true), " as it is");
  CHECK(image_noise(gray, false) == doctest::Approx(quiet).epsilon(0.15));
  CHECK(image_noise(gray, true) > 3 * quiet);
}

TEST_CASE("photometric: automatic mode refines a noisy frame whose edges still stand out") {
  NoisyMatch n = noisy_match();
  const Pose2& truth = n.truth;
  const Frame& f = n.f;
  MatchOptions& mo = n.mo;
  const MatchResult& m0 = n.m;
  REQUIRE(m0.ok);
  const FloorPixels fp = FloorPixels::from_calib(f.table);
  mo.photo_contrast = 0.5;  // the contrast trigger off: only the noise can call for it
  MatchResult m = m0;
  mo.photo_noise = 0;  // the noise trigger off too
  refine_match_photometric(m, f.gray, fp, mo);
  CHECK_FALSE(m.photometric.has_value());
  mo.photo_noise = 1.6;
  refine_match_photometric(m, f.gray, fp, mo);
  REQUIRE(m.photometric.has_value());
  CHECK(m.photometric->ok);
  CHECK(m.image_noise > 1.6);
  CHECK(pos_err_mm(m.pose, truth) < 1.5);
  MatchOptions bad = mo;
  bad.photo_noise = -1;
  CHECK_THROWS_AS(validate(bad), UsageError);
}
