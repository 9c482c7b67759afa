// tileplan: frame records -> edges -> metric plan view (thesis 4.2-4.4).
//   tileplan --calib CALIB.json [options] [INPUT]
// Adds a "plan" object to each frame record and passes everything else through.
#include <cmath>
#include <limits>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "tileloc/calib_table.hpp"
#include "tileloc/cli.hpp"
#include "tileloc/errors.hpp"
#include "tileloc/frame_image.hpp"
#include "tileloc/image_io.hpp"
#include "tileloc/plan.hpp"
#include "tileloc/records.hpp"
#include "tileloc/units.hpp"

using namespace tileloc;

int main(int argc, char** argv) {
  CLI::App app{"Find floor-tile edges in frame records and map them to the metric plan view", "tileplan"};
  CommonOptions common;
  add_common_options(app, common);

  std::string input = "-", output = "-", calib_path, mask_path, save_plan, preview;
  std::string detector = "sobel", bayer = "direct", weight = "none";
  double low = std::numeric_limits<double>::quiet_NaN(), high = low, direction = 0, smooth = EdgeOptions{}.smooth;
  bool fixed_threshold = false, no_timing = false;
  app.add_option("input", input, "Frame records (JSON Lines); - or absent = stdin")->type_name("FILE");
  app.add_option("-o,--output", output, "Write the records to FILE (atomically) instead of stdout")->type_name("FILE");
  app.add_option("--calib", calib_path, "Calibration (tilecalib build, or a tilesim run's calib-exact.json)")
      ->type_name("FILE")
      ->required();
  app.add_option("--detector", detector, "Edge detector: sobel (default), canny, laplace, wlv")
      ->type_name("NAME")
      ->check(CLI::IsMember({"sobel", "canny", "laplace", "wlv"}));
  app.add_option("--low", low, "Lower edge threshold, in the detector's strength units (see tileplan(1))")
      ->type_name("T")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--high", high, "Upper edge threshold (sobel: drop stronger gradients; canny: hysteresis)")
      ->type_name("T")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--fixed-threshold", fixed_threshold,
               "Fixed thresholds instead of ones from each frame's gradient histogram (sobel, canny)");
  app.add_option("--smooth", smooth, "Gaussian pre-smoothing sigma in pixels (default 2; 0 = none)")
      ->type_name("SIGMA")
      ->check(CLI::Range(0.0, 20.0));
  app.add_option("--bayer", bayer, "Bayer RGGB to gray: direct (default) or demosaic")
      ->type_name("METHOD")
      ->check(CLI::IsMember({"direct", "demosaic"}));
  app.add_option("--weight", weight, "Vote weight of an edge point: none (default), strength, area, strength+area")
      ->type_name("W")
      ->check(CLI::IsMember({"none", "strength", "area", "strength+area"}));
  app.add_option("--mask", mask_path, "Static mask image (calibration size; nonzero = never floor)")->type_name("FILE");
  add_angle_option(app, "--direction-filter", direction,
                   "Keep edges whose floor gradient is within ANGLE of a grid normal (uses prior.theta)");
  app.add_option("--save-plan", save_plan, "Write each frame's plan-view edge image (PGM) into DIR")->type_name("DIR");
  app.add_option("--preview", preview, "Write each frame's gray plan view (PNG) into DIR")->type_name("DIR");
  app.add_flag("--no-timing", no_timing, "Leave time_ms out of the plan object (byte-identical reruns)");

  return run_tool(app, argc, argv, common, [&] {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    if (!(direction >= 0) || direction >= deg2rad(45)) throw UsageError("--direction-filter: must be in [0, 45deg)");
    const CalibTable calib = CalibTable::load(calib_path);
    PlanRunOptions ro;
    ro.plan.edges.detector = parse_edge_detector(detector);
    ro.plan.edges.low = low;
    ro.plan.edges.high = high;
    ro.plan.edges.auto_threshold = !fixed_threshold;
    ro.plan.edges.smooth = smooth;
    ro.plan.edges.direction_tolerance = direction;
    ro.plan.weight_strength = weight == "strength" || weight == "strength+area";
    ro.plan.weight_area = weight == "area" || weight == "strength+area";
    ro.bayer = parse_bayer_method(bayer);
    ro.save_plan_dir = save_plan;
    ro.preview_dir = preview;
    ro.timing = !no_timing;
    ro.calib_name = calib_path;
    if (!mask_path.empty()) {
      ro.plan.edges.mask = load_mono8(mask_path, "--mask");
      if (ro.plan.edges.mask.cols != calib.image_width || ro.plan.edges.mask.rows != calib.image_height)
        throw InputError(mask_path + ": mask is " + std::to_string(ro.plan.edges.mask.cols) + "x" +
                         std::to_string(ro.plan.edges.mask.rows) + " but " + calib_path + " is for " +
                         std::to_string(calib.image_width) + "x" + std::to_string(calib.image_height) + " images");
    }
    PlanRunner runner(calib, ro);
    auto reader = RecordReader::open(input, common.root);
    RecordOutput out(output);
    long index = 0, skipped = 0, edges = 0;
    Json rec;
    while (true) {
      try {
        if (!reader->next(rec)) break;
        const long i = index++;
        edges += static_cast<long>(runner.process(rec, reader->where(), reader->base_dir(), i).points.size());
        out.write(rec);
      } catch (const InputError& e) {
        if (!common.skip_invalid) throw;
        ++skipped;
        log_warn(std::string(e.what()) + " (skipped)");
      }
    }
    out.commit();
    if (skipped) log_warn("skipped " + std::to_string(skipped) + " invalid record(s)");
    log_verbose(std::to_string(index) + " record(s), " + std::to_string(edges) + " plan-view edge points");
  });
}
