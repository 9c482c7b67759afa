// tilematch: plan-view edges -> grid template match in mod space -> world pose and confidence
// functions (thesis 4.5-4.8).
//   tilematch [options] [INPUT]
// Adds a "match" object to each record (tilematch(1), RECORD FORMAT) and passes everything else
// through. Input records come from tileplan (plan.image + plan.geometry) or, with --calib, are
// frame records whose images are turned into plan-view edges in-process (the fast path).
#include <algorithm>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/tool/edge_options.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/track/run_match.hpp"

using namespace tileloc;

int main(int argc, char** argv) {
  CLI::App app{"Match the tile grid in plan-view edges: Hough windows, mod space, pose and confidence functions",
               "tilematch"};
  CommonOptions common;
  add_common_options(app, common);
  MatchOptions opt;
  add_tile_options(app, opt.grid);

  std::string input = "-", output = "-", calib_path, odom_path, start_text, cred_path, overlay;
  EdgeCliOptions edge_cli;
  bool no_timing = false, no_refine = false, no_polarity = false;
  int threads = 1;
  app.add_option("input", input, "Records (JSON Lines) from tileplan, or frame records with --calib; - or absent = stdin")
      ->type_name("FILE");
  app.add_option("-o,--output", output, "Write the records to FILE (atomically) instead of stdout")->type_name("FILE");
  app.add_option("--calib", calib_path, "Find edges in each frame's image in-process through this calibration")
      ->type_name("FILE");
  add_edge_cli_options(app, edge_cli, "With --calib: ");
  app.add_option("--odom", odom_path, "Tracking mode: odometry records for frames without a prior")->type_name("FILE");
  app.add_option("--start", start_text, "Tracking mode: world pose X,Y,THETA at the first frame's time")
      ->type_name("X,Y,THETA");
  app.add_option("--cred-params", cred_path,
                 "Tracking mode: credibility thresholds (default: the shipped credibility.json)")
      ->type_name("FILE");
  std::string start_std = "5cm,5cm,2deg";
  app.add_option("--start-std", start_std, "Tracking mode: standard deviations of the --start pose (default 5cm,5cm,2deg)")
      ->type_name("SX,SY,STHETA");
  ProcessNoiseOptions noise;
  add_process_noise_options(app, noise, "Tracking mode, the prior's covariance");
  int gate_reset = 3;
  app.add_option("--gate-reset", gate_reset,
                 "Tracking mode: after N measurements in a row gated by their prior, widen the prior by the start "
                 "covariance (default 3; 0 = never)")
      ->type_name("N")
      ->check(in_range({0, kUnbounded}));
  double gate_reset_time = 2.0;
  add_duration_option(app, "--gate-reset-time", gate_reset_time,
                      "Tracking mode: and only when the gated measurements span at least this (default 2s)",
                      Range{0, 86400, "s"});
  add_angle_option(app, "--window", opt.window, "Half-width of the heading window around the prior (default 2deg)",
                   Range{deg2rad(0.01), deg2rad(45), "deg"});
  add_angle_option(app, "--theta-step", opt.theta_step, "Heading bin (default 0.1deg)", Range{deg2rad(0.001), deg2rad(5), "deg"});
  add_length_option(app, "--rho-step", opt.rho_step, "Hough rho bin (default: the plan cell)", Range{1e-4, 0.1, "m"});
  app.add_option("--alpha", opt.alpha, "Band normalization weight in [0, 1] (default 0.5)")->type_name("A");
  add_length_option(app, "--smooth", opt.smooth, "Cyclic smoothing half-width of the mod-space rows and offset functions (default 18mm at 12in and larger tiles, 0.059 tile on smaller ones)", Range{0, 1, "m"});
  app.add_flag("--weighted", opt.weighted, "Vote with the points' weights (a plan-view image's edge strength) instead of 1; with --calib, --weight implies it");
  app.add_option("--hough-stride", opt.hough_stride, "Heading search on every N-th edge point (default 1)")
      ->type_name("N");
  app.add_flag("--no-refine", no_refine, "Skip the least-squares refinement (Hough peaks only)");
  add_length_option(app, "--inlier-band", opt.inlier_band, "Refinement: Tukey band, points this close to a grid line (default 25mm at 12in and larger tiles, 0.082 tile on smaller ones)", Range{1e-4, 1, "m"});
  app.add_option("--refine-iterations", opt.refine_iterations, "Most refinement steps per pass (default 10)")
      ->type_name("N")
      ->check(in_range({1, 1000}));
  app.add_option("--refine-passes", opt.refine_passes,
                 "Refinement passes, each selecting the inliers around the previous one's grid (default 2)")
      ->type_name("N");
  std::string line_model = "pair";
  app.add_option("--line-model", line_model,
                 "Refinement: a grout line's points as two edges at a fitted distance (pair, default) or one line (single)")
      ->type_name("NAME")
      ->check(CLI::IsMember({"pair", "single"}));
  add_length_option(app, "--pair-band", opt.pair_band, "Refinement, pair model: Tukey band around each edge (default 15mm at 12in and larger tiles, 0.049 tile on smaller ones)", Range{1e-4, 1, "m"});
  bool no_side_balance = false;
  app.add_flag("--no-side-balance", no_side_balance,
               "Refinement, single model: offsets from all points, without weighing the two edges of the lines alike");
  app.add_option("--threads", threads, "Worker threads when priors come from the records (default 1)")
      ->type_name("N")
      ->check(in_range({1, 64}));
  app.add_option("--overlay", overlay, "Write match-FRAME.png and modspace-FRAME.png pictures into DIR")->type_name("DIR");
  app.add_flag("--no-polarity", no_polarity,
               "Do not measure the edge polarity: with --calib keep no point gradients (about 0.1 ms per frame), "
               "from plan-view images do not read plan.gradient_image; tilecred then does not test it");
  std::string photometric = "auto";
  app.add_option("--photometric", photometric,
                 "With --calib: refine the pose on the gray image's grout lines: auto (default; where a family's "
                 "contrast is below --photo-contrast, the image's noise above --photo-noise or a family's edge polarity below "
                 "--photo-polarity), always, off")
      ->type_name("MODE")
      ->check(CLI::IsMember({"auto", "always", "off"}));
  app.add_option("--photo-contrast", opt.photo_contrast,
                 "With --photometric auto: refine where a family's grid-line contrast is below C (default 1.8)")
      ->type_name("C");
  app.add_option("--photo-noise", opt.photo_noise,
                 "With --photometric auto: refine also where the gray image's noise is above N gray levels "
                 "(default 1.6; 0: not for the noise)")
      ->type_name("N");
  app.add_option("--photo-polarity", opt.photo_polarity,
                 "With --photometric auto: refine also where a family's edge polarity, oriented as the grout, is "
                 "below P (default 0.4; -1: not for the polarity)")
      ->type_name("P");
  add_length_option(app, "--grout-width", opt.photo.grout_width,
                    "Photometric refinement: nominal grout width (default 3mm at 12in and larger tiles, 0.0098 tile on smaller ones)", Range{1e-4, 0.1, "m"});
  add_length_option(app, "--photo-window", opt.photo.window,
                    "Photometric refinement: half-width of each grout line's brightness profile (default 15mm at 12in and larger tiles, 0.049 tile on smaller ones)", Range{1e-3, 0.5, "m"});
  add_length_option(app, "--photo-slice", opt.photo.slice,
                    "Photometric refinement: length of the stretches of line fitted one by one (default 15cm at 12in and larger tiles, 0.49 tile on smaller ones)", Range{1e-2, 10, "m"});
  app.add_option("--photo-sample", opt.photo.sample,
                 "Photometric refinement: every floor pixel (1) or every other one, a checkerboard (2, default)")
      ->type_name("N")
      ->check(CLI::IsMember({1, 2}));
  app.add_flag("--no-timing", no_timing, "Leave time_ms out of the match object (byte-identical reruns)");

  return run_tool(app, argc, argv, common, [&] {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    opt.refine = !no_refine;
    opt.balance_sides = !no_side_balance;
    opt.line_model = line_model == "single" ? LineModel::single : LineModel::edge_pair;
    opt.timing = !no_timing;
    opt.keep_modspace = !overlay.empty();
    opt.photometric = parse_photometric_mode(photometric);
    validate(opt);
    if (odom_path.empty() != start_text.empty()) throw UsageError("--odom and --start go together (tracking mode)");

    RunMatchOptions ro;
    ro.frame.match = opt;
    ro.input = {common.skip_invalid, common.root};
    ro.threads = threads;
    std::unique_ptr<CalibTable> calib;
    if (!calib_path.empty()) {
      calib = std::make_unique<CalibTable>(CalibTable::load(calib_path));
      ro.frame.calib = calib.get();
      apply_edge_cli_options(edge_cli, ro.frame.plan);
      // Camera frames carry the gradient at every edge point; the fit measures the edge polarity
      // with it (plan-view images carry it in tileplan's gradient image).
      ro.frame.plan.plan.gradients = !no_polarity;
      // In-process edges carry the weights --weight gives them, and voting with them is what
      // --weight asks for; --weighted alone would vote with weights that are all 1.
      if (edge_cli.weight != "none")
        ro.frame.match.weighted = true;
      else if (opt.weighted)
        throw UsageError("--weighted with --calib: give the points' weight with --weight strength, area or strength+area");
      ro.frame.plan.timing = !no_timing;
      ro.frame.plan.calib_name = calib_path;
    } else if (app.count("--photometric") || app.count("--photo-contrast") || app.count("--photo-noise") ||
               app.count("--photo-polarity") || app.count("--grout-width") ||
               app.count("--photo-window") || app.count("--photo-slice") || app.count("--photo-sample")) {
      throw UsageError("the photometric options (--photometric, --photo-contrast, --photo-noise, --photo-polarity, --grout-width, "
                       "--photo-window, --photo-slice, --photo-sample) need --calib: plan-view images carry no gray image");
    } else if (edge_cli_options_given(edge_cli)) {
      throw UsageError("the edge options (--detector, --low, --high, --fixed-threshold, --guard, --guard-radius, --bayer, --mask, "
                       "--edge-smooth, --weight, --direction-filter, --thin) need --calib");
    }
    ro.frame.overlay_dir = overlay;
    ro.frame.use_polarity = !no_polarity;

    if (!odom_path.empty()) {
      TrackingOptions t;
      t.odometry = read_odometry_file(odom_path, common.skip_invalid, common.root);
      t.start = parse_pose(start_text);
      const Eigen::Vector3d sd = parse_pose_std(start_std, "--start-std");
      t.start_cov = sd.cwiseProduct(sd).asDiagonal();
      t.noise = noise.resolve();
      if (!(gate_reset_time >= 0)) throw UsageError("--gate-reset-time: must be >= 0");
      t.gate_reset = gate_reset;
      t.gate_reset_time = gate_reset_time;
      t.cred = CredibilityParams::load(cred_path.empty() ? share_file("credibility.json") : cred_path);
      ro.tracking = std::move(t);
      if (threads > 1) log_verbose("tracking mode: priors depend on earlier frames, running on one thread");
    } else if (!cred_path.empty()) {
      throw UsageError("--cred-params is for tracking mode (--odom, --start)");
    } else if (!noise.file.empty() || app.count("--start-std") > 0 || app.count("--gate-reset") > 0 ||
               std::any_of(noise.overrides.begin(), noise.overrides.end(), [](const auto& v) { return v.has_value(); })) {
      throw UsageError("--noise, --noise-*, --start-std and --gate-reset are for tracking mode (--odom, --start)");
    }

    auto reader = RecordReader::open(input, common.root);
    RecordOutput out(output);
    const RunMatchStats st = run_match(*reader, out.writer(), ro);
    out.commit();
    log_verbose(std::to_string(st.matched) + " record(s) matched, " + std::to_string(st.failed) + " without a result" +
                (ro.tracking ? ", " + std::to_string(st.trusted) + " trusted (tracking anchors), " +
                                   std::to_string(st.gate_resets) + " gate resets"
                             : std::string()));
  });
}
