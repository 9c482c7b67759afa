// bench_accuracy: the accuracy-and-trust half of bench/ (driven by bench/run.sh).
//
//   bench_accuracy match --run DIR -o FILE [--params FILE]
//       in-process plan + match of a tilesim run (records gain "match"), for when the tilematch
//       tool is not available; frames without a prior are tracked on the run's odometry from
//       the first true pose, re-anchoring on credible matches (as tilematch's tracking mode).
//   bench_accuracy merge OUT_RECORDS OUT_TRUTH RECORDS TRUTH [RECORDS TRUTH ...]
//       concatenates runs for `tilecred learn`, renumbering frames (run i: frame + i * 1000000).
//   bench_accuracy stats --name NAME --records FILE --truth FILE -o FILE.json
//       per-run trust and error statistics of records with "match" and "cred".
//   bench_accuracy table STATS.json...        Markdown table of the accuracy statistics.
//   bench_accuracy rss -o FILE.json -- CMD ARGS...
//       runs CMD, writes {"max_rss_kb", "wall_s", "exit"} (getrusage of the child).
//   bench_accuracy summary --speed S.json --stats-dir DIR [--fresh-dir DIR] --fuse F.json --calib NAME=REPORT...
//                          --pipe P.json --rss R.json...
//       the README block: targets against measured values.
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "tileloc/io/bayer.hpp"
#include "tileloc/calib/table.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/plan/plan.hpp"
#include "tileloc/tool/edge_options.hpp"
#include "tileloc/track/run_match.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/io/truth.hpp"

namespace fs = std::filesystem;
using namespace tileloc;

namespace {

[[noreturn]] void die(const std::string& m) {
  std::cerr << "bench_accuracy: " << m << "\n";
  std::exit(2);
}

Pose2 pose_of(const Json& j) { return {j.at("x").get<double>(), j.at("y").get<double>(), j.at("theta").get<double>()}; }

std::string fmt(double x, int prec = 2) {
  if (!std::isfinite(x)) return "–";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, x);
  return b;
}

TileGrid run_grid(const fs::path& dir) {
  TileGrid g;
  if (!fs::exists(dir / "run.json")) return g;
  const Json run = read_json_file(dir / "run.json");
  if (run.contains("grid") && run["grid"].is_object()) {
    const Json& j = run["grid"];
    g.period_x = j.value("period_x", g.period_x);
    g.period_y = j.value("period_y", g.period_y);
    g.origin_x = j.value("origin_x", g.origin_x);
    g.origin_y = j.value("origin_y", g.origin_y);
  }
  return g;
}

// ------------------------------------------------------------------ match (in-process fallback)

int cmd_match(const std::vector<std::string>& args) {
  std::string run, out, params;
  for (size_t i = 0; i < args.size(); ++i) {
    auto val = [&]() {
      if (i + 1 >= args.size()) die("missing value for " + args[i]);
      return args[++i];
    };
    if (args[i] == "--run") run = val();
    else if (args[i] == "-o") out = val();
    else if (args[i] == "--params") params = val();
    else die("match: unknown argument " + args[i]);
  }
  if (run.empty() || out.empty()) die("match: --run and -o are required");
  const fs::path dir = run;
  // tilematch --calib calib-exact.json with its defaults, tracked from the true start pose where
  // the frames carry no prior: the same loop as the tool (run_match).
  const CalibTable calib = CalibTable::load(dir / "calib-exact.json");
  RunMatchOptions ro;
  ro.frame.match.grid = run_grid(dir);
  ro.frame.match.timing = false;
  ro.frame.calib = &calib;
  apply_edge_cli_options(EdgeCliOptions{}, ro.frame.plan);
  ro.frame.plan.timing = false;
  const TruthRecords truth = read_truth((dir / "truth.jsonl").string());
  if (truth.first_frame && fs::exists(dir / "odom.jsonl")) {
    TrackingOptions t;
    t.odometry = read_odometry_file((dir / "odom.jsonl").string());
    t.start = *truth.first_frame;
    const Eigen::Vector3d sd = parse_pose_std("5cm,5cm,2deg", "--start-std");  // tilematch's default
    t.start_cov = sd.cwiseProduct(sd).asDiagonal();
    t.noise = ProcessNoiseOptions{}.resolve();
    t.cred = CredibilityParams::load(params.empty() ? share_file("credibility.json") : params);
    ro.tracking = std::move(t);
  }
  auto rr = RecordReader::open((dir / "frames.jsonl").string());
  RecordOutput out_file(out);
  run_match(*rr, out_file.writer(), ro);
  out_file.commit();
  return 0;
}

// ------------------------------------------------------------------ merge

int cmd_merge(const std::vector<std::string>& args) {
  if (args.size() < 4 || args.size() % 2 != 0) die("merge: OUT_RECORDS OUT_TRUTH (RECORDS TRUTH)...");
  RecordOutput orec(args[0]), otru(args[1]);
  for (size_t k = 2; k + 1 < args.size(); k += 2) {
    const long long off = static_cast<long long>((k - 2) / 2) * 1000000LL;
    {
      auto rr = RecordReader::open(args[k]);
      Json r;
      while (rr->next(r)) {
        if (r.contains("frame")) r["frame"] = r["frame"].get<long long>() + off;
        // image paths are relative to the run: make them absolute so the merged file works anywhere
        if (r.contains("image") && r["image"].is_string()) r["image"] = rr->resolve(r["image"].get<std::string>()).string();
        orec.writer().write(r);
      }
    }
    auto rt = RecordReader::open(args[k + 1]);
    Json r;
    while (rt->next(r)) {
      if (r.value("kind", "") != "frame") continue;
      r["frame"] = r["frame"].get<long long>() + off;
      otru.writer().write(r);
    }
  }
  orec.commit();
  otru.commit();
  return 0;
}

// ------------------------------------------------------------------ stats

struct Acc {
  std::vector<double> v;
  void add(double x) { v.push_back(std::abs(x)); }
  Json to_json(double scale) const {
    if (v.empty()) return Json{{"n", 0}, {"rms", nullptr}, {"p95", nullptr}, {"max", nullptr}};
    std::vector<double> s = v;
    std::sort(s.begin(), s.end());
    double ss = 0;
    for (double x : s) ss += x * x;
    const double rms = std::sqrt(ss / static_cast<double>(s.size()));
    const size_t i95 = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(s.size()))) - 1;
    return Json{{"n", s.size()}, {"rms", rms * scale}, {"p95", s[std::min(i95, s.size() - 1)] * scale}, {"max", s.back() * scale}};
  }
};

// The variance tilecred assigned to trusted measurements against their mean squared error (the
// issue's target: within a factor of 2).
// Besides, frame by frame over the trusted frames within the tolerance (a false trust is counted
// as such, not as a calibration error): the sum of e^2 / assigned variance (its mean, the
// normalized estimation error squared, is 1 for a calibrated model) and the frames beyond
// 3 standard deviations (0.27% for Gaussian errors).
struct VarCheck {
  double assigned = 0, sq = 0, nees = 0;
  long n = 0, n_good = 0, beyond3 = 0;
  void add(double err, double var, double tol) {
    assigned += var, sq += err * err, ++n;
    if (std::abs(err) <= tol && var > 0) nees += err * err / var, ++n_good, beyond3 += err * err > 9 * var;
  }
  Json to_json(double scale2) const {
    Json j = {{"n", n}, {"assigned", nullptr}, {"measured", nullptr}, {"ratio", nullptr},
              {"nees_sum", nees}, {"nees_n", n_good}, {"beyond_3sigma", beyond3}};
    if (n == 0) return j;
    const double a = assigned / n, m = sq / n;
    j["assigned"] = a * scale2, j["measured"] = m * scale2, j["ratio"] = m > 0 ? Json(a / m) : Json(nullptr);
    return j;
  }
};

int cmd_stats(const std::vector<std::string>& args) {
  std::string name, recs, truth_path, out;
  for (size_t i = 0; i < args.size(); ++i) {
    auto val = [&]() {
      if (i + 1 >= args.size()) die("missing value for " + args[i]);
      return args[++i];
    };
    if (args[i] == "--name") name = val();
    else if (args[i] == "--records") recs = val();
    else if (args[i] == "--truth") truth_path = val();
    else if (args[i] == "-o") out = val();
    else die("stats: unknown argument " + args[i]);
  }
  if (recs.empty() || truth_path.empty() || out.empty()) die("stats: --records, --truth and -o are required");
  const TruthRecords truth = read_truth(truth_path);
  const double tol_pos = 0.5 * kInch, tol_th = deg2rad(0.5);
  long frames = 0, ok = 0, tx = 0, ty = 0, tth = 0, tall = 0;
  long false_x = 0, false_y = 0, false_th = 0, bad_unx = 0, bad_uny = 0, bad_unth = 0;
  Acc t_x, t_y, t_pos, t_th, u_x, u_y, u_pos, u_th;
  VarCheck vx, vy, vth;
  auto rr = RecordReader::open(recs);
  Json r;
  while (rr->next(r)) {
    ++frames;
    const auto it = truth.frames.find(r.at("frame").get<long long>());
    if (it == truth.frames.end()) die("stats: frame " + r.at("frame").dump() + " not in " + truth_path);
    const Json& m = r.at("match");
    const Json& c = r.at("cred");
    const bool trx = c.at("x").at("trusted").get<bool>(), trY = c.at("y").at("trusted").get<bool>(),
               trth = c.at("theta").at("trusted").get<bool>();
    tx += trx;
    ty += trY;
    tth += trth;
    tall += trx && trY && trth;
    if (!m.value("ok", false) || !m.contains("pose")) continue;
    ++ok;
    const Pose2 e = pose_of(m.at("pose")), g = it->second;
    const double dx = e.x - g.x, dy = e.y - g.y, dth = angle_diff(e.theta, g.theta);
    auto var_of = [&](const char* k) { const Json& v = c.at(k).at("variance"); return v.is_number() ? v.get<double>() : 0.0; };
    if (trx) vx.add(dx, var_of("x"), tol_pos);
    if (trY) vy.add(dy, var_of("y"), tol_pos);
    if (trth) vth.add(dth, var_of("theta"), tol_th);
    (trx ? t_x : u_x).add(dx);
    (trY ? t_y : u_y).add(dy);
    (trth ? t_th : u_th).add(dth);
    ((trx && trY) ? t_pos : u_pos).add(std::hypot(dx, dy));
    if (trx && std::abs(dx) > tol_pos) ++false_x;
    if (trY && std::abs(dy) > tol_pos) ++false_y;
    if (trth && std::abs(dth) > tol_th) ++false_th;
    if (!trx && std::abs(dx) > tol_pos) ++bad_unx;
    if (!trY && std::abs(dy) > tol_pos) ++bad_uny;
    if (!trth && std::abs(dth) > tol_th) ++bad_unth;
  }
  const double mm = 1000.0, deg = 180.0 / kPi;
  Json j = {{"version", 1},
            {"name", name},
            {"frames", frames},
            {"ok", ok},
            {"trusted", {{"x", tx}, {"y", ty}, {"theta", tth}, {"all", tall}}},
            {"trusted_err",
             {{"x_mm", t_x.to_json(mm)}, {"y_mm", t_y.to_json(mm)}, {"pos_mm", t_pos.to_json(mm)}, {"theta_deg", t_th.to_json(deg)}}},
            {"untrusted_err",
             {{"x_mm", u_x.to_json(mm)}, {"y_mm", u_y.to_json(mm)}, {"pos_mm", u_pos.to_json(mm)}, {"theta_deg", u_th.to_json(deg)}}},
            {"false_trusts", {{"x", false_x}, {"y", false_y}, {"theta", false_th}, {"total", false_x + false_y + false_th}}},
            {"rejected_bad", {{"x", bad_unx}, {"y", bad_uny}, {"theta", bad_unth}}},
            {"variance", {{"x_mm2", vx.to_json(mm * mm)}, {"y_mm2", vy.to_json(mm * mm)}, {"theta_deg2", vth.to_json(deg * deg)}}}};
  write_json_file(out, j);
  return 0;
}

// ------------------------------------------------------------------ table

std::string num(const Json& j, const char* k, int prec) {
  if (!j.contains(k) || !j[k].is_number()) return "–";
  return fmt(j[k].get<double>(), prec);
}

std::string ratio(const Json& s, const char* k) {
  if (!s.contains("variance")) return "–";
  return num(s["variance"][k], "ratio", 2);
}

int cmd_table(const std::vector<std::string>& args) {
  std::vector<Json> st;
  for (const auto& a : args) st.push_back(read_json_file(a));
  std::cout << "| preset | frames | results | trusted x / y / θ | trusted position error mm (RMS / p95 / max) | "
               "trusted heading error deg (RMS / p95 / max) | false trusts x / y / θ | untrusted position error mm "
               "(RMS / p95 / max) | untrusted heading error deg (RMS / p95 / max) | bad frames rejected x / y / θ | "
               "assigned variance / trusted mean squared error x / y / θ |\n";
  std::cout << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const Json& s : st) {
    const double n = std::max<double>(1, s["frames"].get<double>());
    auto pct = [&](const char* k) { return fmt(100.0 * s["trusted"][k].get<double>() / n, 0) + "%"; };
    auto e3 = [&](const Json& e, int p) { return num(e, "rms", p) + " / " + num(e, "p95", p) + " / " + num(e, "max", p); };
    std::cout << "| " << s["name"].get<std::string>() << " | " << s["frames"] << " | " << s["ok"] << " | " << pct("x") << " / "
              << pct("y") << " / " << pct("theta") << " | " << e3(s["trusted_err"]["pos_mm"], 2) << " | "
              << e3(s["trusted_err"]["theta_deg"], 3) << " | " << s["false_trusts"]["x"] << " / " << s["false_trusts"]["y"]
              << " / " << s["false_trusts"]["theta"] << " | " << e3(s["untrusted_err"]["pos_mm"], 1) << " | "
              << e3(s["untrusted_err"]["theta_deg"], 2) << " | " << s["rejected_bad"]["x"] << " / " << s["rejected_bad"]["y"]
              << " / " << s["rejected_bad"]["theta"] << " | " << ratio(s, "x_mm2") << " / " << ratio(s, "y_mm2") << " / "
              << ratio(s, "theta_deg2") << " |\n";
  }
  return 0;
}

// ------------------------------------------------------------------ rss

int cmd_rss(const std::vector<std::string>& args) {
  std::string out;
  size_t i = 0;
  for (; i < args.size(); ++i) {
    if (args[i] == "-o" && i + 1 < args.size()) out = args[++i];
    else if (args[i] == "--") {
      ++i;
      break;
    } else die("rss: usage: rss -o FILE -- CMD ARGS...");
  }
  if (out.empty() || i >= args.size()) die("rss: usage: rss -o FILE -- CMD ARGS...");
  std::vector<char*> argv;
  for (size_t k = i; k < args.size(); ++k) argv.push_back(const_cast<char*>(args[k].c_str()));
  argv.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) die("rss: fork failed");
  if (pid == 0) {
    execvp(argv[0], argv.data());
    std::perror("execvp");
    _exit(127);
  }
  int status = 0;
  rusage ru{};
  if (wait4(pid, &status, 0, &ru) < 0) die("rss: wait4 failed");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  const double user = static_cast<double>(ru.ru_utime.tv_sec) + 1e-6 * static_cast<double>(ru.ru_utime.tv_usec);
  const double sys = static_cast<double>(ru.ru_stime.tv_sec) + 1e-6 * static_cast<double>(ru.ru_stime.tv_usec);
  // Note: the child's peak RSS includes the forked copy of this process before exec (~10 MB);
  // bench/run.sh prefers /usr/bin/time, whose own image is small.
  write_json_file(out, Json{{"version", 1}, {"command", args[i]}, {"max_rss_kb", ru.ru_maxrss}, {"wall_s", wall},
                            {"user_s", user}, {"sys_s", sys}, {"exit", code}, {"via", "bench_accuracy rss (fork+exec)"}});
  return code;
}

// ------------------------------------------------------------------ summary (README block)

std::optional<Json> try_read(const std::string& p) {
  if (p.empty() || !fs::exists(p)) return std::nullopt;
  try {
    return read_json_file(p);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}
double getd(const Json& j, std::initializer_list<const char*> path) {
  const Json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return std::nan("");
    p = &(*p)[k];
  }
  return p->is_number() ? p->get<double>() : std::nan("");
}
std::string verdict(bool ok) { return ok ? "yes" : "**no**"; }

int cmd_summary(const std::vector<std::string>& args) {
  std::string speed, stats_dir, fresh_dir, fuse, pipe;
  std::vector<std::pair<std::string, std::string>> calib, rss;
  for (size_t i = 0; i < args.size(); ++i) {
    auto val = [&]() {
      if (i + 1 >= args.size()) die("missing value for " + args[i]);
      return args[++i];
    };
    auto pair = [&](const std::string& v) {
      const auto p = v.find('=');
      if (p == std::string::npos) die("expected NAME=FILE: " + v);
      return std::make_pair(v.substr(0, p), v.substr(p + 1));
    };
    if (args[i] == "--speed") speed = val();
    else if (args[i] == "--stats-dir") stats_dir = val();
    else if (args[i] == "--fresh-dir") fresh_dir = val();
    else if (args[i] == "--fuse") fuse = val();
    else if (args[i] == "--pipe") pipe = val();
    else if (args[i] == "--calib") calib.push_back(pair(val()));
    else if (args[i] == "--rss") rss.push_back(pair(val()));
    else die("summary: unknown argument " + args[i]);
  }
  std::ostringstream o;
  const auto sp = try_read(speed);
  if (sp) {
    o << "Measured by `bench/run.sh` on " << (*sp)["cpu"].get<std::string>() << " (" << (*sp)["cpus"] << " logical CPUs, load "
      << (*sp)["loadavg"].get<std::string>() << "), " << (*sp)["build"].get<std::string>() << " build, OpenCV "
      << (*sp)["opencv"].get<std::string>() << ". Full tables: [bench/results/results.md](bench/results/results.md).\n\n";
  }
  o << "| target | goal | measured | met |\n|---|---|---|---|\n";
  if (sp) {
    const double med = getd(*sp, {"ours_ms_median"}), spd = getd(*sp, {"speedup"});
    const double f1 = getd(*sp, {"fps_1"}), fn = getd(*sp, {"fps_n"});
    o << "| whole path per frame, one core (median CPU time) | <= 2 ms | " << fmt(med, 2) << " ms (p10–p90 "
      << fmt(getd(*sp, {"ours_ms_p10"}), 2) << "–" << fmt(getd(*sp, {"ours_ms_p90"}), 2) << "); thesis 36 ms | "
      << verdict(med <= 2.0) << " |\n";
    const double same = getd(*sp, {"baseline_same_thresholds_ms"});
    o << "| speed vs plain OpenCV baseline, same run | >= 10x | " << fmt(spd, 1) << "x (" << fmt(getd(*sp, {"baseline_ms_median"}), 1)
      << " ms vs " << fmt(med, 2) << " ms; baseline with its own best thresholds";
    if (std::isfinite(same)) {
      const double g = getd(*sp, {"baseline_same_thresholds_good"});
      o << ", " << fmt(same, 1) << " ms with tileloc's thresholds"
        << (g == 0 ? std::string(", where it finds no grid") : ", good on " + fmt(g, 0) + " tuning frames");
    }
    o << ") | " << verdict(spd >= 10) << " |\n";
    const int tn = (*sp).value("threads_n", 1);
    if (tn > 1) {
      const double cn = getd(*sp, {"cores_n"});
      // the median of the interleaved rounds' own ratios (bench_speed), else the ratio of the medians
      const double ratio = sp->contains("scaling_ratio") && (*sp)["scaling_ratio"].is_number()
                               ? (*sp)["scaling_ratio"].get<double>()
                               : fn / f1;
      o << "| throughput " << tn << " threads vs 1 | >= 1.8x | " << fmt(ratio, 2) << "x (median of "
        << (*sp).value("scaling_rounds", 1) << " interleaved rounds; medians " << fmt(fn, 0) << " vs " << fmt(f1, 0)
        << " frames/s)";
      if (std::isfinite(cn) && cn < 0.9 * tn)
        o << " (the " << tn << "-thread run got only " << fmt(cn, 2) << " cores: machine busy, not conclusive)";
      o << " | " << verdict(ratio >= 1.8) << " |\n";
    }
  }
  // accuracy over all presets' trusted frames
  struct Aggregate {
    double worst_pos = 0, worst_th = 0;
    std::string wp, wt;
    long falses = 0, frames = 0, trusted = 0;
    size_t runs = 0;
    // issue 7's trusted-fraction targets: the worst axis of any run, per floor class (the
    // distracter and noise presets are held to 80%, the clean and mildly dirty ones to 95%)
    double worst_frac[2] = {2, 2};
    std::string wf[2];
    // assigned variance / trusted error variance per axis and run: how many within [1/2, 2]
    long ratios = 0, ratios_in = 0;
    double worst_ratio = 1;
    std::string wr;
    // the variance model's calibration pooled over the runs, per axis (VarCheck)
    double nees[3] = {0, 0, 0};
    long nees_n[3] = {0, 0, 0}, beyond3[3] = {0, 0, 0};
  };
  auto aggregate = [](const std::string& dir) {
    Aggregate a;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      const Json s = read_json_file(f);
      const std::string name = s["name"].get<std::string>();
      const double p = getd(s, {"trusted_err", "pos_mm", "rms"}), t = getd(s, {"trusted_err", "theta_deg", "rms"});
      if (std::isfinite(p) && p > a.worst_pos) a.worst_pos = p, a.wp = name;
      if (std::isfinite(t) && t > a.worst_th) a.worst_th = t, a.wt = name;
      const std::string preset = name.substr(0, name.find(' '));
      const int cls = preset == "distracters" || preset == "noise" ? 1 : 0;
      const double nf = s["frames"].get<double>();
      for (const char* ax : {"x", "y", "theta"}) {
        const double f = nf > 0 ? s["trusted"][ax].get<double>() / nf : 0.0;
        if (f < a.worst_frac[cls]) a.worst_frac[cls] = f, a.wf[cls] = name + " " + ax;
      }
      int axis_index = 0;
      for (auto [key, axis] : {std::pair{"x_mm2", "x"}, std::pair{"y_mm2", "y"}, std::pair{"theta_deg2", "theta"}}) {
        const int ai = axis_index++;
        if (const double ns = getd(s, {"variance", key, "nees_sum"}); std::isfinite(ns)) {
          a.nees[ai] += ns;
          a.nees_n[ai] += static_cast<long>(getd(s, {"variance", key, "nees_n"}));
          a.beyond3[ai] += static_cast<long>(getd(s, {"variance", key, "beyond_3sigma"}));
        }
        const double r = getd(s, {"variance", key, "ratio"});
        if (!std::isfinite(r) || !(r > 0)) continue;
        ++a.ratios;
        a.ratios_in += r >= 0.5 && r <= 2.0;
        if (std::abs(std::log(r)) > std::abs(std::log(a.worst_ratio))) a.worst_ratio = r, a.wr = name + " " + axis;
      }
      a.falses += s["false_trusts"]["total"].get<long>();
      a.frames += s["frames"].get<long>();
      a.trusted += s["trusted"]["all"].get<long>();
    }
    a.runs = files.size();
    return a;
  };
  auto trust_rows = [&o](const Aggregate& a, const std::string& where) {
    const char* cls_name[2] = {"clean and mildly dirty floors", "distracter and noise floors"};
    const double goal[2] = {0.95, 0.80};
    for (int c = 0; c < 2; ++c) {
      if (a.wf[c].empty()) continue;
      o << "| trusted fraction, worst axis, " << cls_name[c] << where << " | >= " << fmt(100 * goal[c], 0) << "% | "
        << fmt(100 * a.worst_frac[c], 0) << "% (" << a.wf[c] << ") | " << verdict(a.worst_frac[c] >= goal[c]) << " |\n";
    }
    if (a.ratios > 0)
      o << "| assigned variance / trusted error variance within 2x" << where << " | all | " << a.ratios_in << " of "
        << a.ratios << " axis ratios (furthest " << fmt(a.worst_ratio, 2) << ", " << a.wr << ") | "
        << verdict(a.ratios_in == a.ratios) << " |\n";
    // The same target pooled frame by frame, where a preset's 10 to 24 frames no longer decide
    // it: the mean of e^2 / assigned variance over every trusted frame within the tolerance.
    if (a.nees_n[0] > 0 && a.nees_n[1] > 0 && a.nees_n[2] > 0) {
      double mean[3];
      bool within = true;
      std::string values, counts, chance, tails, expected;
      for (int k = 0; k < 3; ++k) {
        mean[k] = a.nees[k] / static_cast<double>(a.nees_n[k]);
        within = within && mean[k] >= 0.5 && mean[k] <= 2.0;
        const std::string sep = k ? " / " : "";
        values += sep + fmt(mean[k], 2);
        counts += sep + std::to_string(a.nees_n[k]);
        // independent Gaussian errors: n * mean ~ chi^2(n), about 1 +- 1.96 sqrt(2 / n)
        chance += sep + fmt(1.96 * std::sqrt(2.0 / static_cast<double>(a.nees_n[k])), 2);
        tails += sep + std::to_string(a.beyond3[k]);
        expected += sep + fmt(0.0027 * static_cast<double>(a.nees_n[k]), 1);
      }
      o << "| variance model calibration" << where
        << ": mean squared error / assigned variance, frame by frame, pooled, x / y / θ | 1, within 2x | " << values
        << " (trusted frames within 1/2 in or 0.5 deg: " << counts << "; independent errors would scatter it by +-"
        << chance << "; beyond 3 sigma: " << tails << " of them, Gaussian errors: " << expected << ") | "
        << verdict(within) << " |\n";
    }
  };
  if (!stats_dir.empty() && fs::exists(stats_dir)) {
    const Aggregate a = aggregate(stats_dir);
    o << "| trusted position error RMS, worst preset | <= 3 mm | " << fmt(a.worst_pos, 2) << " mm ("
      << (a.wp.empty() ? "–" : a.wp) << ") | " << verdict(!a.wp.empty() && a.worst_pos <= 3.0) << " |\n";
    o << "| trusted heading error RMS, worst preset | <= 0.1 deg | " << fmt(a.worst_th, 3) << " deg ("
      << (a.wt.empty() ? "–" : a.wt) << ") | " << verdict(!a.wt.empty() && a.worst_th <= 0.1) << " |\n";
    o << "| false trusts (error > 1/2 in or 0.5 deg), all presets | 0 | " << a.falses << " (of " << a.trusted
      << " fully trusted frames, " << a.frames << " frames, " << a.runs
      << " presets; thresholds learned on the other presets) | " << verdict(a.falses == 0) << " |\n";
    trust_rows(a, "");
  }
  // The same on runs rendered with other seeds than the ones anything was learned on, judged with
  // the shipped thresholds: what a user of share/tileloc/credibility.json meets on new data.
  if (!fresh_dir.empty() && fs::exists(fresh_dir)) {
    const Aggregate a = aggregate(fresh_dir);
    if (a.runs > 0) {
      o << "| false trusts on unseen seeds, shipped thresholds | 0 | " << a.falses << " (of " << a.trusted
        << " fully trusted frames, " << a.frames << " frames, " << a.runs << " runs) | " << verdict(a.falses == 0)
        << " |\n";
      o << "| trusted position / heading error RMS on unseen seeds, worst run | <= 3 mm / <= 0.1 deg | "
        << fmt(a.worst_pos, 2) << " mm (" << (a.wp.empty() ? "–" : a.wp) << ") / " << fmt(a.worst_th, 3) << " deg ("
        << (a.wt.empty() ? "–" : a.wt) << ") | "
        << verdict(!a.wp.empty() && a.worst_pos <= 3.0 && a.worst_th <= 0.1) << " |\n";
      trust_rows(a, " (unseen seeds, shipped thresholds)");
    }
  }
  if (const auto fu = try_read(fuse)) {
    o << "| fused `loop` trajectory: RMS / final error | – | " << fmt(1000 * getd(*fu, {"fused", "rms"}), 1) << " / "
      << fmt(1000 * getd(*fu, {"fused", "final"}), 1) << " mm (odometry alone: final " << fmt(1000 * getd(*fu, {"odometry", "final"}), 0)
      << " mm) | – |\n";
  }
  for (const auto& [name, file] : calib)
    if (const auto c = try_read(file))
    {
      const char* k = c->contains("truth") && c->at("truth").contains("plan_to_image_px") ? "plan_to_image_px" : "plan_px";
      o << "| calibration table error vs truth, " << name << " (plan->pixel RMS / max) | – | " << fmt(getd(*c, {"truth", k, "rms"}), 3)
        << " / " << fmt(getd(*c, {"truth", k, "max"}), 2) << " px | – |\n";
    }
  if (const auto p = try_read(pipe)) {
    o << "| tools chained by pipes vs in-process (frames/s) | – | " << fmt(getd(*p, {"pipe_fps"}), 0) << " vs "
      << fmt(getd(*p, {"inprocess_fps"}), 0) << " | – |\n";
  }
  for (const auto& [name, file] : rss)
    if (const auto r = try_read(file)) {
      const double mb = getd(*r, {"max_rss_kb"}) / 1024.0;
      o << "| peak RSS of tilematch, " << name << " | <= 100 MB | " << fmt(mb, 1) << " MB | " << verdict(mb <= 100) << " |\n";
    }
  std::cout << o.str();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: bench_accuracy match|merge|stats|table|rss|summary ...\n";
    return 2;
  }
  const std::string cmd = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  try {
    if (cmd == "match") return cmd_match(args);
    if (cmd == "merge") return cmd_merge(args);
    if (cmd == "stats") return cmd_stats(args);
    if (cmd == "table") return cmd_table(args);
    if (cmd == "rss") return cmd_rss(args);
    if (cmd == "summary") return cmd_summary(args);
  } catch (const std::exception& e) {
    std::cerr << "bench_accuracy " << cmd << ": " << e.what() << "\n";
    return 1;
  }
  std::cerr << "bench_accuracy: unknown command " << cmd << "\n";
  return 2;
}
