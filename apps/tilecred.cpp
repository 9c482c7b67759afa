// tilecred: credibility of template matches (thesis chapter 5).
//   tilecred [options] [INPUT]        add "cred" to records that carry "match"
//   tilecred learn [options] INPUT... learn thresholds and variances from ground truth
#include <cstdint>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <CLI/CLI.hpp>

#include "tileloc/tool/cli.hpp"
#include "tileloc/cred/apply.hpp"
#include "tileloc/cred/learn.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/io/truth.hpp"
#include "tileloc/core/units.hpp"

using namespace tileloc;

namespace {

struct AxisOverride {
  std::optional<double> rms_max, mse_max, contrast_min, rival_max, polarity_min, variance, variance_scale;
};

void add_axis_overrides(CLI::App& app, const std::string& axis, AxisOverride& o, const std::string& unit2,
                        bool offset_axis) {
  app.add_option("--" + axis + "-rms-max", o.rms_max, "Trust " + axis + " only when its RMS credibility is <= this")
      ->type_name("R")
      ->check(in_range({0, kUnbounded}));
  app.add_option("--" + axis + "-mse-max", o.mse_max,
                 "Trust " + axis + " only when its MSE credibility is <= this (" + unit2 + ")")
      ->type_name("M")
      ->check(in_range({0, kUnbounded}));
  app.add_option("--" + axis + "-contrast-min", o.contrast_min,
                 "Trust " + axis + " only when its grid-line contrast is >= this (0 = not tested)")
      ->type_name("C")
      ->check(in_range({0, kUnbounded}));
  if (offset_axis)
    app.add_option("--" + axis + "-rival-max", o.rival_max,
                   "Trust " + axis + " only when its rival peak is <= this (1 = not tested)")
        ->type_name("Q")
        ->check(in_range({0.0, 1.0}));
  app.add_option("--" + axis + "-polarity-min", o.polarity_min,
                 "Trust " + axis + " only when its edge polarity is >= this (-1 = not tested)")
      ->type_name("S")
      ->check(in_range({-1.0, 1.0}));
  app.add_option("--" + axis + "-variance", o.variance, "Variance of a trusted " + axis + " (" + unit2 + ")")
      ->type_name("VAR")
      ->check(in_range({0, kUnbounded, "", true}));
  app.add_option("--" + axis + "-variance-scale", o.variance_scale,
                 "Variance of a trusted " + axis + ": this times the square of the match's fit sigma (0 = the constant "
                 "variance)")
      ->type_name("K")
      ->check(in_range({0, kUnbounded}));
}

// An explicit threshold option holds for every match: the tracked thresholds too.
void apply_override(AxisThresholds& t, const AxisOverride& o) {
  if (o.rms_max) t.rms_max = *o.rms_max;
  if (o.mse_max) t.mse_max = *o.mse_max;
  if (o.contrast_min) t.contrast_min = *o.contrast_min;
  if (o.rival_max) t.rival_max = *o.rival_max;
  if (o.polarity_min) t.polarity_min = *o.polarity_min;
}

void apply_override(AxisCredibilityParams& p, const AxisOverride& o) {
  AxisThresholds t = thresholds_of(p);
  apply_override(t, o);
  set_thresholds(p, t);
  if (o.variance) p.variance = *o.variance;
  if (o.variance_scale) p.variance_scale = *o.variance_scale;
}

CredibilityParams load_params(const std::string& path) {
  const std::string file = path.empty() ? share_file("credibility.json") : path;
  log_verbose("credibility parameters from " + file);
  return CredibilityParams::load(file);
}

void set_baseline(CredibilityParams& p, const std::string& b) {
  if (b.empty()) return;
  const CredibilityBaseline v = parse_baseline(b);
  p.x.baseline = p.y.baseline = p.theta.baseline = v;
}

struct ApplyOptions {
  std::string input = "-", output = "-", params, plot_dir, baseline, grout;
  AxisOverride x, y, theta;
  std::optional<double> prior_gate, gate_variance_cap, depth_balance_min, depth_min;
};

void run_apply(const ApplyOptions& o, const CommonOptions& common) {
  CredibilityParams p = load_params(o.params);
  apply_override(p.x, o.x);
  apply_override(p.y, o.y);
  apply_override(p.theta, o.theta);
  if (p.tracked)
    for (size_t a = 0; a < 3; ++a) apply_override((*p.tracked)[a], a == 0 ? o.x : a == 1 ? o.y : o.theta);
  set_baseline(p, o.baseline);
  if (!o.grout.empty()) p.grout = parse_grout_polarity(o.grout);
  for (auto [option, value, target] : {std::tuple{"--prior-gate", &o.prior_gate, &p.prior_gate},
                                        std::tuple{"--gate-variance-cap", &o.gate_variance_cap, &p.gate_variance_cap},
                                        std::tuple{"--depth-min", &o.depth_min, &p.depth_min}}) {
    if (!*value) continue;
    if (!(**value >= 0) || !std::isfinite(**value)) throw UsageError(std::string(option) + ": must be a number >= 0");
    *target = **value;
  }
  if (o.depth_balance_min) {
    if (!(*o.depth_balance_min >= 0 && *o.depth_balance_min <= 1))
      throw UsageError("--depth-balance-min: must be a number in [0, 1]");
    p.depth_balance_min = *o.depth_balance_min;
  }
  RecordOutput out(o.output);
  const CredApplyStats st = apply_credibility(o.input, out.writer(), p, {common.skip_invalid, common.root}, !o.plot_dir.empty());
  out.commit();
  if (!o.plot_dir.empty()) write_estimate_plots(o.plot_dir, st.points);
  const long n = st.records, no_result = st.no_result, gated = st.gated, tracked = st.tracked;
  const std::array<long, 3>& trusted = st.trusted;
  log_info(std::to_string(n) + " records, trusted x " + std::to_string(trusted[kAxisX]) + ", y " +
           std::to_string(trusted[kAxisY]) + ", theta " + std::to_string(trusted[kAxisTheta]) + " (" +
           std::to_string(no_result) + " without a result" +
           (gated ? ", " + std::to_string(gated) + " gated by their prior" : std::string()) +
           (tracked ? ", " + std::to_string(tracked) + " tested with the tracked thresholds" : std::string()) + ")");
}

struct LearnCli {
  std::vector<std::string> inputs{"-"};
  std::string truth, static_pose, output, report, plot_dir, params, baseline, grout;
  std::optional<double> good_position, bad_position;
  int bins = 40;
  LearnOptions opt;
};

std::map<long long, Pose2> read_frame_truth(const std::string& path, const CommonOptions& common) {
  std::map<long long, Pose2> t = read_truth(path, common.root).frames;
  if (t.empty()) throw InputError(path, 0, "", "no \"kind\":\"frame\" truth records");
  return t;
}

void run_learn(LearnCli& c, const CommonOptions& common) {
  if (c.truth.empty() == c.static_pose.empty()) throw UsageError("learn: give exactly one of --truth and --static-pose");
  if (c.good_position) c.opt.label.good_x = c.opt.label.good_y = *c.good_position;
  if (c.bad_position) c.opt.label.bad_x = c.opt.label.bad_y = *c.bad_position;
  if (!(c.opt.label.good_x > 0 && c.opt.label.good_y > 0 && c.opt.label.good_theta > 0))
    throw UsageError("learn: the good-measurement tolerances must be positive");
  if (!(c.opt.margin >= 0 && c.opt.margin < 1)) throw UsageError("--margin: must be in [0, 1)");
  if (!(c.opt.polarity_quantile >= 0 && c.opt.polarity_quantile < 0.5))
    throw UsageError("--polarity-quantile: must be in [0, 0.5)");
  if (c.bins < 1) throw UsageError("--bins: must be positive");
  if (!(c.opt.depth_fraction >= 0 && c.opt.depth_fraction <= 1)) throw UsageError("--depth-fraction: must be in [0, 1]");
  c.opt.base = load_params(c.params);
  set_baseline(c.opt.base, c.baseline);
  if (!c.grout.empty()) c.opt.base.grout = parse_grout_polarity(c.grout);
  std::map<long long, Pose2> truth;
  std::optional<Pose2> fixed;
  if (!c.truth.empty())
    truth = read_frame_truth(c.truth, common);
  else
    fixed = parse_pose(c.static_pose);
  const std::vector<CredSample> samples = read_labelled_samples(
      c.inputs, {common.skip_invalid, common.root}, truth, fixed, c.truth, c.opt.label, c.opt.base);
  if (samples.empty()) throw InputError("learn: no measurements to learn from");
  const LearnResult r = learn_credibility(samples, c.opt);
  write_json_file(c.output, learned_params_json(r, c.opt));
  if (!c.plot_dir.empty()) write_learn_plots(c.plot_dir, samples, r, c.opt, c.bins);
  const Json report = learn_report(r, c.opt);
  if (!c.report.empty()) {
    write_json_file(c.report, report);
  } else {
    write_stdout(report.dump(2) + '\n');
  }
  log_learn_summary(r);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Credibility of template matches: trusted flags and measurement variances", "tilecred"};
  CommonOptions common;
  add_common_options(app, common);
  ApplyOptions ap;
  app.add_option("input", ap.input, "Records with a \"match\" object (default - = stdin)")->type_name("INPUT");
  app.add_option("-o,--output", ap.output, "Write the records here (default - = stdout)")->type_name("FILE");
  app.add_option("--params", ap.params, "Thresholds and variances (default share/tileloc/credibility.json)")
      ->type_name("FILE");
  add_axis_overrides(app, "x", ap.x, "m^2", true);
  add_axis_overrides(app, "y", ap.y, "m^2", true);
  add_axis_overrides(app, "theta", ap.theta, "rad^2", false);
  app.add_option("--baseline", ap.baseline, "Subtract this from every confidence function before scoring")
      ->type_name("MODE")
      ->check(CLI::IsMember({"none", "min", "median"}));
  app.add_option("--grout", ap.grout,
                 "The floor's grout lines are darker or lighter than the tiles, for the edge polarity (default: the "
                 "parameter file's, auto = per match)")
      ->type_name("KIND")
      ->check(CLI::IsMember({"auto", "dark", "light"}));
  app.add_option("--plot-dir", ap.plot_dir, "Write scatter pictures of the estimates coloured by trust into DIR")
      ->type_name("DIR");
  app.add_option("--prior-gate", ap.prior_gate,
                 "Untrust a match whose trusted axes lie more than Z (Mahalanobis distance) from a prior that "
                 "carries a covariance (default: the parameter file's, 4; 0 = off)")
      ->type_name("Z");
  app.add_option("--gate-variance-cap", ap.gate_variance_cap,
                 "In the prior gate, count an axis's assigned variance as at most K times its constant variance "
                 "(default: the parameter file's, 2; 0 = no bound)")
      ->type_name("K");
  app.add_option("--depth-balance-min", ap.depth_balance_min,
                 "Untrust x (y) where the photometric refinement found its family's grout dips less than R times "
                 "as deep as the other family's (default: the parameter file's, 0.7; 0 = off)")
      ->type_name("R");
  app.add_option("--depth-min", ap.depth_min,
                 "Untrust x (y) where the photometric refinement found its family's grout dips shallower than D "
                 "(gray levels times mm), theta where both families' are (default: the parameter file's; 0 = off)")
      ->type_name("D");

  CLI::App* learn = app.add_subcommand("learn", "Learn thresholds and variances from measurements with ground truth");
  LearnCli lc;
  add_common_options(*learn, common);
  learn->add_option("inputs", lc.inputs, "Records with a \"match\" object (default - = stdin)")->type_name("INPUT...");
  learn->add_option("--truth", lc.truth, "Ground truth (tilesim truth.jsonl), joined by frame id")->type_name("FILE");
  learn->add_option("--static-pose", lc.static_pose, "The robot sat at this world pose for every frame")
      ->type_name("X,Y,THETA");
  learn->add_option("-o,--output", lc.output, "Write the learned parameter file here")->type_name("FILE")->required();
  learn->add_option("--report", lc.report, "Write the report (confusion table) here instead of stdout")
      ->type_name("FILE");
  learn->add_option("--plot-dir", lc.plot_dir, "Write histogram and scatter pictures into DIR")->type_name("DIR");
  learn->add_option("--params", lc.params, "Variances to keep when too few samples (default the shipped file)")
      ->type_name("FILE");
  learn->add_option("--baseline", lc.baseline,
                    "Subtract this from every confidence function before scoring (default: the base file's)")
      ->type_name("MODE")
      ->check(CLI::IsMember({"none", "min", "median"}));
  learn->add_option("--grout", lc.grout,
                    "The floor's grout lines are darker or lighter than the tiles, for the edge polarity (default: "
                    "the base file's, auto = per match); written to the learned file")
      ->type_name("KIND")
      ->check(CLI::IsMember({"auto", "dark", "light"}));
  learn->add_option_function<std::string>(
           "--good-position",
           [&lc](const std::string& s) {
             try {
               lc.good_position = parse_length(s, "m");
             } catch (const UsageError& e) {
               throw CLI::ValidationError("--good-position", e.what());
             }
           },
           "A position error up to this is good, on x and y (default 0.5in)")
      ->type_name("LEN");
  add_length_option(*learn, "--good-x", lc.opt.label.good_x, "An x error up to this is good (default 0.5in)");
  add_length_option(*learn, "--good-y", lc.opt.label.good_y, "A y error up to this is good (default 0.5in)");
  add_angle_option(*learn, "--good-heading", lc.opt.label.good_theta, "A heading error up to this is good (default 0.5deg)");
  learn->add_option_function<std::string>(
           "--bad-position",
           [&lc](const std::string& s) {
             try {
               lc.bad_position = parse_length(s, "m");
             } catch (const UsageError& e) {
               throw CLI::ValidationError("--bad-position", e.what());
             }
           },
           "A position error beyond this is bad, on x and y (default: the good tolerance)")
      ->type_name("LEN");
  add_length_option(*learn, "--bad-x", lc.opt.label.bad_x, "An x error beyond this is bad (default: --good-x)");
  add_length_option(*learn, "--bad-y", lc.opt.label.bad_y, "A y error beyond this is bad (default: --good-y)");
  add_angle_option(*learn, "--bad-heading", lc.opt.label.bad_theta,
                   "A heading error beyond this is bad (default: --good-heading)");
  learn->add_flag("--world-error", lc.opt.label.world_error,
                  "Label by the plain world error (default: modulo the tile period and grid symmetry)");
  learn->add_option("--margin", lc.opt.margin, "Fraction of the good-bad gap the thresholds move into (default 0.5)")
      ->type_name("F");
  learn->add_flag("--no-contrast", [&lc](std::int64_t) { lc.opt.use_contrast = false; },
                  "Do not learn a contrast bound (contrast_min 0 on every axis)");
  learn->add_flag("--no-rival", [&lc](std::int64_t) { lc.opt.use_rival = false; },
                  "Do not learn a rival-peak bound (rival_max 1 on x and y)");
  learn->add_flag("--no-polarity", [&lc](std::int64_t) { lc.opt.use_polarity = false; },
                  "Do not learn an edge-polarity bound (polarity_min -1 on every axis)");
  learn->add_option("--polarity-quantile", lc.opt.polarity_quantile,
                    "The polarity bound is at least this quantile of the goods' polarities (default 0.005; 0 = none)")
      ->type_name("Q");
  learn->add_option("--depth-fraction", lc.opt.depth_fraction,
                    "Learn depth_min as F times the good measurements' median grout depth (default 0.65; 0 = keep "
                    "the --params file's)")
      ->type_name("F");
  learn->add_flag("--constant-variance", [&lc](std::int64_t) { lc.opt.scaled_variance = false; },
                  "Learn only the constant variances (variance_scale 0), not the scale of the fit's own sigma");
  learn->add_flag("--fixed-exponents", [&lc](std::int64_t) { lc.opt.fit_variance_exponents = false; },
                  "Hold the variance model's exponents at 2 (sigma) and 0 (contrast): learn the scale of sigma^2 only");
  learn->add_flag("--no-tracked", [&lc](std::int64_t) { lc.opt.learn_tracked = false; },
                  "Learn one set of thresholds for all measurements, tracked or not");
  learn->add_option("--min-tracked", lc.opt.min_tracked_samples,
                    "Learn tracked thresholds only from at least N tracked measurements (default 30)")
      ->type_name("N")
      ->check(in_range({0, kUnbounded, "", true}));
  learn->add_option("--bins", lc.bins, "Histogram bins (default 40)")->type_name("N");
  learn->add_option("--min-variance-samples", lc.opt.min_variance_samples,
                    "Estimate a variance only from at least N good trusted measurements (default 5)")
      ->type_name("N");
  add_tile_options(*learn, lc.opt.label.grid);

  return run_tool(app, argc, argv, common, [&] {
    if (learn->parsed())
      run_learn(lc, common);
    else
      run_apply(ap, common);
  });
}
