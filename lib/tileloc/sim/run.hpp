#pragma once
// tilesim's run generator: a preset (or a custom scene/trajectory) rendered into a run
// directory with frames, records, truth and the exact calibration. See tilesim(1).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tileloc/core/geometry.hpp"
#include "tileloc/sim/motion.hpp"
#include "tileloc/sim/scene.hpp"

namespace tileloc {

struct SimOptions {
  std::string preset = "loop";   // see sim_presets()
  int frames = -1;               // -1: the preset's default; fewer frames shrink any preset
  std::uint64_t seed = 1;
  double rate = 0;               // frames per second; 0: the preset's default
  bool bayer = false;            // raw Bayer RGGB8 frames instead of gray8
  double latency = 0;            // s: frame "t" = true capture time + latency
  int leds = 0;                  // LEDs of the timing board (0 = none)
  std::string scene_file;        // custom scene (replaces the preset's scene)
  std::string trajectory_file;   // custom trajectory (truth-like records t, x, y, theta)
  int threads = 0;               // 0: all cores
  bool calib_exact = true;       // write calib-exact.json/.bin
  bool noise = true;             // sensor noise
  std::optional<TileGrid> grid;  // overrides the preset's tile grid
  double speed = 0;              // m/s for moving presets; 0: the preset's default
  int snapshots = 0;             // calib: snapshots (0: frames or 10)
  int stations = 1;              // static: poses the robot stands at in turn (frames split evenly)
  double pick_noise = 0.3;       // calib: pick noise, px (std dev per axis)
  double park_error = 0.008;     // calib: parking error, m (std dev per axis)
  double park_angle_error = 0.25 * kPi / 180;  // calib: parking heading error, rad (std dev)
  SimOdometryParams odometry;
  std::string floor;             // floor family (sim_floor_families()); empty: the preset's floor
  std::string camera_mount;      // camera mount (sim_camera_mounts()); empty: the family's or the preset's
};

struct SimSummary {
  int frames = 0;
  long odom_samples = 0;
  long picks = 0;
  double render_ms_per_frame = 0;  // wall-clock render time per frame (all threads)
  double cpu_ms_per_frame = 0;     // CPU time of rendering one frame (one thread)
  double wall_s = 0;
};

// The preset names with one-line descriptions.
std::vector<std::pair<std::string, std::string>> sim_presets();
// The base scene of a preset (clutter placed with `seed`).
SimScene sim_preset_scene(const std::string& preset, std::uint64_t seed);

// A scene file: the path itself when it exists (or contains a '/'), else a scene shipped in
// share/tileloc/scenes/ by name ("hallway" or "hallway.json"). Throws IoError.
std::string sim_scene_path(const std::string& name);

// Writes the run directory (created if missing). Throws UsageError for a bad preset/option,
// InputError for a bad scene/trajectory file, IoError when writing fails.
SimSummary simulate_run(const SimOptions& opt, const std::filesystem::path& out_dir);

}  // namespace tileloc
