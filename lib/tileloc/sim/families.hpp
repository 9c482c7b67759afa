#pragma once
// tilesim's floor families (tilesim --floor) and camera mounts (--camera-mount): kinds of floor
// that differ in more than the seed (grout, texture, gloss, walls, strips, lens), each drawing
// its parameters from its ranges with the run's seed. "random" draws every parameter from the
// union of the ranges. See tilesim(1), FLOOR FAMILIES, and doc/design.md for the judging split.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/sim/rng.hpp"
#include "tileloc/sim/scene.hpp"

namespace tileloc {

// What a family places around each robot pose (random-pose presets) or along the path.
struct SimFloorClutter {
  bool hallway = false;
  double hall_width = 2.0;          // m, wall to wall
  SimWall wall;                     // style of both walls (the foot coordinates are set per pose)
  int strips = 0;                   // strips beside grid lines
  std::string strip_kind = "wood";  // "wood", "metal" or "mixed"
  double strip_gap_min = 0.005, strip_gap_max = 0.03;  // m, strip edge to the grid line
  bool threshold = false;           // a wide strip across the heading beside a grid line
  int tapes = 0, stains = 0, streaks = 0;
};

struct SimFloorDraw {
  std::string family, mount;
  SimFloor floor;
  TileGrid grid;
  CameraModel camera;
  double exposure_time = 0.008;  // s
  SimFloorClutter clutter;
  Json to_json() const;  // family, mount, grid, camera focal/height/pitch/k1, hallway width
};

// The family names with one-line descriptions ("random" last).
std::vector<std::pair<std::string, std::string>> sim_floor_families();
// The camera mount names with one-line descriptions.
std::vector<std::pair<std::string, std::string>> sim_camera_mounts();
// A family's parameters drawn with `seed`; throws UsageError for an unknown family.
SimFloorDraw sim_draw_floor(const std::string& family, std::uint64_t seed);
// A named mount's camera (UsageError when unknown); "random" draws focal 300-600 px, height
// 0.5-1.5 m, pitch 25-50 deg and k1 -0.1 to -0.35 from `seed`.
CameraModel sim_mount_camera(const std::string& mount, std::uint64_t seed);

// The drawn floor, camera and exposure on a scene (its grid too unless keep_grid). The scene's
// walls take the family's wall style.
void sim_apply_floor(SimScene& sc, const SimFloorDraw& d, bool keep_grid);
// The family's clutter around one pose: hallway walls along the grid axis nearest the heading,
// strips beside grid lines, a threshold, tape and dirt ahead of the camera.
void sim_add_floor_clutter(SimScene& sc, const SimFloorDraw& d, const Pose2& pose, SimRng& rng);
// For hallway families the heading of a random pose turned to within 20 deg of a grid axis (a
// robot drives along its hallway); other families leave it.
Pose2 sim_floor_pose(const SimFloorDraw& d, const Pose2& pose, SimRng& rng);

// Shared clutter placement (run.cpp): the grid line nearest v; dirt (stains, tire streaks) ahead
// of poses; tape along a grid line near a pose (on it, or offset by half an inch).
double sim_line_near(double v, double origin, double period);
void sim_add_dirt(SimScene& sc, SimRng& rng, const std::vector<Pose2>& along, int stains, int streaks, double spread);
SimStrip sim_tape_strip(const SimScene& sc, const Pose2& pose, SimRng& rng, bool offset);

}  // namespace tileloc
