// tilecalib: floor calibration table from picked snapshots, automatic corner picking, checks,
// and camera latency from an LED counter. See man/tilecalib.1.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "tileloc/calib/calibration.hpp"
#include "tileloc/calib/check.hpp"
#include "tileloc/calib/detect.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/calib/latency.hpp"

namespace {
bool parse_size(const std::string& s, int& w, int& h) {
  char x = 0;
  int a = 0, b = 0;
  char tail = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &a, &x, &b, &tail) != 3 || (x != 'x' && x != 'X') || a <= 0 || b <= 0 ||
      a > 20000 || b > 20000)
    return false;
  w = a;
  h = b;
  return true;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Floor calibration table from snapshots, automatic corner picking, checks, camera latency", "tilecalib"};
  app.require_subcommand(1);
  app.fallthrough();
  tileloc::CommonOptions common;
  tileloc::add_common_options(app, common);

  // ---- build
  tileloc::CalibBuildOptions bopt;
  std::string method = "model";
  CLI::App* build = app.add_subcommand("build", "Build a calibration table from picks");
  build->add_option("--picks", bopt.picks, "Picks file (JSON lines; - = stdin)")->required()->type_name("FILE");
  build->add_option("--out", bopt.out, "Calibration file to write (JSON; the table goes to the .bin beside it)")
      ->required()
      ->type_name("FILE");
  build->add_option("--method", method, "Interpolation: model (fitted camera model, default) or bilinear (thesis)")
      ->type_name("NAME");
  build->add_option_function<std::string>(
           "--image-size",
           [&](const std::string& s) {
             if (!parse_size(s, bopt.build.image_width, bopt.build.image_height))
               throw CLI::ValidationError("--image-size", "expected WxH, e.g. 640x480");
             bopt.image_size_given = true;
           },
           "Image size WxH (default: the snapshots' size)")
      ->type_name("WxH");
  build->add_option("--report", bopt.report, "Write a JSON report: per-point means and s.d., rejected picks, fit, errors")
      ->type_name("FILE");
  build->add_option("--sd-map", bopt.sd_map, "Write a heat map of the per-point standard deviations (PNG)")
      ->type_name("FILE");
  build->add_option("--truth", bopt.truth, "True camera (camera.json) or exact calibration to measure the table against")
      ->type_name("FILE");
  build->add_option("--error-map", bopt.error_map, "With --truth: write the floor->pixel error map (PNG)")
      ->type_name("FILE");
  build->add_option("--reject-sigma", bopt.group.outliers.sigma,
                    "Reject picks farther than K robust s.d. from their point's median (default 5; 0 = off)")
      ->type_name("K");
  build->add_option("--reject-min", bopt.group.outliers.min_px, "Never reject picks closer than PX to the median (default 2)")
      ->type_name("PX");
  tileloc::add_length_option(*build, "--merge-distance", bopt.group.merge_distance,
                             "Picks of floor points closer than this are one point (default 5mm)");
  tileloc::add_length_option(*build, "--extrapolate", bopt.build.extrapolate,
                             "model: extend the table this far past the outer points (default 15cm)");
  build->add_flag("--no-tangential", [&](std::int64_t) { bopt.build.fit.tangential = false; },
                  "model: do not fit tangential distortion");
  build->add_flag("--k3", bopt.build.fit.k3, "model: also fit the sixth-order radial term");
  build->add_flag("--no-check-snapshots", [&](std::int64_t) { bopt.read.check_snapshots = false; },
                  "Do not require the snapshot files to exist (image size then from --image-size)");
  build->add_flag("--no-timing", [&](std::int64_t) { bopt.timing = false; },
                  "Leave build_ms out of the report (byte-identical reruns)");
  tileloc::add_plan_options(*build, bopt.build.plan);
  tileloc::add_tile_options(*build, bopt.build.grid);

  // ---- check
  tileloc::CalibCheckOptions copt;
  CLI::App* check = app.add_subcommand("check", "Residuals of a calibration against picks; plan view of a snapshot");
  check->add_option("--calib", copt.calib, "Calibration file (JSON)")->required()->type_name("FILE");
  check->add_option("--picks", copt.picks, "Picks to check the table against")->type_name("FILE");
  check->add_option("--output", copt.output, "Residual records (default - = stdout)")->type_name("FILE");
  check->add_option("--snapshot", copt.snapshot, "Image to render through the table into the plan view")
      ->type_name("FILE");
  check->add_option("--plan-image", copt.plan_image, "Where to write the plan view of --snapshot")->type_name("FILE");
  check->add_flag("--grid", copt.grid_overlay, "Draw the tile grid lines (robot frame, --tile options) on the plan view");
  check->add_option("--max-residual", copt.max_residual, "Exit 3 when the RMS residual exceeds PX")->type_name("PX");
  tileloc::add_tile_options(*check, copt.grid);

  // ---- detect
  tileloc::CalibDetectOptions dopt;
  CLI::App* detect = app.add_subcommand("detect", "Find the tape squares / tile corners in snapshots, writing picks");
  detect->add_option("snapshots", dopt.snapshots, "Snapshot images")->type_name("IMAGE...");
  detect->add_option("--frames", dopt.frames, "Frame records whose images are the snapshots")->type_name("FILE");
  detect->add_option("--points", dopt.points, "Nominal floor points: the (x, y) of a picks file (default: tile corners)")
      ->type_name("FILE");
  detect->add_option("--camera", dopt.camera, "Rough camera (JSON; height and pitch within 20%) to seed the labels (default: the thesis camera)")
      ->type_name("FILE");
  detect->add_option("--init", dopt.init, "Hand picks (4 or more corners near the camera) to seed the labels")
      ->type_name("FILE");
  detect->add_option("--output", dopt.out, "Picks to write (default - = stdout)")->type_name("FILE");
  detect->add_option("--truth", dopt.truth, "Exact picks (tilesim picks-truth.jsonl): report the detection error")
      ->type_name("FILE");
  detect->add_option("--report", dopt.report, "Write a JSON report (per snapshot counts and errors)")->type_name("FILE");
  tileloc::add_length_option(*detect, "--x-min", dopt.x_min, "Tile corners from robot x (default 0.3m)");
  tileloc::add_length_option(*detect, "--x-max", dopt.x_max, "Tile corners up to robot x (default 4m)");
  tileloc::add_length_option(*detect, "--y-min", dopt.y_min, "Tile corners from robot y (default -2m)");
  tileloc::add_length_option(*detect, "--y-max", dopt.y_max, "Tile corners up to robot y (default 2m)");
  tileloc::add_length_option(*detect, "--tape-size", dopt.detect.tape_size,
                             "Side of the tape squares (default 1cm; 0 = plain grout crossings)");
  detect->add_option("--search", dopt.detect.search_px, "First-pass search radius in pixels (default 20)")->type_name("PX");
  detect->add_option("--min-contrast", dopt.detect.min_contrast, "Least darkness of a spot in DN (default 12)")
      ->type_name("DN");
  detect->add_option("--max-residual", dopt.detect.max_residual,
                     "Drop points farther than PX from the model fitted to all (default 1.5)")
      ->type_name("PX");
  detect->add_option("--max-rms", dopt.detect.max_rms,
                     "Refuse (exit 7) a snapshot whose points fit one camera worse than PX RMS (default 0.8)")
      ->type_name("PX");
  detect->add_option("--min-points", dopt.detect.min_points, "Refuse (exit 7) a snapshot with fewer points (default 12)")
      ->type_name("N");
  tileloc::add_tile_options(*detect, dopt.grid);

  // ---- latency
  std::string frames_path, leds_path, plot_path, lat_report, lat_out = "-";
  std::vector<std::string> led_uv;
  bool msb_first = false;
  double period = 0, exposure = -1, threshold = -1, gain = 0;
  tileloc::LatencyOptions lopt;
  CLI::App* latency = app.add_subcommand("latency", "Camera latency from an LED millisecond counter in the frames");
  latency->add_option("--frames", frames_path, "Frame records (t, image)")->required()->type_name("FILE");
  latency->add_option("--leds", leds_path, "LED positions and counter parameters (tilesim leds.json)")->type_name("FILE");
  latency->add_option("--led", led_uv, "Pixel U,V of the next LED (repeat; LSB first unless --msb-first)")
      ->type_name("U,V");
  latency->add_flag("--msb-first", msb_first, "The --led positions are given most significant bit first");
  tileloc::add_duration_option(*latency, "--period", period, "Counter step (default 1ms or from --leds)");
  tileloc::add_duration_option(*latency, "--exposure", exposure, "Exposure time (default from --leds, else 0)");
  latency->add_option("--threshold", threshold, "On/off midpoint in DN (default: automatic)")->type_name("DN");
  latency->add_option("--gain", gain, "Saturation gain of a lit LED, >= 1 (default: automatic)")->type_name("G");
  latency->add_option("--radius", lopt.radius_px, "LED sampling radius in pixels (default 1.5)")->type_name("PX");
  tileloc::add_duration_option(*latency, "--max-latency", lopt.max_latency, "Search the counter within this of t (default 0.5s)");
  latency->add_option("--max-rms", lopt.max_rms, "Exclude frames whose fit residual exceeds this (default 0.2)")
      ->type_name("X");
  latency->add_option("--output", lat_out, "Per-frame decode records (default - = stdout)")->type_name("FILE");
  latency->add_option("--report", lat_report, "Write the summary as JSON")->type_name("FILE");
  latency->add_option("--plot", plot_path, "Write the latency plot (SVG)")->type_name("FILE");

  // Listed under "SUBCOMMANDS:" (the heading tests/cli/test_manpages.sh looks for).
  for (CLI::App* sub : {build, check, detect, latency}) sub->group("SUBCOMMANDS");

  return tileloc::run_tool(app, argc, argv, common, [&] {
    if (build->parsed()) {
      bopt.build.method = tileloc::parse_method(method);
      bopt.read.skip_invalid = common.skip_invalid;
      bopt.read.root = common.root;
      if (!bopt.read.check_snapshots && !bopt.image_size_given)
        throw tileloc::UsageError("--no-check-snapshots needs --image-size");
      tileloc::run_calib_build(bopt);
    } else if (check->parsed()) {
      copt.read.skip_invalid = common.skip_invalid;
      copt.read.root = common.root;
      tileloc::run_calib_check(copt);
    } else if (detect->parsed()) {
      dopt.skip_invalid = common.skip_invalid;
      dopt.root = common.root;
      tileloc::run_calib_detect(dopt);
    } else if (latency->parsed()) {
      if (!leds_path.empty()) lopt.board = tileloc::load_led_board(leds_path);
      if (!led_uv.empty()) {
        if (!leds_path.empty()) throw tileloc::UsageError("give --leds or --led, not both");
        for (const std::string& s : led_uv) {
          double u = 0, v = 0;
          char tail = 0;
          if (std::sscanf(s.c_str(), "%lf,%lf%c", &u, &v, &tail) != 2) throw tileloc::UsageError("--led: expected U,V, got '" + s + "'");
          lopt.board.uv.push_back({u, v});
        }
        if (msb_first) std::reverse(lopt.board.uv.begin(), lopt.board.uv.end());
      }
      if (period > 0) lopt.board.period = period;
      if (exposure >= 0) lopt.board.exposure = exposure;
      if (threshold >= 0) lopt.threshold = threshold;
      if (gain > 0) {
        if (gain < 1) throw tileloc::UsageError("--gain must be >= 1");
        lopt.gain = gain;
      }
      lopt.skip_invalid = common.skip_invalid;
      lopt.root = common.root;
      const tileloc::LatencyResult r = tileloc::measure_latency(frames_path, lopt);
      tileloc::RecordOutput out(lat_out);
      for (const auto& f : r.frames) {
        tileloc::Json rec = f.record;
        tileloc::Json l = {{"ok", f.ok}};
        if (!f.ok) l["reason"] = f.reason;
        if (std::isfinite(f.t_counter)) {
          l["counter"] = f.counter;
          l["t_counter"] = f.t_counter;
          l["latency"] = f.latency;
          l["rms"] = f.rms;
        }
        l["raw"] = f.raw;
        rec["latency"] = l;
        out.write(rec);
      }
      out.commit();
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "latency mean %.2f ms, s.d. %.2f ms, median %.2f ms over %d frames (%d excluded); "
                    "use tilefuse --latency %.4fs",
                    1e3 * r.mean, 1e3 * r.sd, 1e3 * r.median, r.used, r.excluded, r.mean);
      tileloc::log_info(buf);
      if (!lat_report.empty()) tileloc::write_json_file(lat_report, r.to_json());
      if (!plot_path.empty()) tileloc::save_latency_plot(r, plot_path);
      if (r.used == 0) throw tileloc::InputError(frames_path + ": no frame could be decoded");
    }
  });
}
