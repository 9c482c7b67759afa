// tileplan: frame records -> edges -> metric plan view (thesis 4.2-4.4).
//   tileplan --calib CALIB.json [options] [INPUT]
// Adds a "plan" object to each frame record and passes everything else through.
#include <cmath>
#include <limits>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/tool/edge_options.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/plan/plan.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/core/units.hpp"

using namespace tileloc;

int main(int argc, char** argv) {
  CLI::App app{"Find floor-tile edges in frame records and map them to the metric plan view", "tileplan"};
  CommonOptions common;
  add_common_options(app, common);

  std::string input = "-", output = "-", calib_path, save_plan, preview;
  bool no_timing = false, no_polarity = false;
  EdgeCliOptions edge;  // the edge options shared with tilematch --calib (edge_cli.hpp)
  app.add_option("input", input, "Frame records (JSON Lines); - or absent = stdin")->type_name("FILE");
  app.add_option("-o,--output", output, "Write the records to FILE (atomically) instead of stdout")->type_name("FILE");
  app.add_option("--calib", calib_path, "Calibration (tilecalib build, or a tilesim run's calib-exact.json)")
      ->type_name("FILE")
      ->required();
  add_edge_cli_options(app, edge, "", "--smooth,--edge-smooth");
  app.add_option("--save-plan", save_plan, "Write each frame's plan-view edge image (PGM) into DIR")->type_name("DIR");
  app.add_option("--preview", preview, "Write each frame's gray plan view (PNG) into DIR")->type_name("DIR");
  app.add_flag("--no-polarity", no_polarity,
               "With --save-plan: do not write the gradient images that carry the edge polarity to tilematch");
  app.add_flag("--no-timing", no_timing, "Leave time_ms out of the plan object (byte-identical reruns)");

  return run_tool(app, argc, argv, common, [&] {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    const CalibTable calib = CalibTable::load(calib_path);
    PlanRunOptions ro;
    apply_edge_cli_options(edge, ro);
    ro.save_plan_dir = save_plan;
    // the points' gradients only go somewhere through the saved images
    ro.plan.gradients = !save_plan.empty() && !no_polarity;
    ro.preview_dir = preview;
    ro.timing = !no_timing;
    ro.calib_name = calib_path;
    const cv::Mat& mask = ro.plan.edges.mask;
    if (!mask.empty() && (mask.cols != calib.image_width || mask.rows != calib.image_height))
      throw InputError(edge.mask + ": mask is " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) + " but " +
                       calib_path + " is for " + std::to_string(calib.image_width) + "x" +
                       std::to_string(calib.image_height) + " images");
    PlanRunner runner(calib, ro);
    PlanWorkspace ws;
    auto reader = RecordReader::open(input, common.root);
    RecordOutput out(output);
    long index = 0, skipped = 0, edges = 0;
    FrameNumbers frames;
    Json rec;
    while (true) {
      try {
        if (!reader->next(rec)) break;
        const long long frame = require_frame_id(rec, reader->where()).frame;
        if (!save_plan.empty() || !preview.empty()) frames.check(frame, reader->where());  // files named by frame
        const long i = index++;
        edges += static_cast<long>(runner.process(rec, reader->where(), reader->base_dir(), i, ws).points.size());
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
