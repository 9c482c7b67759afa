#pragma once
// tilesim's scene description: the floor (tiles, grout, speckle), clutter on it, hallway walls,
// the camera (with its mounting errors) and the sensor. Everything is in world coordinates
// (metres, radians) except the LED board, which is fixed to the robot. The JSON form is
// documented in tilesim(1), SCENE FORMAT; missing fields keep their defaults.
#include <cstdint>
#include <string>
#include <vector>

#include "tileloc/calib/camera.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

// Reflectances are in [0, 1]; the sensor maps reflectance 1 to about 255 DN at gain 1.
struct SimFloor {
  double tile_brightness = 0.55;  // mean tile reflectance
  double tile_variation = 0.03;   // per-tile relative brightness spread (uniform +-)
  double grout_width = 0.002;     // m, width of the joint lines (1-3 mm on real floors)
  double grout_brightness = 0.44; // reflectance of the joints (low contrast: close to the tile)
  double speckle_amplitude = 0.06;  // +- reflectance of the fine value noise
  double speckle_scale = 0.004;     // m, lattice spacing of the value noise
  double fleck_density = 0.35;      // probability of a chip per fleck cell
  double fleck_cell = 0.012;        // m, fleck cell size
  double fleck_radius = 0.0035;     // m, largest chip radius
  double fleck_contrast = 0.10;     // +- reflectance of a chip (as strong as the joints)
  std::uint64_t seed = 1;           // texture seed (the floor is the same in every frame)
  // Floor families (tilesim --floor); every one is off at its default, so that a scene without
  // them renders as before. Grout depth varies per grid line and per segment between crossings;
  // a segment is invisible with probability grout_gap.
  double grout_line_variation = 0;     // +- relative depth per line
  double grout_segment_variation = 0;  // +- relative depth per segment
  double grout_gap = 0;                // fraction of segments without visible grout
  double checker_contrast = 0;         // relative darkening of every other tile (checkerboard)
  double marble_amplitude = 0;         // reflectance of the veins (negative: light veins)
  double marble_scale = 0.25;          // m, the veins' wavelength
  double plank_grain = 0;              // +- reflectance of a wood grain along each tile's long side
  double wear_amplitude = 0;           // reflectance added on worn patches (grout fades there too)
  double wear_scale = 0.6;             // m, size of the worn patches
  // Polished floor: mirror images of the ceiling's light fixtures (a grid of rectangles, aligned
  // with the tiles), which move over the floor as the camera moves.
  double gloss = 0;                    // reflectance added at a fixture's image
  double ceiling_height = 2.7;         // m
  double light_spacing_x = 2.4, light_spacing_y = 1.8;  // m, fixture grid
  double light_size_x = 1.2, light_size_y = 0.3;        // m, fixture size
  double gloss_blur = 0.05;            // m (ceiling units), soft edge of a fixture's image
  bool has_pattern() const {
    return marble_amplitude != 0 || plank_grain != 0 || wear_amplitude != 0 || gloss != 0;
  }
  bool grout_varies() const { return grout_line_variation != 0 || grout_segment_variation != 0 || grout_gap != 0; }
};

// A soft dark blot (multiplies the floor by 1 - darkness at its centre).
struct SimStain {
  double x = 0, y = 0, radius = 0.1, darkness = 0.3;
};

// A tire streak: a dark arc of a circle, from angle a0 to a1 (radians, CCW), tapering at the ends.
struct SimStreak {
  double cx = 0, cy = 0, radius = 2.0, a0 = 0, a1 = 0.5, width = 0.03, darkness = 0.35;
};

// A straight strip on the floor: kind "tape" (uniform), "wood" (grain texture) or "metal" (brushed,
// with a bright edge), from (x0, y0)
// to (x1, y1) along its centre line, `width` across.
struct SimStrip {
  std::string kind = "tape";
  double x0 = 0, y0 = 0, x1 = 1, y1 = 0, width = 0.05, brightness = 0.9;
};

// A tarp: a quadrilateral (corners in order) hiding the floor, with wrinkle shading.
struct SimTarp {
  std::vector<Vec2> corners;
  double brightness = 0.3, wrinkle = 0.08;
  std::uint64_t seed = 7;
};

// A small axis-aligned dark square (calibration tape on a tile corner), centred at (x, y).
struct SimMark {
  double x = 0, y = 0, size = 0.01, brightness = 0.06;
};

// A vertical wall over the floor segment (x0, y0)-(x1, y1), `height` tall, with a dark base strip
// of `base_height` and a block texture above (joints every joint_h vertically, joint_w horizontally).
struct SimWall {
  double x0 = 0, y0 = 0, x1 = 1, y1 = 0;
  double height = 2.5, base_height = 0.10, base_brightness = 0.12;
  double brightness = 0.62, texture = 0.25, joint_h = 0.20, joint_w = 0.40;
  double joint_width = 0.005;  // m, half width of a joint
  // Doors (door_spacing 0: none): a frame of frame_width around a door of door_width x door_height,
  // one every door_spacing along the wall starting at door_offset.
  double door_spacing = 0, door_offset = 1.0, door_width = 0.9, door_height = 2.05;
  double frame_width = 0.06, door_brightness = 0.35, frame_brightness = 0.85;
};

// A row of LEDs on the floor, fixed to the ROBOT frame: `count` LEDs from (x, y) towards -y
// (robot right) every `spacing`, showing bit i (LSB first) of the millisecond counter of the true
// capture time.
struct SimLeds {
  int count = 0;
  double x = 0.9, y = 0.2, spacing = 0.03, radius = 0.007;
  double on_brightness = 1.6, off_brightness = 0.08;
  double period = 1e-3;  // s per counter step
};

struct SimSensor {
  double gain = 1.0;           // DN = 255 * gain * reflectance * vignetting
  double vignetting = 0.30;    // relative fall-off in the image corners
  double shot_noise = 0.35;    // noise variance in DN^2 per DN of signal
  double read_noise = 1.2;     // DN (std dev)
  double psf_sigma = 0.5;      // px, lens blur (0 = none)
  double exposure_time = 0.008;  // s (motion blur, LED integration)
  int blur_samples = 0;        // sub-exposure poses; 0 = automatic from the motion
  double gain_r = 0.85, gain_g = 1.0, gain_b = 0.70;  // raw Bayer channel responses
};

// The thesis camera with small mounting errors (roll 0.3 deg, yaw -0.2 deg, pitch +0.15 deg).
CameraModel sim_default_camera();

struct SimScene {
  TileGrid grid;
  SimFloor floor;
  std::vector<SimStain> stains;
  std::vector<SimStreak> streaks;
  std::vector<SimStrip> strips;
  std::vector<SimTarp> tarps;
  std::vector<SimMark> marks;
  std::vector<SimWall> walls;
  SimLeds leds;
  double background = 0.25;  // reflectance where a ray meets neither floor nor wall
  CameraModel camera = sim_default_camera();
  SimSensor sensor;
  int supersample = 2;  // samples per pixel along each axis

  Json to_json() const;
  // Missing fields keep their defaults. Throws InputError naming `where` and the field.
  static SimScene from_json(const Json& j, const std::string& where = "scene");
  static SimScene load(const std::string& path);
  // Names of the clutter kinds present ("stains", "streaks", "tape", "wood", "tarp", "walls", "marks").
  std::vector<std::string> clutter() const;
};

// Deterministic 64-bit hashing used for textures and per-frame seeds.
inline std::uint64_t sim_hash(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
inline std::uint64_t sim_hash(std::uint64_t a, std::uint64_t b) { return sim_hash(a ^ sim_hash(b)); }
inline std::uint64_t sim_hash(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return sim_hash(a ^ sim_hash(b ^ sim_hash(c)));
}

}  // namespace tileloc
