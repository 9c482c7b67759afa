#include "tileloc/sim/run.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>

#include <time.h>

#include "tileloc/calib/table.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/sim/families.hpp"
#include "tileloc/sim/render.hpp"
#include "tileloc/sim/rng.hpp"

namespace fs = std::filesystem;

namespace tileloc {

namespace {

using Rng = SimRng;

std::uint64_t name_hash(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}

struct FramePlan {
  double t = 0;  // true capture time (centre of the exposure)
  Pose2 truth;
  std::optional<Pose2> prior;
  int scene = 0;
  Json sim = Json::object();
  double v = 0, w = 0;  // forward speed / yaw rate during the exposure (when no trajectory)
};

struct Plan {
  std::vector<SimScene> scenes;
  std::vector<FramePlan> frames;
  std::optional<SimTrajectory> traj;
  bool stationary_odom = false;  // odometry of a robot standing still
  bool calib = false;
  Pose2 nominal;
  double rate = 1;
};

// ---------------------------------------------------------------- clutter helpers

// Wooden strips parallel to a grid axis, offset from the lines by a fraction of the period.
void add_wood(SimScene& sc, const Pose2& pose, Rng& rng, bool along_x, int count) {
  const Vec2 c = pose.apply({2.0, 0.0});
  for (int k = 0; k < count; ++k) {
    SimStrip s;
    s.kind = "wood";
    s.width = rng.uni(0.06, 0.10);
    s.brightness = rng.uni(0.38, 0.5);
    const double len = rng.uni(2.4, 3.2), frac = rng.uni(0.25, 0.75);
    if (along_x) {
      const double y = sim_line_near(c.y, sc.grid.origin_y, sc.grid.period_y) + (k - count / 2 + frac) * sc.grid.period_y * 1.5;
      s.x0 = c.x - 0.5 * len; s.x1 = c.x + 0.5 * len; s.y0 = s.y1 = y;
    } else {
      const double x = sim_line_near(c.x, sc.grid.origin_x, sc.grid.period_x) + (k - count / 2 + frac) * sc.grid.period_x * 1.5;
      s.y0 = c.y - 0.5 * len; s.y1 = c.y + 0.5 * len; s.x0 = s.x1 = x;
    }
    sc.strips.push_back(s);
  }
}

SimTarp tarp_near(const Pose2& pose, Rng& rng, double cx, double cy, double sx, double sy, double jitter) {
  SimTarp t;
  const double rot = rng.uni(-0.5, 0.5);
  const Pose2 tp = pose.compose({cx + rng.uni(-jitter, jitter), cy + rng.uni(-jitter, jitter), rot});
  const double hx = 0.5 * sx, hy = 0.5 * sy;
  for (Vec2 q : {Vec2{-hx, -hy}, Vec2{hx, -hy}, Vec2{hx, hy}, Vec2{-hx, hy}})
    t.corners.push_back(tp.apply({q.x + rng.uni(-jitter, jitter), q.y + rng.uni(-jitter, jitter)}));
  t.brightness = rng.uni(0.22, 0.35);
  t.wrinkle = rng.uni(0.06, 0.14);
  t.seed = rng.next();
  return t;
}

// A wall along a grid axis beside the robot, its foot slightly rotated and off the grid.
SimWall wall_beside(const Pose2& pose, Rng& rng) {
  const double side = rng.chance(0.5) ? 1.0 : -1.0;
  // Align with the world axis nearest to the robot's heading.
  const double axis = std::round(pose.theta / (0.5 * kPi)) * 0.5 * kPi;
  const double ang = axis + deg2rad(rng.uni(0.3, 1.0)) * (rng.chance(0.5) ? 1 : -1);
  const Vec2 foot = pose.apply({1.5, side * rng.uni(0.8, 1.4)});
  SimWall w;
  const double c = std::cos(ang), s = std::sin(ang);
  w.x0 = foot.x - 4 * c; w.y0 = foot.y - 4 * s;
  w.x1 = foot.x + 6 * c; w.y1 = foot.y + 6 * s;
  w.base_height = rng.uni(0.08, 0.15);
  w.brightness = rng.uni(0.5, 0.75);
  return w;
}

Pose2 random_pose(Rng& rng) { return {rng.uni(0.0, 30.0), rng.uni(0.0, 30.0), rng.uni(-kPi, kPi)}; }

Pose2 make_prior(const Pose2& truth, Rng& rng) {
  auto clip = [](double v, double m) { return std::clamp(v, -m, m); };
  return {truth.x + clip(0.03 * rng.normal(), 0.08), truth.y + clip(0.03 * rng.normal(), 0.08),
          wrap_angle(truth.theta + clip(deg2rad(0.4) * rng.normal(), deg2rad(1.0)))};
}

// ---------------------------------------------------------------- presets

const std::vector<std::pair<std::string, std::string>> kPresets = {
    {"loop", "hallway rectangle loop of ~48 m with smooth turns, walls, mild dirt and streaks"},
    {"straight", "straight 6 m run on a clean floor with a little dirt"},
    {"static", "robot standing still: control, wood strips along x, along y, shaken tarp"},
    {"noise", "random poses with priors, sensor noise increasing over the frames"},
    {"distracters", "random poses with priors, each with random clutter (tape, wood, tarp, dirt, walls)"},
    {"blur", "random poses with priors, driving 0.2-2 m/s during the exposure"},
    {"calib", "calibration snapshots at a nominal pose with 1 cm tape squares on the corners, plus picks"},
    {"metric", "random poses with priors on 30 cm metric tiles"},
    {"poses", "random poses with priors, the scene's floor and sensor unchanged (for --floor)"},
};

bool is_preset(const std::string& p) {
  for (const auto& kv : kPresets)
    if (kv.first == p) return true;
  return false;
}

std::vector<PathPiece> loop_path() {
  const double R = 1.2, tr = 0.8;
  std::vector<PathPiece> path;
  const double legs[4] = {13.0, 6.2, 13.0, 6.2};
  for (double L : legs) {
    path.push_back({L, 0, 0});
    for (const auto& p : smooth_turn(0.5 * kPi, R, tr)) path.push_back(p);
  }
  return path;
}

const Pose2 kLoopStart{0.5, 0.7, 0.0};

void add_loop_walls(SimScene& sc, const SimTrajectory& tr, Rng& rng) {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const auto& p : tr.poses()) {
    x0 = std::min(x0, p.x); y0 = std::min(y0, p.y); x1 = std::max(x1, p.x); y1 = std::max(y1, p.y);
  }
  const double hw_in = 1.13, hw_out = 1.21;
  auto rect = [&](double a0, double b0, double a1, double b1) {
    const Vec2 c[4] = {{a0, b0}, {a1, b0}, {a1, b1}, {a0, b1}};
    for (int i = 0; i < 4; ++i) {
      SimWall w;
      const Vec2 p = c[i], q = c[(i + 1) % 4];
      // Rotate the foot line by a few tenths of a degree about its middle.
      const double ang = deg2rad(rng.uni(0.2, 0.6)) * (rng.chance(0.5) ? 1 : -1);
      const double mx = 0.5 * (p.x + q.x), my = 0.5 * (p.y + q.y);
      const double ca = std::cos(ang), sa = std::sin(ang);
      auto rot = [&](Vec2 v) { return Vec2{mx + ca * (v.x - mx) - sa * (v.y - my), my + sa * (v.x - mx) + ca * (v.y - my)}; };
      const Vec2 rp = rot(p), rq = rot(q);
      w.x0 = rp.x; w.y0 = rp.y; w.x1 = rq.x; w.y1 = rq.y;
      w.base_height = 0.10;
      w.brightness = rng.uni(0.55, 0.7);
      sc.walls.push_back(w);
    }
  };
  rect(x0 + hw_in, y0 + hw_in, x1 - hw_in, y1 - hw_in);
  rect(x0 - hw_out, y0 - hw_out, x1 + hw_out, y1 + hw_out);
}

}  // namespace

std::vector<std::pair<std::string, std::string>> sim_presets() { return kPresets; }

std::string sim_scene_path(const std::string& name) {
  if (fs::exists(name) || name.find('/') != std::string::npos) return name;
  const std::string file = name.size() > 5 && name.substr(name.size() - 5) == ".json" ? name : name + ".json";
  try {
    return share_file("scenes/" + file);
  } catch (const IoError&) {
    throw IoError("cannot open scene '" + name + "': no such file, and no share/tileloc/scenes/" + file);
  }
}

SimScene sim_preset_scene(const std::string& preset, std::uint64_t seed) {
  if (!is_preset(preset)) throw UsageError("unknown preset '" + preset + "' (see tilesim --list-presets)");
  SimScene sc;
  sc.floor.seed = sim_hash(seed, 0xF100Bu);
  Rng rng(sim_hash(seed, name_hash(preset)));
  if (preset == "metric") {
    sc.grid.period_x = sc.grid.period_y = 0.30;
  }
  if (preset == "loop") {
    const SimTrajectory tr = make_path_trajectory(kLoopStart, loop_path(), 0.5, 0.5);
    std::vector<Pose2> along;
    for (size_t i = 0; i < tr.size(); i += 50) along.push_back(tr.poses()[i]);
    sim_add_dirt(sc, rng, along, 70, 35, 1.0);
    add_loop_walls(sc, tr, rng);
  } else if (preset == "straight") {
    std::vector<Pose2> along;
    for (int i = 0; i < 60; ++i) along.push_back({0.5 + 0.1 * i, 0.7, 0.0});
    sim_add_dirt(sc, rng, along, 8, 3, 1.0);
  } else if (preset == "calib") {
    sc.floor.speckle_amplitude *= 0.8;
  }
  return sc;
}

namespace {

Plan make_plan(const SimOptions& opt, const SimScene& base) {
  Plan pl;
  const std::string& pr = opt.preset;
  Rng rng(sim_hash(opt.seed, name_hash(pr) ^ 0x91A7u));
  auto nframes = [&](int def) { return opt.frames >= 0 ? opt.frames : def; };
  pl.scenes.push_back(base);

  if (!opt.trajectory_file.empty() || pr == "loop" || pr == "straight") {
    pl.rate = opt.rate > 0 ? opt.rate : (pr == "straight" ? 5.0 : 2.0);
    const double speed = opt.speed > 0 ? opt.speed : 0.5;
    if (!opt.trajectory_file.empty())
      pl.traj = SimTrajectory::load(opt.trajectory_file);
    else if (pr == "loop")
      pl.traj = make_path_trajectory(kLoopStart, loop_path(), speed, 0.5);
    else
      pl.traj = make_path_trajectory({0.5, 0.7, 0.0}, {{6.0, 0, 0}}, speed, 0.5);
    const double T = pl.traj->t_end() - pl.traj->t_begin();
    const int nmax = static_cast<int>(std::floor(T * pl.rate + 1e-9)) + 1;
    const int n = std::min(nframes(nmax), nmax);
    for (int i = 0; i < n; ++i) {
      FramePlan f;
      f.t = pl.traj->t_begin() + i / pl.rate;
      f.truth = pl.traj->pose_at(f.t);
      pl.frames.push_back(f);
    }
    return pl;
  }
  pl.rate = opt.rate > 0 ? opt.rate : 1.0;

  if (pr == "static") {
    // Station 0 is the preset's pose; further stations (--stations) stand at random poses, each
    // with its block of frames through the four variants, so that the errors of a static run
    // are more than one pose's.
    const int n = nframes(20);
    const int stations = std::max(1, std::min(opt.stations, std::max(n, 1)));
    std::vector<Pose2> poses{Pose2{3.21, 2.13, deg2rad(11.0)}};
    Rng rs(sim_hash(opt.seed, 0x57A710u));
    while (static_cast<int>(poses.size()) < stations) poses.push_back(random_pose(rs));
    const char* variants[4] = {"control", "wood_x", "wood_y", "tarp"};
    for (int k = 0; k < stations; ++k) {
      const Pose2& pose = poses[static_cast<size_t>(k)];
      const int first = k * n / stations, end = (k + 1) * n / stations, nb = end - first;
      SimScene wx = base, wy = base;
      Rng r2(sim_hash(opt.seed, 0x57A7u) + static_cast<std::uint64_t>(k));
      add_wood(wx, pose, r2, true, 2);
      add_wood(wy, pose, r2, false, 2);
      const int scene_wx = static_cast<int>(pl.scenes.size());
      pl.scenes.push_back(wx);
      pl.scenes.push_back(wy);
      for (int i = first; i < end; ++i) {
        FramePlan f;
        f.t = i / pl.rate;
        f.truth = pose;
        f.prior = make_prior(pose, rng);
        const int var = std::min(3, (i - first) * 4 / std::max(nb, 1));
        f.sim["variant"] = variants[var];
        if (stations > 1) f.sim["station"] = k;
        if (var == 0) {
          f.scene = 0;  // the base scene
        } else if (var < 3) {
          f.scene = scene_wx + var - 1;
        } else {  // a tarp, shaken between frames
          SimScene t = base;
          Rng r3(sim_hash(opt.seed, 0x7A49u) + static_cast<std::uint64_t>(k));
          SimTarp tarp = tarp_near(pose, r3, 2.1, 0.45, 1.5, 1.1, 0.0);
          Rng r4(sim_hash(opt.seed, 0x5A4Eu + static_cast<std::uint64_t>(i)));
          for (auto& c : tarp.corners) { c.x += r4.uni(-0.04, 0.04); c.y += r4.uni(-0.04, 0.04); }
          tarp.seed = r4.next();
          t.tarps.push_back(tarp);
          pl.scenes.push_back(t);
          f.scene = static_cast<int>(pl.scenes.size()) - 1;
        }
        pl.frames.push_back(f);
      }
    }
    // a robot carried between stations: its odometry saw nothing of it, so there is none
    pl.stationary_odom = stations == 1;
    return pl;
  }
  if (pr == "noise" || pr == "metric" || pr == "blur" || pr == "distracters" || pr == "poses") {
    const int n = nframes(pr == "blur" ? 10 : (pr == "distracters" ? 24 : 20));
    for (int i = 0; i < n; ++i) {
      FramePlan f;
      f.t = i / pl.rate;
      f.truth = random_pose(rng);
      f.prior = make_prior(f.truth, rng);
      const double a = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
      if (pr == "noise") {
        SimScene s = base;
        s.sensor.read_noise = 0.5 + a * 11.5;
        s.sensor.shot_noise = 0.2 + a * 1.8;
        pl.scenes.push_back(s);
        f.scene = static_cast<int>(pl.scenes.size()) - 1;
      } else if (pr == "blur") {
        f.v = 0.2 + a * 1.8;
        f.w = rng.uni(-0.2, 0.2);
        f.sim["speed"] = f.v;
        f.sim["yaw_rate"] = f.w;
      } else if (pr == "distracters") {
        SimScene s = base;
        Rng r(sim_hash(opt.seed, 0xD157u + static_cast<std::uint64_t>(i)));
        bool any = false;
        while (!any) {
          if (r.chance(0.4)) { s.strips.push_back(sim_tape_strip(s, f.truth, r, false)); any = true; }
          if (r.chance(0.4)) { s.strips.push_back(sim_tape_strip(s, f.truth, r, true)); any = true; }
          if (r.chance(0.35)) { add_wood(s, f.truth, r, r.chance(0.5), 1 + static_cast<int>(r.uni() * 2)); any = true; }
          if (r.chance(0.25)) { s.tarps.push_back(tarp_near(f.truth, r, r.uni(1.5, 2.8), r.uni(-0.8, 0.8), r.uni(0.6, 1.4), r.uni(0.5, 1.2), 0.03)); any = true; }
          if (r.chance(0.4)) { sim_add_dirt(s, r, {f.truth}, 6, 0, 1.0); any = true; }
          if (r.chance(0.4)) { sim_add_dirt(s, r, {f.truth}, 0, 3, 1.0); any = true; }
          if (r.chance(0.3)) { s.walls.push_back(wall_beside(f.truth, r)); any = true; }
        }
        pl.scenes.push_back(s);
        f.scene = static_cast<int>(pl.scenes.size()) - 1;
      }
      pl.frames.push_back(f);
    }
    return pl;
  }
  if (pr == "calib") {
    const int n = opt.snapshots > 0 ? opt.snapshots : nframes(10);
    pl.calib = true;
    pl.nominal = Pose2{0.0, 0.0, 0.0};
    SimScene s = base;
    const TileGrid& g = s.grid;
    // Tape squares on every corner in the camera's reach.
    const long i0 = std::lround((-0.5 - g.origin_x) / g.period_x), j0 = std::lround((-4.5 - g.origin_y) / g.period_y);
    for (long i = i0; g.origin_x + i * g.period_x < 7.0; ++i)
      for (long j = j0; g.origin_y + j * g.period_y < 4.5; ++j)
        s.marks.push_back({g.origin_x + i * g.period_x, g.origin_y + j * g.period_y, 0.01, 0.06});
    pl.scenes[0] = s;
    for (int i = 0; i < n; ++i) {
      FramePlan f;
      f.t = i / pl.rate;
      const double ex = rng.normal(), ey = rng.normal(), et = rng.normal();
      f.truth = pl.nominal.compose({opt.park_error * ex, opt.park_error * ey, opt.park_angle_error * et});
      f.prior = pl.nominal;
      f.sim["snapshot"] = i;
      pl.frames.push_back(f);
    }
    return pl;
  }
  throw UsageError("unknown preset '" + pr + "'");
}

// The floor family's clutter: along the path once (a moving robot sees the same floor again), or
// around each random pose, seeded by the pose (frames at one pose see the same clutter). Hallway
// families turn a random pose's heading towards a grid axis, keeping its prior's error.
void add_floor_clutter(Plan& pl, const SimFloorDraw& d, const SimOptions& opt) {
  if (pl.calib) return;
  if (pl.traj) {
    SimFloorDraw along = d;
    along.clutter.hallway = d.clutter.hallway && pl.scenes[0].walls.empty();
    SimRng r(sim_hash(opt.seed, 0xC1A7u));
    double last = -1e9;
    // Every 3 m of the path.
    double dist = 0;
    Pose2 prev = pl.traj->poses().front();
    for (size_t i = 0; i < pl.traj->size(); ++i) {
      const Pose2& p = pl.traj->poses()[i];
      dist += std::hypot(p.x - prev.x, p.y - prev.y);
      prev = p;
      if (i > 0 && dist - last < 3.0) continue;
      last = dist;
      sim_add_floor_clutter(pl.scenes[0], along, p, r);
      along.clutter.hallway = false;  // one pair of walls along a straight path
    }
    return;
  }
  for (FramePlan& f : pl.frames) {
    SimRng r(sim_hash(opt.seed, sim_hash(std::bit_cast<std::uint64_t>(f.truth.x), std::bit_cast<std::uint64_t>(f.truth.y))));
    const Pose2 turned = sim_floor_pose(d, f.truth, r);
    if (f.prior) f.prior = turned.compose(f.truth.inverse().compose(*f.prior));
    f.truth = turned;
    SimScene s = pl.scenes[static_cast<size_t>(f.scene)];
    sim_add_floor_clutter(s, d, f.truth, r);
    pl.scenes.push_back(std::move(s));
    f.scene = static_cast<int>(pl.scenes.size()) - 1;
  }
}

Json pose_json(const Pose2& p) { return Json{{"x", p.x}, {"y", p.y}, {"theta", p.theta}}; }

// CPU time of the calling thread (the machine may be shared: wall time says little).
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string frame_name(int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frames/%06d.pgm", i);
  return buf;
}

}  // namespace

SimSummary simulate_run(const SimOptions& opt, const fs::path& out_dir) {
  if (!is_preset(opt.preset)) throw UsageError("unknown preset '" + opt.preset + "' (see tilesim --list-presets)");
  if (opt.frames < -1) throw UsageError("--frames must be >= 0");
  if (opt.rate < 0) throw UsageError("--rate must be positive");
  if (opt.leds < 0 || opt.leds > 48) throw UsageError("--leds must be 0..48");
  if (opt.stations < 1) throw UsageError("--stations must be >= 1");
  if (opt.stations > 1 && opt.preset != "static") throw UsageError("--stations: only for the static preset");
  if (opt.park_error < 0 || opt.park_angle_error < 0 || opt.pick_noise < 0)
    throw UsageError("--park-error, --park-angle-error and --pick-noise must be >= 0");
  const auto t_start = std::chrono::steady_clock::now();

  SimScene base = opt.scene_file.empty() ? sim_preset_scene(opt.preset, opt.seed) : SimScene::load(sim_scene_path(opt.scene_file));
  if (opt.grid) base.grid = *opt.grid;
  if (opt.preset == "metric" && !opt.grid && opt.scene_file.empty()) base.grid.period_x = base.grid.period_y = 0.30;
  if (opt.leds > 0) base.leds.count = opt.leds;
  std::optional<SimFloorDraw> floor;
  if (!opt.floor.empty()) {
    floor = sim_draw_floor(opt.floor, opt.seed);
    if (!opt.camera_mount.empty()) {
      floor->camera = sim_mount_camera(opt.camera_mount, opt.seed);
      floor->mount = opt.camera_mount;
    }
    sim_apply_floor(base, *floor, opt.grid.has_value());
  } else if (!opt.camera_mount.empty()) {
    base.camera = sim_mount_camera(opt.camera_mount, opt.seed);
  }

  Plan pl = make_plan(opt, base);
  if (floor) add_floor_clutter(pl, *floor, opt);
  const int n = static_cast<int>(pl.frames.size());

  std::error_code ec;
  fs::create_directories(out_dir / "frames", ec);
  if (ec) throw IoError("cannot create " + (out_dir / "frames").string() + ": " + ec.message());

  // Odometry.
  std::vector<SimOdomSample> odom;
  if (pl.traj && n > 0) {
    odom = simulate_odometry(*pl.traj, opt.odometry);
    const double t_last = pl.frames.back().t;
    while (!odom.empty() && odom.back().t > t_last + 0.5 / opt.odometry.rate) odom.pop_back();
  } else if (pl.stationary_odom && n > 0) {
    const double dt = 1.0 / opt.odometry.rate;
    for (long k = 0; k * dt <= pl.frames.back().t + 1e-9; ++k)
      odom.push_back({k * dt, pl.frames[0].truth, pl.frames[0].truth});
  }

  // Render the frames in parallel; each frame depends only on its index.
  const SimRenderer renderer(base.camera, base.supersample);
  int threads = opt.threads > 0 ? opt.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::max(1, std::min(threads, std::max(n, 1)));
  std::atomic<int> next{0};
  std::atomic<long long> cpu_us{0};
  std::vector<int> blur_samples(n, 1);
  std::vector<SimRenderStats> stats(n);
  std::mutex err_mu;
  std::exception_ptr err;
  Progress progress("rendering", n);
  std::mutex prog_mu;
  auto worker = [&] {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= n) return;
      try {
        const double t0 = thread_cpu_s();
        const FramePlan& f = pl.frames[i];
        const SimScene& sc = pl.scenes[f.scene];
        const double e = sc.sensor.exposure_time;
        auto pose_at = [&](double t) -> Pose2 {
          if (pl.traj) return pl.traj->pose_at(t);
          const double tau = t - f.t;
          return f.truth.compose({f.v * tau, 0.0, f.w * tau});
        };
        int K = sc.sensor.blur_samples;
        if (K <= 0) {
          const Pose2 a = pose_at(f.t - 0.5 * e), b = pose_at(f.t + 0.5 * e);
          const double motion = std::hypot(b.x - a.x, b.y - a.y) + 2.5 * std::abs(angle_diff(b.theta, a.theta));
          K = std::clamp(static_cast<int>(std::ceil(motion / 0.0015)), 1, 64);
        }
        std::vector<Pose2> poses;
        if (K == 1) poses.push_back(f.truth);
        else
          for (int k = 0; k < K; ++k) poses.push_back(pose_at(f.t + e * ((k + 0.5) / K - 0.5)));
        blur_samples[i] = K;
        SimRenderOptions ro;
        ro.bayer = opt.bayer;
        ro.noise = opt.noise;
        ro.noise_seed = sim_hash(opt.seed, 0xF4A3Eu + static_cast<std::uint64_t>(i));
        ro.capture_time = f.t;
        const cv::Mat img = renderer.render(sc, poses, ro, &stats[i]);
        cpu_us += static_cast<long long>(1e6 * (thread_cpu_s() - t0));
        write_image(out_dir / frame_name(i), img);
        std::lock_guard<std::mutex> lk(prog_mu);
        progress.step();
      } catch (...) {
        std::lock_guard<std::mutex> lk(err_mu);
        if (!err) err = std::current_exception();
        next = n;
        return;
      }
    }
  };
  const auto t_render = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  if (err) std::rethrow_exception(err);
  const double render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_render).count();

  // Records.
  const char* pixel = opt.bayer ? "bayer_rggb8" : "gray8";
  {
    RecordOutput out((out_dir / "frames.jsonl").string());
    for (int i = 0; i < n; ++i) {
      const FramePlan& f = pl.frames[i];
      const SimScene& sc = pl.scenes[f.scene];
      Json r;
      r["version"] = kRecordVersion;
      r["frame"] = i;
      r["t"] = f.t + opt.latency;
      r["image"] = frame_name(i);
      r["pixel"] = pixel;
      if (f.prior) r["prior"] = pose_json(*f.prior);
      Json sim;
      sim["preset"] = opt.preset;
      if (floor) sim["floor"] = floor->family;
      sim["noise"] = {{"read", opt.noise ? sc.sensor.read_noise : 0.0}, {"shot", opt.noise ? sc.sensor.shot_noise : 0.0}};
      sim["clutter"] = sc.clutter();
      sim["visible"] = stats[i].to_json();
      sim["blur_samples"] = blur_samples[i];
      for (auto it = f.sim.begin(); it != f.sim.end(); ++it) sim[it.key()] = it.value();
      r["sim"] = sim;
      out.write(r);
    }
    out.commit();
  }
  {
    RecordOutput out((out_dir / "odom.jsonl").string());
    for (const auto& o : odom) {
      Json r;
      r["version"] = kRecordVersion;
      r["t"] = o.t;
      r["x"] = o.odom.x;
      r["y"] = o.odom.y;
      r["theta"] = o.odom.theta;
      out.write(r);
    }
    out.commit();
  }
  {
    RecordOutput out((out_dir / "truth.jsonl").string());
    size_t k = 0;
    auto write_odom = [&](const SimOdomSample& o) {
      Json r;
      r["version"] = kRecordVersion;
      r["kind"] = "odom";
      r["t"] = o.t;
      r["x"] = o.truth.x;
      r["y"] = o.truth.y;
      r["theta"] = o.truth.theta;
      out.write(r);
    };
    for (int i = 0; i < n; ++i) {
      const FramePlan& f = pl.frames[i];
      while (k < odom.size() && odom[k].t <= f.t + 1e-12) write_odom(odom[k++]);
      Json r;
      r["version"] = kRecordVersion;
      r["kind"] = "frame";
      r["frame"] = i;
      r["t"] = f.t;
      r["x"] = f.truth.x;
      r["y"] = f.truth.y;
      r["theta"] = f.truth.theta;
      out.write(r);
    }
    while (k < odom.size()) write_odom(odom[k++]);
    out.commit();
  }
  // A family's clutter along a path is in the scene every frame renders (the base stays the
  // preset's scene otherwise, as before).
  write_json_file(out_dir / "scene.json", (floor && pl.traj ? pl.scenes[0] : base).to_json());
  if (pl.scenes.size() > 1) {
    RecordOutput out((out_dir / "scenes.jsonl").string());
    for (int i = 0; i < n; ++i) {
      Json r;
      r["version"] = kRecordVersion;
      r["frame"] = i;
      r["scene"] = pl.scenes[pl.frames[i].scene].to_json();
      out.write(r);
    }
    out.commit();
  }
  write_json_file(out_dir / "camera.json", base.camera.to_json());
  if (opt.calib_exact) CalibTable::from_camera(base.camera, PlanGeometry{}).save(out_dir / "calib-exact.json");

  SimSummary sum;
  sum.frames = n;
  sum.odom_samples = static_cast<long>(odom.size());

  if (base.leds.count > 0) {
    Json leds = Json::array();
    for (int i = 0; i < base.leds.count; ++i) {
      const Vec2 p{base.leds.x, base.leds.y - i * base.leds.spacing};
      cv::Point2d uv(-1, -1);
      const bool vis = base.camera.floor_to_pixel(p, uv);
      Json l{{"bit", i}, {"x", p.x}, {"y", p.y}, {"visible", vis}};
      if (vis) { l["u"] = uv.x; l["v"] = uv.y; }
      leds.push_back(l);
    }
    write_json_file(out_dir / "leds.json",
                    Json{{"version", kRecordVersion}, {"count", base.leds.count}, {"order", "lsb_first"},
                         {"period", base.leds.period}, {"latency", opt.latency},
                         {"exposure_time", base.sensor.exposure_time}, {"leds", leds}});
  }

  if (pl.calib) {
    RecordOutput picks((out_dir / "picks.jsonl").string());
    RecordOutput truth((out_dir / "picks-truth.jsonl").string());
    Rng rng(sim_hash(opt.seed, 0x91C5u));
    const SimScene& s = pl.scenes[0];
    for (int i = 0; i < n; ++i) {
      const FramePlan& f = pl.frames[i];
      const Pose2 inv_true = f.truth.inverse(), inv_nom = pl.nominal.inverse();
      for (const SimMark& m : s.marks) {
        const Vec2 nom = inv_nom.apply({m.x, m.y});
        if (nom.x < 0.3 || nom.x > 3.8 || std::abs(nom.y) > 1.8) continue;
        const Vec2 tr = inv_true.apply({m.x, m.y});
        cv::Point2d uv;
        if (!base.camera.floor_to_pixel(tr, uv, -6.0)) continue;
        Json t;
        t["version"] = kRecordVersion;
        t["snapshot"] = frame_name(i);
        t["u"] = uv.x;
        t["v"] = uv.y;
        t["x"] = tr.x;
        t["y"] = tr.y;
        truth.write(t);
        Json p;
        p["version"] = kRecordVersion;
        p["snapshot"] = frame_name(i);
        p["u"] = uv.x + opt.pick_noise * rng.normal();
        p["v"] = uv.y + opt.pick_noise * rng.normal();
        p["x"] = nom.x;
        p["y"] = nom.y;
        picks.write(p);
        ++sum.picks;
      }
    }
    picks.commit();
    truth.commit();
  }

  Json run;
  run["version"] = kRecordVersion;
  run["tool"] = "tilesim";
  run["preset"] = opt.preset;
  run["seed"] = opt.seed;
  run["frames"] = n;
  run["rate"] = pl.rate;
  run["pixel"] = pixel;
  run["latency"] = opt.latency;
  run["grid"] = {{"period_x", base.grid.period_x}, {"period_y", base.grid.period_y},
                 {"origin_x", base.grid.origin_x}, {"origin_y", base.grid.origin_y}};
  const SimOdometryParams& op = opt.odometry;
  run["odometry"] = {{"rate", op.rate}, {"wheel_radius", op.wheel_radius}, {"wheelbase", op.wheelbase},
                     {"ticks_per_rev", op.ticks_per_rev}, {"radius_error_left", op.radius_error_left},
                     {"radius_error_right", op.radius_error_right}, {"wheelbase_error", op.wheelbase_error},
                     {"samples", sum.odom_samples}};
  if (pl.calib)
    run["calib"] = {{"nominal", pose_json(pl.nominal)}, {"pick_noise", opt.pick_noise}, {"park_error", opt.park_error},
                    {"park_angle_error", opt.park_angle_error}, {"picks", sum.picks}};
  if (floor) run["floor"] = floor->to_json();
  else if (!opt.camera_mount.empty()) run["camera_mount"] = opt.camera_mount;
  write_json_file(out_dir / "run.json", run);

  sum.render_ms_per_frame = n > 0 ? 1e3 * render_s / n : 0;
  sum.cpu_ms_per_frame = n > 0 ? 1e-3 * static_cast<double>(cpu_us.load()) / n : 0;
  sum.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return sum;
}

}  // namespace tileloc
