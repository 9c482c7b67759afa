// tilesim: renders synthetic recorded runs (frames, odometry, ground truth) of a robot looking at
// a tiled floor. See man/tilesim.1.
#include <cstdio>
#include <iostream>

#include "tileloc/tool/cli.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/sim/families.hpp"
#include "tileloc/sim/run.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Render a synthetic recorded run of a robot on a tiled floor, with ground truth", "tilesim"};
  tileloc::CommonOptions common;
  tileloc::add_logging_options(app, common);
  tileloc::SimOptions opt;
  std::string out;
  bool print_scene = false;
  bool list = false, gray = false, no_calib = false, no_noise = false, exact_odom = false;
  tileloc::TileGrid grid;
  bool list_floors = false;
  app.add_option("--preset", opt.preset, "Preset: loop, straight, static, noise, distracters, blur, calib, metric, poses")
      ->type_name("NAME");
  app.add_option("-o,--out", out, "Run directory to write (created if missing)")->type_name("DIR");
  app.add_flag("--list-presets", list, "List the presets and exit");
  app.add_option("--floor", opt.floor,
                 "Floor family (see --list-floors): its floor, walls, clutter and camera, drawn from its ranges "
                 "with --seed; random: every parameter drawn")
      ->type_name("NAME");
  app.add_option("--camera-mount", opt.camera_mount,
                 "Camera mount and lens (see --list-floors), replacing the family's or the preset's camera")
      ->type_name("NAME");
  app.add_flag("--list-floors", list_floors, "List the floor families and camera mounts and exit");
  app.add_flag("--print-scene", print_scene, "Print the preset's scene description (JSON) on stdout and exit");
  app.add_option("--frames", opt.frames, "Number of frames (default: the preset's)")
      ->type_name("N")
      ->check(tileloc::in_range({0, 1e6}));
  app.add_option("--seed", opt.seed, "Seed of the scene clutter, poses and noise (default 1)")->type_name("N");
  app.add_option("--rate", opt.rate, "Frames per second (default: the preset's)")
      ->type_name("HZ")
      ->check(tileloc::in_range({0.01, 1000}));
  auto* bayer = app.add_flag("--bayer", opt.bayer, "Write raw Bayer RGGB8 frames (pixel (0,0) is red)");
  app.add_flag("--gray", gray, "Write gray8 frames (the default)")->excludes(bayer);
  tileloc::add_duration_option(app, "--latency", opt.latency,
                               "Camera-to-host latency: frame t = true capture time + latency (default 0)");
  app.add_option("--leds", opt.leds, "Add a board of N timing LEDs showing the capture time in ms (default 0)")
      ->type_name("N");
  app.add_option("--scene", opt.scene_file, "Scene description (JSON) replacing the preset's scene")->type_name("FILE");
  app.add_option("--trajectory", opt.trajectory_file, "Trajectory records (t, x, y, theta) to drive instead of the preset's")
      ->type_name("FILE");
  app.add_option("--threads", opt.threads, "Rendering threads (default: all cores)")
      ->type_name("N")
      ->check(tileloc::in_range({0, 256}));
  tileloc::add_tile_options(app, grid);
  app.add_option("--speed", opt.speed, "Driving speed of the loop/straight presets in m/s (default 0.5)")
      ->type_name("M/S")
      ->check(tileloc::in_range({0.001, 10}));
  app.add_option("--stations", opt.stations,
                 "static: stand at N poses in turn, the preset's and N-1 random ones, each through the four "
                 "variants (default 1)")
      ->type_name("N");
  app.add_option("--snapshots", opt.snapshots, "calib: number of snapshots (default 10)")
      ->type_name("N")
      ->check(tileloc::in_range({1, 1000}));
  app.add_option("--pick-noise", opt.pick_noise, "calib: pick noise in pixels, std dev per axis (default 0.3)")
      ->type_name("PX");
  tileloc::add_length_option(app, "--park-error", opt.park_error,
                             "calib: parking position error, std dev per axis (default 8mm)");
  tileloc::add_angle_option(app, "--park-angle-error", opt.park_angle_error,
                            "calib: parking heading error, std dev (default 0.25deg)");
  app.add_flag("--no-calib-exact", no_calib, "Do not write calib-exact.json/.bin");
  app.add_flag("--no-noise", no_noise, "Render without sensor noise");
  app.add_flag("--exact-odometry", exact_odom, "Odometry without wheel errors or quantization");

  return tileloc::run_tool(app, argc, argv, common, [&] {
    if (list) {
      std::string text;
      for (const auto& [name, desc] : tileloc::sim_presets()) text += name + "\t" + desc + "\n";
      tileloc::write_stdout(text);
      return;
    }
    if (list_floors) {
      std::string text;
      for (const auto& [name, desc] : tileloc::sim_floor_families()) text += "floor\t" + name + "\t" + desc + "\n";
      for (const auto& [name, desc] : tileloc::sim_camera_mounts()) text += "mount\t" + name + "\t" + desc + "\n";
      tileloc::write_stdout(text);
      return;
    }
    if (print_scene) {
      tileloc::SimScene sc = tileloc::sim_preset_scene(opt.preset, opt.seed);
      if (app.count("--tile") || app.count("--tile-x") || app.count("--tile-y") || app.count("--grid-origin"))
        sc.grid = grid;
      if (opt.leds > 0) sc.leds.count = opt.leds;
      if (!opt.floor.empty()) {
        tileloc::SimFloorDraw d = tileloc::sim_draw_floor(opt.floor, opt.seed);
        if (!opt.camera_mount.empty()) d.camera = tileloc::sim_mount_camera(opt.camera_mount, opt.seed);
        tileloc::sim_apply_floor(sc, d, app.count("--tile") || app.count("--tile-x") || app.count("--tile-y"));
      } else if (!opt.camera_mount.empty()) {
        sc.camera = tileloc::sim_mount_camera(opt.camera_mount, opt.seed);
      }
      tileloc::write_stdout(sc.to_json().dump(2) + "\n");
      return;
    }
    if (out.empty()) throw tileloc::UsageError("--out DIR is required");
    if (app.count("--tile") || app.count("--tile-x") || app.count("--tile-y") || app.count("--grid-origin")) {
      if (!(grid.period_x > 0) || !(grid.period_y > 0)) throw tileloc::UsageError("tile periods must be positive");
      opt.grid = grid;
    }
    opt.calib_exact = !no_calib;
    opt.noise = !no_noise;
    if (exact_odom) opt.odometry = tileloc::SimOdometryParams::exact();
    const tileloc::SimSummary s = tileloc::simulate_run(opt, out);
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s: %d frames, %ld odometry samples%s, %.1f ms CPU/frame, %.1f s total",
                  out.c_str(), s.frames, s.odom_samples,
                  s.picks ? (", " + std::to_string(s.picks) + " picks").c_str() : "", s.cpu_ms_per_frame, s.wall_s);
    tileloc::log_info(buf);
  });
}
