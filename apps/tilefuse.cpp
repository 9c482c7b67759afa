// tilefuse: Kalman-filter fusion of odometry and trusted vision measurements, with latency.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "tileloc/tool/cli.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/fuse/fuse_report.hpp"
#include "tileloc/fuse/fused_bag.hpp"
#include "tileloc/fuse/fusion.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/io/truth.hpp"
#include "tileloc/fuse/trajectory_plot.hpp"
#include "tileloc/core/units.hpp"

using namespace tileloc;


int main(int argc, char** argv) {
  CLI::App app{"Fuse odometry and trusted vision measurements into a smooth, drift-free trajectory (EKF)",
               "tilefuse"};
  CommonOptions common;
  add_common_options(app, common);
  FuseStreamsOptions opt;
  std::string odom_path, meas_path = "-", output = "-", rate = "odom", start, start_std, plot, truth, report;
  app.add_option("--odom", odom_path, "Odometry records (JSON lines; '-' = stdin)")->required()->type_name("FILE");
  app.add_option("measurements", meas_path, "Measurement records with match and cred (default stdin)")
      ->type_name("FILE");
  app.add_option("-o,--output", output, "Write fused pose records to FILE (default stdout)")->type_name("FILE");
  app.add_option("--output-rate", rate, "Output a fused pose per odometry sample (odom) or per frame (frames)")
      ->check(CLI::IsMember({"odom", "frames"}))
      ->type_name("RATE");
  app.add_option("--start", start, "World pose X,Y,THETA at the first odometry sample (e.g. 1m,2m,90deg); "
                                   "default: the first measurement with x, y and theta trusted")
      ->type_name("X,Y,THETA");
  app.add_option("--start-std", start_std, "Standard deviations of the start pose (default 5cm,5cm,2deg)")
      ->type_name("SX,SY,STHETA");
  add_duration_option(app, "--latency", opt.latency,
                      "Camera latency: a measurement's capture time is its t minus this (default 0)");
  add_duration_option(app, "--history", opt.filter.history,
                      "How long states are kept for late measurements (default 2s)");
  app.add_option("--gate", opt.filter.gate,
                 "Reject a measurement whose Mahalanobis distance exceeds D (default 5; 0 = no gate)")
      ->type_name("D")
      ->check(in_range({0, 1e6}));
  app.add_option("--gate-reset", opt.filter.gate_reset,
                 "After N consecutive gated measurements apply the next one ungated (default 5; 0 = never)")
      ->type_name("N")
      ->check(in_range({0, kUnbounded}));
  ProcessNoiseOptions noise;
  add_process_noise_options(app, noise, "Process noise");
  std::string learn_noise;
  double segment = 1.0;
  app.add_option("--learn-noise", learn_noise,
                 "Instead of fusing: estimate the process noise of --odom against --truth and write it to FILE")
      ->type_name("FILE");
  add_duration_option(app, "--segment", segment,
                      "With --learn-noise: length of the compared stretches, about the interval between "
                      "measurements (default 1s)",
                      Range{0.01, 3600, "s"});
  app.add_option("--plot", plot, "Write a trajectory plot (SVG) of odometry, vision, fused and truth")
      ->type_name("FILE.svg");
  app.add_option("--truth", truth, "Truth records (tilesim truth.jsonl): print error statistics")->type_name("FILE");
  FusedBagOptions bag_opt;
  app.add_option("--bag-out", bag_opt.path, "Also write the fused poses as nav_msgs/Odometry into a ROS bag FILE")
      ->type_name("FILE.bag");
  app.add_option("--bag-topic", bag_opt.topic, "With --bag-out: the topic (default /tileloc/pose)")->type_name("TOPIC");
  app.add_option("--bag-frame-id", bag_opt.frame_id, "With --bag-out: header.frame_id (default map)")->type_name("ID");
  app.add_option("--bag-child-frame-id", bag_opt.child_frame_id, "With --bag-out: child_frame_id (default base_link)")
      ->type_name("ID");
  app.add_option("--report", report, "Write the counts and error statistics as JSON to FILE")->type_name("FILE");

  return run_tool(app, argc, argv, common, [&] {
    opt.rate = rate == "frames" ? Fusion::OutputRate::frames : Fusion::OutputRate::odom;
    if (!start.empty()) opt.start = parse_pose(start);
    if (!start_std.empty()) opt.start_std = parse_pose_std(start_std, "--start-std");
    if (opt.filter.gate < 0) throw UsageError("--gate: must be >= 0");
    if (!(opt.filter.history > 0)) throw UsageError("--history: must be positive");
    if (!learn_noise.empty()) {
      if (truth.empty()) throw UsageError("--learn-noise needs --truth (the true poses to compare the odometry with)");
      // the model is what this run estimates: one given as well would be silently ignored
      if (!noise.file.empty() || std::any_of(noise.overrides.begin(), noise.overrides.end(),
                                             [](const std::optional<double>& v) { return v.has_value(); }))
        throw UsageError("--learn-noise estimates the process noise: --noise and --noise-* do not apply");
      NoiseLearnOptions lo;
      lo.segment = segment;
      const NoiseLearnResult r =
          learn_process_noise(read_odometry_file(odom_path, common.skip_invalid, common.root), read_truth(truth, common.root).track, lo);
      Json doc = r.noise.to_json();
      doc["learned"] = r.report();
      write_json_file(learn_noise, doc);
      std::ostringstream m;
      m << r.segments << " stretches of " << segment << " s (" << r.distance << " m, " << r.turned
        << " rad turned): forward " << r.noise.forward << " m^2/m, lateral " << r.noise.lateral << " m^2/m, turn "
        << r.noise.turn << " rad^2/rad, heading drift " << r.noise.heading_drift << " rad^2/m";
      log_info(m.str());
      return;
    }
    opt.filter.noise = noise.resolve();
    opt.skip_invalid = common.skip_invalid;
    opt.root = common.root;
    opt.keep = !plot.empty() || !truth.empty() || !report.empty();
    std::optional<OdometryTrack> truth_track;
    if (!truth.empty()) truth_track = read_truth(truth, common.root).track;  // fail early on a bad truth file

    std::optional<FusedBagOutput> bag;
    if (!bag_opt.path.empty()) opt.also = [&, b = &bag.emplace(bag_opt)](const FusedState& s) { b->write(s); };
    RecordOutput out(output);
    const FuseRun run = fuse_streams(odom_path, meas_path, out.writer(), opt);
    out.commit();
    if (bag) bag->commit();

    const Json rep = fuse_report(run, truth_track, plot);
    if (!report.empty()) write_json_file(report, rep);
  });
}
