// tilematch: plan-view edges -> grid template match in mod space -> world pose and confidence
// functions (thesis 4.5-4.8).
//   tilematch [options] [INPUT]
// Adds a "match" object to each record (tilematch(1), RECORD FORMAT) and passes everything else
// through. Input records come from tileplan (plan.image + plan.geometry) or, with --calib, are
// frame records whose images are turned into plan-view edges in-process (the fast path).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/tool/edge_options.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/match/overlay.hpp"
#include "tileloc/plan/plan.hpp"
#include "tileloc/match/pose.hpp"
#include "tileloc/io/records.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

namespace {

struct Job {
  Json rec;
  Where where;
  long index = 0;
  std::optional<Pose2> prior;  // from the record (or tracking, filled in sequentially)
  std::optional<std::array<double, 9>> prior_cov;  // tracking: the prior's covariance
  std::exception_ptr error;
  MatchResult result;
};

struct Matcher {
  MatchOptions opt;
  const CalibTable* calib = nullptr;
  std::unique_ptr<PlanRunner> runner;
  std::unique_ptr<FloorPixels> floor;  // with --calib: the photometric refinement's pixels
  fs::path base_dir;
  fs::path overlay_dir;
  bool use_polarity = true;  // read plan.gradient_image when there is one

  // heading: the prior's, for the direction filter of the in-process edges
  // gray: receives the frame's gray image when it is at hand (--calib)
  PlanEdges edges_of(Json& rec, const Where& w, long index, double heading, cv::Mat* gray) const {
    if (runner) return runner->process(rec, w, base_dir, index, heading, gray);
    if (!has_field(rec, "plan.image"))
      throw InputError(w.file, w.line, "plan.image",
                       has_field(rec, "image") ? "missing (a frame record: give --calib to find its edges in-process)"
                                               : "missing (run tileplan --save-plan DIR first, or give --calib)");
    PlanGeometry g;
    g.x_min = require_number(rec, "plan.geometry.x_min", w);
    g.x_max = require_number(rec, "plan.geometry.x_max", w);
    g.y_min = require_number(rec, "plan.geometry.y_min", w);
    g.y_max = require_number(rec, "plan.geometry.y_max", w);
    g.cell = require_number(rec, "plan.geometry.cell", w);
    if (!(g.cell > 0) || !(g.x_max > g.x_min) || !(g.y_max > g.y_min) || g.cols() < 1 || g.rows() < 1 ||
        static_cast<double>(g.cols()) * g.rows() > 1e8)
      throw InputError(w.file, w.line, "plan.geometry", "not a valid plan area");
    // a plan-side image named by the record's field, of the plan view's size
    auto load_plan_image = [&](const char* field) {
      const std::string rel = require_string(rec, field, w);
      const fs::path path = rel.empty() || fs::path(rel).is_absolute() ? fs::path(rel) : base_dir / rel;
      const std::string where = format_position(w.file, w.line, field, "");
      cv::Mat img = load_mono8(path, where.substr(0, where.size() - 2));
      if (img.cols != g.cols() || img.rows != g.rows())
        throw InputError(w.file, w.line, field,
                         path.string() + " is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                             " but plan.geometry says " + std::to_string(g.cols()) + "x" + std::to_string(g.rows()));
      return img;
    };
    const cv::Mat img = load_plan_image("plan.image");
    // the points' gradient directions, when tileplan saved them (the edge polarity)
    cv::Mat grad;
    if (use_polarity && has_field(rec, "plan.gradient_image")) grad = load_plan_image("plan.gradient_image");
    return plan_edges_from_image(img, g, grad.empty() ? nullptr : &grad);
  }

  void run(Job& j, MatchWorkspace& ws) const {
    try {
      cv::Mat gray;
      PlanEdges e = edges_of(j.rec, j.where, j.index, j.prior->theta, floor ? &gray : nullptr);
      j.result = match_frame(e, *j.prior, opt, &ws);
      if (floor)
        refine_match_photometric(j.result, gray, *floor, opt, &ws.photo,
                                 frame_pixel_format(j.rec, j.where) == PixelFormat::bayer_rggb8);
      j.result.prior_cov = j.prior_cov;
      j.rec["match"] = to_json(j.result, opt);
      if (!overlay_dir.empty()) write_pictures(j, e);
    } catch (...) {
      j.error = std::current_exception();
    }
  }

  void write_pictures(const Job& j, const PlanEdges& e) const {
    const long frame = j.rec.contains("frame") && j.rec["frame"].is_number_integer() ? j.rec["frame"].get<long>() : j.index;
    char name[64];
    std::snprintf(name, sizeof name, "%06ld", frame);
    write_image(overlay_dir / (std::string("match-") + name + ".png"), match_overlay(e, j.result, opt));
    const cv::Mat heat = modspace_heatmap(j.result);
    if (!heat.empty()) write_image(overlay_dir / (std::string("modspace-") + name + ".png"), heat);
  }
};

std::optional<Pose2> record_prior(const Json& rec, const Where& w) {
  if (!rec.contains("prior")) return std::nullopt;
  return Pose2{require_number(rec, "prior.x", w), require_number(rec, "prior.y", w),
               require_number(rec, "prior.theta", w)};
}

}  // namespace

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
      ->check(CLI::NonNegativeNumber);
  double gate_reset_time = 2.0;
  add_duration_option(app, "--gate-reset-time", gate_reset_time,
                      "Tracking mode: and only when the gated measurements span at least this (default 2s)");
  add_angle_option(app, "--window", opt.window, "Half-width of the heading window around the prior (default 2deg)");
  add_angle_option(app, "--theta-step", opt.theta_step, "Heading bin (default 0.1deg)");
  add_length_option(app, "--rho-step", opt.rho_step, "Hough rho bin (default: the plan cell)");
  app.add_option("--alpha", opt.alpha, "Band normalization weight in [0, 1] (default 0.5)")->type_name("A");
  add_length_option(app, "--smooth", opt.smooth, "Cyclic smoothing half-width of the mod-space rows and offset functions (default 18mm)");
  app.add_flag("--weighted", opt.weighted, "Vote with the points' weights (a plan-view image's edge strength) instead of 1; with --calib, --weight implies it");
  app.add_option("--hough-stride", opt.hough_stride, "Heading search on every N-th edge point (default 1)")
      ->type_name("N");
  app.add_flag("--no-refine", no_refine, "Skip the least-squares refinement (Hough peaks only)");
  add_length_option(app, "--inlier-band", opt.inlier_band, "Refinement: Tukey band, points this close to a grid line (default 25mm)");
  app.add_option("--refine-iterations", opt.refine_iterations, "Most refinement steps per pass (default 10)")->type_name("N");
  app.add_option("--refine-passes", opt.refine_passes,
                 "Refinement passes, each selecting the inliers around the previous one's grid (default 2)")
      ->type_name("N");
  std::string line_model = "pair";
  app.add_option("--line-model", line_model,
                 "Refinement: a grout line's points as two edges at a fitted distance (pair, default) or one line (single)")
      ->type_name("NAME")
      ->check(CLI::IsMember({"pair", "single"}));
  add_length_option(app, "--pair-band", opt.pair_band, "Refinement, pair model: Tukey band around each edge (default 15mm)");
  bool no_side_balance = false;
  app.add_flag("--no-side-balance", no_side_balance,
               "Refinement, single model: offsets from all points, without weighing the two edges of the lines alike");
  app.add_option("--threads", threads, "Worker threads when priors come from the records (default 1)")
      ->type_name("N")
      ->check(CLI::Range(1, 64));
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
                    "Photometric refinement: nominal grout width (default 3mm)");
  add_length_option(app, "--photo-window", opt.photo.window,
                    "Photometric refinement: half-width of each grout line's brightness profile (default 15mm)");
  add_length_option(app, "--photo-slice", opt.photo.slice,
                    "Photometric refinement: length of the stretches of line fitted one by one (default 15cm)");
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

    Matcher m;
    m.opt = opt;
    std::unique_ptr<CalibTable> calib;
    if (!calib_path.empty()) {
      calib = std::make_unique<CalibTable>(CalibTable::load(calib_path));
      PlanRunOptions ro;
      apply_edge_cli_options(edge_cli, ro);
      // Camera frames carry the gradient at every edge point; the fit measures the edge polarity
      // with it (plan-view images carry it in tileplan's gradient image).
      ro.plan.gradients = !no_polarity;
      // In-process edges carry the weights --weight gives them, and voting with them is what
      // --weight asks for; --weighted alone would vote with weights that are all 1.
      if (edge_cli.weight != "none")
        m.opt.weighted = true;
      else if (opt.weighted)
        throw UsageError("--weighted with --calib: give the points' weight with --weight strength, area or strength+area");
      ro.timing = !no_timing;
      ro.calib_name = calib_path;
      m.runner = std::make_unique<PlanRunner>(*calib, ro);
      if (m.opt.photometric != PhotometricMode::off)
        m.floor = std::make_unique<FloorPixels>(FloorPixels::from_calib(*calib, m.opt.photo.sample));
    } else if (app.count("--photometric") || app.count("--photo-contrast") || app.count("--photo-noise") ||
               app.count("--photo-polarity") || app.count("--grout-width") ||
               app.count("--photo-window") || app.count("--photo-slice") || app.count("--photo-sample")) {
      throw UsageError("the photometric options (--photometric, --photo-contrast, --photo-noise, --photo-polarity, --grout-width, "
                       "--photo-window, --photo-slice, --photo-sample) need --calib: plan-view images carry no gray image");
    } else if (edge_cli_options_given(edge_cli)) {
      throw UsageError("the edge options (--detector, --low, --high, --fixed-threshold, --guard, --guard-radius, --bayer, --mask, "
                       "--edge-smooth, --weight, --direction-filter, --thin) need --calib");
    }
    if (!overlay.empty()) {
      std::error_code ec;
      fs::create_directories(overlay, ec);
      if (ec) throw IoError(overlay + ": cannot create directory: " + ec.message());
      m.overlay_dir = overlay;
    }
    m.use_polarity = !no_polarity;

    std::optional<OdometryTrack> odom;
    std::optional<PoseTracker> tracker;
    CredibilityParams cred;
    if (!odom_path.empty()) {
      odom = read_odometry_file(odom_path, common.skip_invalid, common.root);
      const Eigen::Vector3d sd = parse_pose_std(start_std, "--start-std");
      tracker.emplace(*odom, parse_pose(start_text), std::nullopt, noise.resolve(),
                      Eigen::Matrix3d(sd.cwiseProduct(sd).asDiagonal()));
      if (!(gate_reset_time >= 0)) throw UsageError("--gate-reset-time: must be >= 0");
      tracker->set_gate_reset(gate_reset, gate_reset_time);
      cred = CredibilityParams::load(cred_path.empty() ? share_file("credibility.json") : cred_path);
    } else if (!cred_path.empty()) {
      throw UsageError("--cred-params is for tracking mode (--odom, --start)");
    } else if (!noise.file.empty() || app.count("--start-std") > 0 || app.count("--gate-reset") > 0 ||
               std::any_of(noise.overrides.begin(), noise.overrides.end(), [](const auto& v) { return v.has_value(); })) {
      throw UsageError("--noise, --noise-*, --start-std and --gate-reset are for tracking mode (--odom, --start)");
    }

    auto reader = RecordReader::open(input, common.root);
    m.base_dir = reader->base_dir();
    RecordOutput out(output);
    const int nthreads = tracker ? 1 : threads;
    if (tracker && threads > 1) log_verbose("tracking mode: priors depend on earlier frames, running on one thread");
    std::vector<MatchWorkspace> ws(static_cast<size_t>(nthreads));
    long index = 0, skipped = 0, matched = 0, failed = 0, trusted = 0;
    bool eof = false;
    const size_t batch = static_cast<size_t>(nthreads) * 8;
    auto skip_or_throw = [&](const std::exception_ptr& e) {
      try {
        std::rethrow_exception(e);
      } catch (const InputError& ex) {
        if (!common.skip_invalid) throw;
        ++skipped;
        log_warn(std::string(ex.what()) + " (skipped)");
      }
    };
    while (!eof) {
      std::vector<Job> jobs;
      while (jobs.size() < batch) {
        Job j;
        try {
          if (!reader->next(j.rec)) {
            eof = true;
            break;
          }
          j.where = reader->where();
          j.index = index++;
          j.prior = record_prior(j.rec, j.where);
          if (!j.prior && !tracker)
            throw InputError(j.where.file, j.where.line, "prior",
                             "missing (frames without a prior need tracking mode: --odom and --start)");
        } catch (const InputError&) {
          if (!common.skip_invalid) throw;
          skip_or_throw(std::current_exception());
          continue;
        }
        jobs.push_back(std::move(j));
        if (tracker) break;  // sequential: the next prior depends on this result
      }
      if (jobs.empty()) continue;
      if (tracker) {
        Job& j = jobs.front();
        try {
          const double t = require_number(j.rec, "t", j.where);
          if (!j.prior) {
            j.prior = tracker->prior_at(t, j.where.file + ":" + std::to_string(j.where.line) + ": t");
            std::array<double, 9> cov;
            Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(cov.data()) = tracker->prior_cov();
            j.prior_cov = cov;
          }
          m.run(j, ws[0]);
          if (!j.error && j.result.ok) {
            const CredibilityResult c = assess_match_result(j.result, cred);
            const bool ok = match_trusted(c);
            const std::array<double, 9> r = measurement_covariance(c);
            tracker->update(t, j.result.pose, ok, Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data()),
                            c.prior_gated);
            trusted += ok;
          }
        } catch (...) {
          j.error = std::current_exception();
        }
      } else if (nthreads == 1 || jobs.size() == 1) {
        for (Job& j : jobs) m.run(j, ws[0]);
      } else {
        std::atomic<size_t> next{0};
        std::vector<std::thread> pool;
        for (int t = 0; t < nthreads; ++t)
          pool.emplace_back([&, t] {
            for (size_t i; (i = next++) < jobs.size();) m.run(jobs[i], ws[static_cast<size_t>(t)]);
          });
        for (auto& th : pool) th.join();
      }
      for (Job& j : jobs) {
        if (j.error) {
          skip_or_throw(j.error);
          continue;
        }
        out.write(j.rec);
        ++matched;
        failed += !j.result.ok;
      }
    }
    out.commit();
    if (skipped) log_warn("skipped " + std::to_string(skipped) + " invalid record(s)");
    log_verbose(std::to_string(matched) + " record(s) matched, " + std::to_string(failed) + " without a result" +
                (tracker ? ", " + std::to_string(trusted) + " trusted (tracking anchors), " +
                                 std::to_string(tracker->gate_resets()) + " gate resets"
                           : std::string()));
  });
}
