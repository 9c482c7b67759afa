#include "tileloc/sim/families.hpp"

#include <cmath>
#include <functional>

#include "tileloc/core/errors.hpp"

namespace tileloc {

namespace {

using Rng = SimRng;

// Tiles and grout. contrast > 0: grout darker than the tiles by that fraction, < 0: lighter.
void set_grout(SimFloor& f, double width, double contrast) {
  f.grout_width = width;
  f.grout_brightness = f.tile_brightness * (1 - contrast);
}
void no_texture(SimFloor& f) {
  f.speckle_amplitude = 0;
  f.fleck_density = 0;
}
void square(TileGrid& g, double s) { g.period_x = g.period_y = s; }
// A polished floor's ceiling: fixtures 1.2 x 0.3 m every 2.4-3.6 m by 1.8-3 m, blurred by the polish.
void polish(SimFloor& f, Rng& r, double lo, double hi) {
  f.gloss = r.uni(lo, hi);
  f.light_spacing_x = r.uni(2.4, 3.6);
  f.light_spacing_y = r.uni(1.8, 3.0);
  f.gloss_blur = r.uni(0.05, 0.3);
  f.ceiling_height = r.uni(2.4, 3.2);
}

CameraModel make_camera(double focal, double height, double pitch_deg, double k1) {
  CameraIntrinsics in;
  in.fx = in.fy = focal;
  in.k1 = k1;
  // The second term keeps r (1 + k1 r^2 + k2 r^4) increasing at every radius (k2 > 0.45 k1^2):
  // a wide lens's corners must not fold back into the image.
  in.k2 = 0.6 * k1 * k1;
  CameraMount m;
  m.z = height;
  m.roll = deg2rad(0.3);
  m.yaw = deg2rad(-0.2);
  m.pitch = deg2rad(pitch_deg);
  return CameraModel(in, m);
}

struct Mount {
  const char* name;
  const char* description;
  double focal, height, pitch, k1;  // pitch in degrees; focal 0: the thesis camera
};
const Mount kMounts[] = {
    {"thesis", "the thesis camera: 417 px, 1.0 m, 36 deg down, k1 -0.28", 0, 0, 0, 0},
    {"low-wide", "low wide lens: 300 px, 0.5 m, 45 deg down, k1 -0.35", 300, 0.5, 45, -0.35},
    {"high-narrow", "high narrow lens: 600 px, 1.5 m, 28 deg down, k1 -0.10", 600, 1.5, 28, -0.10},
    {"mid", "mid height: 450 px, 0.8 m, 40 deg down, k1 -0.20", 450, 0.8, 40, -0.20},
};

// The hallway wall style: a base (dark or light) of 5-15 cm, block courses or panels above.
SimWall hallway_wall(Rng& r, bool panels, bool light_base, bool doors) {
  SimWall w;
  w.base_height = r.uni(0.05, 0.15);
  w.base_brightness = light_base ? r.uni(0.7, 0.9) : r.uni(0.08, 0.2);
  w.brightness = r.uni(0.5, 0.8);
  if (panels) {  // panel joints every 1.2 m, no horizontal courses
    w.joint_w = r.uni(1.0, 1.25);
    w.joint_h = 3.0;
    w.joint_width = r.uni(0.001, 0.003);
    w.texture = r.uni(0.1, 0.25);
  } else {  // block courses: mortar lines parallel to the floor
    w.joint_h = r.uni(0.19, 0.21);
    w.joint_w = r.uni(0.38, 0.41);
    w.texture = r.uni(0.2, 0.35);
  }
  if (doors) {
    w.door_spacing = r.uni(3.0, 6.0);
    w.door_offset = r.uni(0.0, w.door_spacing);
    w.door_brightness = r.uni(0.2, 0.5);
    w.frame_brightness = r.chance(0.5) ? r.uni(0.75, 0.9) : r.uni(0.1, 0.25);
  }
  return w;
}

// Each family fills the draw from its ranges.
using Family = std::function<void(SimFloorDraw&, Rng&)>;
struct FamilyDef {
  const char* name;
  const char* description;
  Family fill;
};

void plain_ceramic(SimFloorDraw& d, Rng& r) {
  square(d.grid, r.uni(0.3, 0.45));
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.5, 0.7);
  f.tile_variation = r.uni(0.02, 0.04);
  no_texture(f);
  f.speckle_amplitude = r.uni(0.005, 0.015);
  set_grout(f, r.uni(0.003, 0.006), r.uni(0.15, 0.35));
  f.grout_line_variation = 0.1;
  f.grout_segment_variation = 0.1;
  d.mount = "thesis";
}
void speckle_fine(SimFloorDraw& d, Rng& r) {
  square(d.grid, r.uni(0.25, 0.35));
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.5, 0.62);
  f.speckle_amplitude = r.uni(0.04, 0.08);
  f.fleck_density = 0.3;
  f.fleck_contrast = r.uni(0.04, 0.08);
  set_grout(f, r.uni(0.0015, 0.003), r.uni(0.08, 0.2));
  f.grout_line_variation = 0.2;
  f.grout_segment_variation = 0.2;
  d.mount = "thesis";
}
void vinyl_chip(SimFloorDraw& d, Rng& r) {
  square(d.grid, 12 * kInch);
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.5, 0.65);
  const double c = r.uni(0.02, 0.27);
  set_grout(f, r.uni(0.002, 0.003), c);
  // Chips whose edges are as strong as the grout's (or stronger on the faint joints).
  f.fleck_cell = r.uni(0.014, 0.02);
  f.fleck_radius = r.uni(0.005, 0.008);
  f.fleck_density = r.uni(0.5, 0.8);
  f.fleck_contrast = std::max(0.06, r.uni(0.8, 1.2) * c * f.tile_brightness);
  f.speckle_amplitude = r.uni(0.04, 0.07);
  f.grout_line_variation = 0.3;
  f.grout_segment_variation = 0.5;
  f.grout_gap = r.uni(0.1, 0.25);
  d.mount = "mid";
}
void terrazzo(SimFloorDraw& d, Rng& r) {
  square(d.grid, r.uni(0.4, 0.6));
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.45, 0.65);
  f.tile_variation = 0.01;
  f.fleck_cell = 0.008;
  f.fleck_radius = r.uni(0.003, 0.006);
  f.fleck_density = 0.9;
  f.fleck_contrast = r.uni(0.12, 0.2);
  f.speckle_amplitude = 0.04;
  // Joints (or divider strips) 2-4 mm: with 1-2 mm the first baseline's frames showed no grid at
  // all by eye under the high mount (a 1 mm joint is 0.2 px there), which tests nothing.
  set_grout(f, r.uni(0.002, 0.004), r.sign() * r.uni(0.1, 0.3));
  polish(f, r, 0.1, 0.3);
  d.mount = "high-narrow";
}
void marble(SimFloorDraw& d, Rng& r) {
  square(d.grid, r.uni(0.3, 0.6));
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.55, 0.75);
  f.tile_variation = 0.05;
  no_texture(f);
  f.speckle_amplitude = 0.01;
  f.marble_amplitude = r.uni(0.08, 0.2);
  f.marble_scale = r.uni(0.15, 0.4);
  set_grout(f, r.uni(0.001, 0.002), r.sign() * r.uni(0.02, 0.15));
  polish(f, r, 0.3, 0.6);
  d.mount = "thesis";
}
void wood_planks(SimFloorDraw& d, Rng& r) {
  const double lo = r.uni(0.15, 0.2), hi = r.uni(0.5, 0.6);
  const bool along_x = r.chance(0.5);
  d.grid.period_x = along_x ? hi : lo;
  d.grid.period_y = along_x ? lo : hi;
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.35, 0.55);
  f.tile_variation = r.uni(0.08, 0.15);
  no_texture(f);
  f.plank_grain = r.uni(0.04, 0.08);
  set_grout(f, r.uni(0.001, 0.002), r.uni(0.2, 0.4));
  d.mount = "low-wide";
}
void checkerboard(SimFloorDraw& d, Rng& r) {
  square(d.grid, r.uni(0.25, 0.35));
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.6, 0.8);
  f.checker_contrast = r.uni(0.4, 0.7);
  no_texture(f);
  f.speckle_amplitude = 0.02;
  set_grout(f, r.uni(0.001, 0.003), r.uni(0.05, 0.15));
  d.mount = "mid";
}
void worn_dirty(SimFloorDraw& d, Rng& r) {
  speckle_fine(d, r);
  SimFloor& f = d.floor;
  f.wear_amplitude = r.uni(0.04, 0.1);
  f.wear_scale = r.uni(0.4, 0.9);
  f.grout_gap = r.uni(0.05, 0.15);
  d.clutter.stains = 6 + static_cast<int>(r.uni() * 7);
  d.clutter.streaks = 3 + static_cast<int>(r.uni() * 4);
  d.clutter.tapes = 1;
}
void block_hallway(SimFloorDraw& d, Rng& r) {
  plain_ceramic(d, r);
  d.floor.wear_amplitude = r.uni(0.03, 0.06);
  d.clutter.hallway = true;
  d.clutter.hall_width = r.uni(1.6, 3.0);
  d.clutter.wall = hallway_wall(r, false, true, true);
  d.clutter.streaks = 3;
  d.mount = "low-wide";
}
void glossy_hallway(SimFloorDraw& d, Rng& r) {
  square(d.grid, r.uni(0.3, 0.45));
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.5, 0.65);
  f.speckle_amplitude = 0.03;
  f.fleck_density = 0.2;
  set_grout(f, r.uni(0.002, 0.003), r.uni(0.05, 0.25));
  f.grout_segment_variation = 0.4;
  f.grout_gap = 0.05;
  polish(f, r, 0.3, 0.7);
  d.exposure_time = 0.006;
  d.clutter.hallway = true;
  d.clutter.hall_width = r.uni(1.2, 3.0);
  d.clutter.wall = hallway_wall(r, true, false, r.chance(0.5));
  d.clutter.stains = 3;
  d.clutter.streaks = 4 + static_cast<int>(r.uni() * 5);
  d.mount = "thesis";
}
void strips_thresholds(SimFloorDraw& d, Rng& r) {
  if (r.chance(0.5)) {
    square(d.grid, r.uni(0.3, 0.5));
  } else {
    d.grid.period_x = r.uni(0.4, 0.5);
    d.grid.period_y = r.uni(0.25, 0.3);
  }
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.5, 0.65);
  f.speckle_amplitude = 0.05;
  set_grout(f, r.uni(0.002, 0.004), r.uni(0.1, 0.3));
  d.clutter.strips = 2 + static_cast<int>(r.uni() * 2);
  d.clutter.strip_kind = "mixed";
  d.clutter.threshold = true;
  d.clutter.tapes = 1;
  d.mount = "high-narrow";
}
void light_grout(SimFloorDraw& d, Rng& r) {
  square(d.grid, r.uni(0.2, 0.3));
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.25, 0.4);
  f.tile_variation = r.uni(0.03, 0.06);
  f.speckle_amplitude = 0.03;
  f.fleck_density = 0.2;
  f.fleck_contrast = 0.05;
  set_grout(f, r.uni(0.004, 0.008), -r.uni(0.15, 0.4));
  f.grout_line_variation = 0.2;
  d.mount = "mid";
}
// Every parameter from the union of the ranges.
void random_floor(SimFloorDraw& d, Rng& r) {
  d.grid.period_x = r.uni(0.2, 0.6);
  d.grid.period_y = r.chance(0.5) ? d.grid.period_x : r.uni(0.2, 0.6);
  SimFloor& f = d.floor;
  f.tile_brightness = r.uni(0.25, 0.75);
  f.tile_variation = r.uni(0.0, 0.12);
  f.speckle_amplitude = r.uni(0.0, 0.08);
  f.speckle_scale = r.uni(0.003, 0.006);
  f.fleck_density = r.uni(0.0, 0.9);
  f.fleck_cell = r.uni(0.008, 0.02);
  f.fleck_radius = r.uni(0.3, 0.45) * f.fleck_cell;
  f.fleck_contrast = r.uni(0.0, 0.2);
  set_grout(f, r.uni(0.001, 0.008), r.sign() * r.uni(0.02, 0.4));
  f.grout_line_variation = r.uni(0.0, 0.4);
  f.grout_segment_variation = r.uni(0.0, 0.6);
  f.grout_gap = r.uni(0.0, 0.25);
  if (r.chance(0.2)) f.checker_contrast = r.uni(0.3, 0.7);
  if (r.chance(0.25)) { f.marble_amplitude = r.uni(0.05, 0.2); f.marble_scale = r.uni(0.15, 0.4); }
  if (r.chance(0.2)) f.plank_grain = r.uni(0.03, 0.08);
  if (r.chance(0.4)) polish(f, r, 0.1, 0.7);
  if (r.chance(0.4)) { f.wear_amplitude = r.uni(0.02, 0.1); f.wear_scale = r.uni(0.4, 0.9); }
  d.exposure_time = r.uni(0.004, 0.01);
  SimFloorClutter& c = d.clutter;
  c.hallway = r.chance(0.5);
  c.hall_width = r.uni(1.2, 3.0);
  c.wall = hallway_wall(r, r.chance(0.5), r.chance(0.5), r.chance(0.5));
  c.strips = static_cast<int>(r.uni() * 4);
  c.strip_kind = "mixed";
  c.threshold = r.chance(0.3);
  c.tapes = static_cast<int>(r.uni() * 3);
  c.stains = static_cast<int>(r.uni() * 9);
  c.streaks = static_cast<int>(r.uni() * 7);
  d.mount = "random";
}

const FamilyDef kFamilies[] = {
    {"plain-ceramic", "plain ceramic tiles 0.30-0.45 m, grout 3-6 mm 15-35% darker", plain_ceramic},
    {"speckle-fine", "fine speckle and small chips, grout 1.5-3 mm 8-20% darker (tilesim's default kind)", speckle_fine},
    {"vinyl-chip", "12 in vinyl chip tiles: chips as strong as the grout, grout 2-3 mm 2-27% darker, faint and "
                   "invisible segments", vinyl_chip},
    {"terrazzo", "terrazzo slabs 0.4-0.6 m, dense chips, joints 2-4 mm 10-30% darker or lighter, light polish",
     terrazzo},
    {"marble", "polished marble 0.3-0.6 m with veins and ceiling-light reflections, grout 1-2 mm", marble},
    {"wood-planks", "wood-look planks 0.15-0.2 x 0.5-0.6 m with grain and strong plank-to-plank colour", wood_planks},
    {"checkerboard", "alternate dark and light tiles 0.25-0.35 m, thin grout", checkerboard},
    {"worn-dirty", "fine speckle with worn patches, fading grout, stains, tire streaks and tape", worn_dirty},
    {"block-hallway", "hallway 1.6-3 m wide, block walls with mortar lines, light base, door frames", block_hallway},
    {"glossy-hallway", "hallway 1.2-3 m wide, panel walls, dark base, glossy floor mirroring the lights, dirt and "
                       "streaks", glossy_hallway},
    {"strips-thresholds", "metal and wooden strips 5-30 mm beside grid lines, a threshold, tape; square or "
                          "rectangular tiles", strips_thresholds},
    {"light-grout", "dark tiles 0.2-0.3 m with wide grout 4-8 mm, 15-40% lighter", light_grout},
    {"random", "every parameter drawn from its range (tiles 0.2-0.6 m, grout 1-8 mm +-2-40%, textures, gloss, "
               "hallway, strips, camera)", random_floor},
};

}  // namespace

double sim_line_near(double v, double origin, double period) {
  return origin + std::round((v - origin) / period) * period;
}

void sim_add_dirt(SimScene& sc, SimRng& rng, const std::vector<Pose2>& along, int stains, int streaks, double spread) {
  if (along.empty()) return;
  for (int i = 0; i < stains; ++i) {
    const Pose2& p = along[static_cast<size_t>(rng.uni() * along.size()) % along.size()];
    const Vec2 c = p.apply({rng.uni(-0.5, 2.5), rng.uni(-spread, spread)});
    sc.stains.push_back({c.x, c.y, rng.uni(0.03, 0.16), rng.uni(0.08, 0.28)});
  }
  for (int i = 0; i < streaks; ++i) {
    const Pose2& p = along[static_cast<size_t>(rng.uni() * along.size()) % along.size()];
    const Vec2 q = p.apply({rng.uni(0.0, 3.0), rng.uni(-spread, spread)});
    SimStreak s;
    s.radius = rng.uni(1.5, 8.0);
    const double dir = p.theta + (rng.chance(0.5) ? 0.5 : -0.5) * kPi + rng.uni(-0.4, 0.4);
    s.cx = q.x + s.radius * std::cos(dir);
    s.cy = q.y + s.radius * std::sin(dir);
    const double mid = std::atan2(q.y - s.cy, q.x - s.cx);
    const double span = rng.uni(0.6, 2.5) / s.radius;
    s.a0 = mid - 0.5 * span;
    s.a1 = mid + 0.5 * span;
    s.width = rng.uni(0.015, 0.04);
    s.darkness = rng.uni(0.12, 0.32);
    sc.streaks.push_back(s);
  }
}

// A tape strip along a grid line near robot-frame point (fx, fy): on the line or offset by 0.5 in.
SimStrip sim_tape_strip(const SimScene& sc, const Pose2& pose, SimRng& rng, bool offset) {
  const Vec2 c = pose.apply({rng.uni(1.2, 2.6), rng.uni(-0.6, 0.6)});
  SimStrip s;
  s.kind = "tape";
  s.width = 2 * kInch;
  s.brightness = rng.chance(0.5) ? rng.uni(0.8, 0.95) : rng.uni(0.1, 0.2);
  const double len = rng.uni(1.5, 3.0), off = offset ? (rng.chance(0.5) ? 0.5 : -0.5) * kInch : 0.0;
  if (rng.chance(0.5)) {  // along world x (on a line y = const)
    const double y = sim_line_near(c.y, sc.grid.origin_y, sc.grid.period_y) + off;
    s.x0 = c.x - 0.5 * len; s.x1 = c.x + 0.5 * len; s.y0 = s.y1 = y;
  } else {
    const double x = sim_line_near(c.x, sc.grid.origin_x, sc.grid.period_x) + off;
    s.y0 = c.y - 0.5 * len; s.y1 = c.y + 0.5 * len; s.x0 = s.x1 = x;
  }
  return s;
}

std::vector<std::pair<std::string, std::string>> sim_floor_families() {
  std::vector<std::pair<std::string, std::string>> v;
  for (const auto& f : kFamilies) v.emplace_back(f.name, f.description);
  return v;
}

std::vector<std::pair<std::string, std::string>> sim_camera_mounts() {
  std::vector<std::pair<std::string, std::string>> v;
  for (const auto& m : kMounts) v.emplace_back(m.name, m.description);
  v.emplace_back("random", "focal 300-600 px, height 0.5-1.5 m, pitch 25-50 deg, k1 -0.1 to -0.35, per seed");
  return v;
}

CameraModel sim_mount_camera(const std::string& mount, std::uint64_t seed) {
  if (mount == "random") {
    Rng r(sim_hash(seed, 0xCA3E7Au));
    return make_camera(r.uni(300, 600), r.uni(0.5, 1.5), r.uni(25, 50), -r.uni(0.1, 0.35));
  }
  for (const auto& m : kMounts)
    if (mount == m.name) return m.focal > 0 ? make_camera(m.focal, m.height, m.pitch, m.k1) : sim_default_camera();
  throw UsageError("unknown camera mount '" + mount + "' (see tilesim --list-floors)");
}

SimFloorDraw sim_draw_floor(const std::string& family, std::uint64_t seed) {
  for (const auto& fam : kFamilies) {
    if (family != fam.name) continue;
    SimFloorDraw d;
    d.family = family;
    d.floor.seed = sim_hash(seed, 0xF100Bu);
    std::uint64_t name = 1469598103934665603ULL;  // FNV-1a: each family its own draws for a seed
    for (const unsigned char ch : family) name = (name ^ ch) * 1099511628211ULL;
    Rng r(sim_hash(seed, name));
    fam.fill(d, r);
    d.camera = sim_mount_camera(d.mount, seed);
    return d;
  }
  throw UsageError("unknown floor family '" + family + "' (see tilesim --list-floors)");
}

Json SimFloorDraw::to_json() const {
  const CameraIntrinsics& in = camera.intrinsics();
  Json j{{"family", family},
         {"mount", mount},
         {"grid", {{"period_x", grid.period_x}, {"period_y", grid.period_y}}},
         {"camera", {{"focal", in.fx}, {"height", camera.mount().z}, {"pitch", rad2deg(camera.mount().pitch)},
                     {"k1", in.k1}}},
         {"grout", {{"width", floor.grout_width}, {"contrast", 1 - floor.grout_brightness / floor.tile_brightness}}}};
  if (clutter.hallway) j["hall_width"] = clutter.hall_width;
  return j;
}

void sim_apply_floor(SimScene& sc, const SimFloorDraw& d, bool keep_grid) {
  sc.floor = d.floor;
  if (!keep_grid) sc.grid = d.grid;
  sc.camera = d.camera;
  sc.sensor.exposure_time = d.exposure_time;
  for (SimWall& w : sc.walls) {
    SimWall style = d.clutter.wall;
    style.x0 = w.x0; style.y0 = w.y0; style.x1 = w.x1; style.y1 = w.y1;
    w = style;
  }
}

Pose2 sim_floor_pose(const SimFloorDraw& d, const Pose2& pose, SimRng& rng) {
  if (!d.clutter.hallway) return pose;
  const double axis = std::round(pose.theta / (0.5 * kPi)) * 0.5 * kPi;
  return {pose.x, pose.y, wrap_angle(axis + deg2rad(rng.uni(-20, 20)))};
}

namespace {

// A strip along the grid line nearest to c (world) along axis x (or y), its near edge `gap`
// beside the line on a random side.
SimStrip strip_beside(const SimScene& sc, Vec2 c, bool along_x, double gap, double width, double len, Rng& r) {
  SimStrip s;
  const double off = r.sign() * (gap + 0.5 * width);
  if (along_x) {
    const double y = sim_line_near(c.y, sc.grid.origin_y, sc.grid.period_y) + off;
    s.x0 = c.x - 0.5 * len; s.x1 = c.x + 0.5 * len; s.y0 = s.y1 = y;
  } else {
    const double x = sim_line_near(c.x, sc.grid.origin_x, sc.grid.period_x) + off;
    s.y0 = c.y - 0.5 * len; s.y1 = c.y + 0.5 * len; s.x0 = s.x1 = x;
  }
  s.width = width;
  return s;
}
void strip_look(SimStrip& s, const std::string& kind, Rng& r) {
  s.kind = kind == "mixed" ? (r.chance(0.5) ? "metal" : "wood") : kind;
  s.brightness = s.kind == "metal" ? r.uni(0.65, 0.9) : r.uni(0.3, 0.5);
}

}  // namespace

void sim_add_floor_clutter(SimScene& sc, const SimFloorDraw& d, const Pose2& pose, SimRng& r) {
  const SimFloorClutter& c = d.clutter;
  const double axis = std::round(pose.theta / (0.5 * kPi)) * 0.5 * kPi;
  const bool axis_x = std::abs(std::cos(axis)) > 0.5;
  if (c.hallway) {
    // The robot 0.4-1.5 m from each wall; the walls along the grid axis nearest the heading.
    const double w = std::clamp(c.hall_width, 0.8, 3.0);
    const double left = r.uni(std::max(0.4, w - 1.5), std::min(1.5, w - 0.4));
    const Pose2 hall{pose.x, pose.y, axis};
    for (const double side : {left, left - w}) {
      const double tilt = deg2rad(r.uni(-0.3, 0.3));
      const Vec2 a = hall.apply({-4.0, side}), b = hall.apply({10.0, side + 14.0 * std::tan(tilt)});
      SimWall wall = c.wall;
      wall.x0 = a.x; wall.y0 = a.y; wall.x1 = b.x; wall.y1 = b.y;
      sc.walls.push_back(wall);
    }
  }
  for (int k = 0; k < c.strips; ++k) {
    const Vec2 at = pose.apply({r.uni(1.0, 2.5), r.uni(-0.6, 0.6)});
    const bool along_x = r.chance(0.5);
    SimStrip s = strip_beside(sc, at, along_x, r.uni(c.strip_gap_min, c.strip_gap_max), r.uni(0.02, 0.08),
                              r.uni(1.5, 3.0), r);
    strip_look(s, c.strip_kind, r);
    sc.strips.push_back(s);
  }
  if (c.threshold) {  // across the heading: along the grid axis perpendicular to it
    const Vec2 at = pose.apply({r.uni(1.0, 2.2), 0.0});
    SimStrip s = strip_beside(sc, at, !axis_x, r.uni(c.strip_gap_min, c.strip_gap_max), r.uni(0.06, 0.12),
                              c.hallway ? c.hall_width : 1.6, r);
    strip_look(s, c.strip_kind, r);
    sc.strips.push_back(s);
  }
  for (int k = 0; k < c.tapes; ++k) sc.strips.push_back(sim_tape_strip(sc, pose, r, r.chance(0.5)));
  if (c.stains > 0 || c.streaks > 0) sim_add_dirt(sc, r, {pose}, c.stains, c.streaks, c.hallway ? 0.6 : 1.0);
}

}  // namespace tileloc
