// bench_speed: per-stage and end-to-end speed of the in-process tileloc path on tilesim frames,
// side by side with the plain OpenCV pipeline a competent user would write, plus scaling tables.
//
//   bench_speed --run DIR [--max-frames N] [--passes P] [--no-scaling] [--summary FILE]
//   bench_speed --render N          (renders a `loop` run of N Bayer frames into a temp dir first)
//
// Output: Markdown on stdout (machine, build, tables); --summary writes the headline numbers as
// JSON for bench/run.sh. Times are CPU time of the measuring thread (CLOCK_THREAD_CPUTIME_ID), so
// that other processes on a shared machine do not inflate them; the multi-thread throughput is
// wall-clock by nature.
//
// The OpenCV baseline, per frame (all tables and maps prepared once, outside the timing):
//  1. cv::cvtColor(raw, gray, COLOR_BayerBG2GRAY)             (RGGB sensor = OpenCV "BayerBG")
//  2. cv::Sobel x and y (CV_32F, 3x3) + cv::magnitude on the camera image
//  3. cv::remap of the magnitude over the full plan view through plan_to_image (fixed-point
//     maps from cv::convertMaps, bilinear) + cv::inRange with the same [low, high] thresholds
//     -> binary plan-view edge map. Order: edges first, then remap (the thesis order; the
//     thresholds keep their meaning in image gradient units, and the Sobel runs on 0.3 M pixels
//     instead of 0.9 M cells).
//  4. cv::HoughLines on the plan-view edge map, restricted with min_theta/max_theta to the same
//     two heading windows (x and y line families) at the same angle step, rho = 1 cell.
//  5. peak search: the returned lines (with votes) folded modulo the tile period per angle bin,
//     heading = argmax over the angle bins of (best x offset votes + best y offset votes),
//     offsets = the argmax bins, pose = the alias nearest the prior.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/calib/table.hpp"
#include "tileloc/calib/camera.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/cred/credibility.hpp"
#include "tileloc/plan/edges.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/match/hough.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/match/modspace.hpp"
#include "tileloc/plan/plan.hpp"
#include "tileloc/match/pose.hpp"
#include "tileloc/match/record.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/sim/run.hpp"
#include "tileloc/plot/svg_plot.hpp"

namespace fs = std::filesystem;
using namespace tileloc;

namespace {

// ------------------------------------------------------------------ timing helpers

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}
double wall_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Stats {
  std::vector<double> v;
  void add(double x) { v.push_back(x); }
  double q(double p) const {
    if (v.empty()) return std::nan("");
    std::vector<double> s = v;
    std::sort(s.begin(), s.end());
    const double pos = p * static_cast<double>(s.size() - 1);
    const size_t i = static_cast<size_t>(std::floor(pos));
    const double f = pos - static_cast<double>(i);
    return i + 1 < s.size() ? s[i] * (1 - f) + s[i + 1] * f : s[i];
  }
  double median() const { return q(0.5); }
  double mean() const {
    double a = 0;
    for (double x : v) a += x;
    return v.empty() ? std::nan("") : a / static_cast<double>(v.size());
  }
};

std::string fmt(double x, int prec = 3) {
  if (!std::isfinite(x)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, x);
  return b;
}
// Milliseconds with a sensible number of digits.
std::string ms(double x) {
  if (!std::isfinite(x)) return "n/a";
  if (x < 0.01) return fmt(x, 4);
  if (x < 1) return fmt(x, 3);
  if (x < 100) return fmt(x, 2);
  return fmt(x, 0);
}
std::string spread(const Stats& s) { return ms(s.q(0.1)) + " – " + ms(s.q(0.9)); }

// ------------------------------------------------------------------ data

struct Frame {
  long id = 0;
  cv::Mat raw;    // as recorded (Bayer RGGB8 or gray8)
  bool bayer = false;
  cv::Mat gray;   // converted once (for stages that start from gray)
  Pose2 prior, truth;
  bool has_truth = false;
};

struct RunData {
  std::vector<Frame> frames;
  CalibTable calib;
  CameraModel camera;
  bool has_camera = false;
  TileGrid grid;
};

// Deterministic small prior errors for frames without a prior (tracking-mode presets): the
// same spread tilesim uses for its priors (3 cm, 0.4 deg).
Pose2 perturbed(const Pose2& p, long i) {
  auto h = [](uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
  };
  auto u = [&](uint64_t k) { return static_cast<double>(h(static_cast<uint64_t>(i) * 7 + k) >> 11) / 9007199254740992.0 - 0.5; };
  return {p.x + 0.06 * u(1), p.y + 0.06 * u(2), wrap_angle(p.theta + deg2rad(0.8) * u(3))};
}

Pose2 pose_of(const Json& j) { return {j.at("x").get<double>(), j.at("y").get<double>(), j.at("theta").get<double>()}; }

RunData load_run(const fs::path& dir, size_t max_frames) {
  RunData d;
  d.calib = CalibTable::load(dir / "calib-exact.json");
  if (fs::exists(dir / "camera.json")) {
    d.camera = CameraModel::from_json(read_json_file(dir / "camera.json"));
    d.has_camera = true;
  }
  std::map<long, Pose2> truth;
  if (fs::exists(dir / "truth.jsonl")) {
    auto rr = RecordReader::open((dir / "truth.jsonl").string());
    Json r;
    while (rr->next(r))
      if (r.value("kind", "") == "frame") truth[r.at("frame").get<long>()] = pose_of(r);
  }
  if (fs::exists(dir / "run.json")) {
    const Json run = read_json_file(dir / "run.json");
    if (run.contains("grid") && run["grid"].is_object()) {
      const Json& g = run["grid"];
      d.grid.period_x = g.value("period_x", d.grid.period_x);
      d.grid.period_y = g.value("period_y", d.grid.period_y);
      d.grid.origin_x = g.value("origin_x", d.grid.origin_x);
      d.grid.origin_y = g.value("origin_y", d.grid.origin_y);
    }
  }
  auto rr = RecordReader::open((dir / "frames.jsonl").string());
  Json r;
  while (rr->next(r) && d.frames.size() < max_frames) {
    Frame f;
    f.id = r.value("frame", static_cast<long>(d.frames.size()));
    f.raw = load_mono8(rr->resolve(r.at("image").get<std::string>()), "image");
    f.bayer = r.value("pixel", "gray8") == "bayer_rggb8";
    f.gray = f.bayer ? bayer_rggb_to_gray(f.raw, BayerMethod::direct) : f.raw;
    auto t = truth.find(f.id);
    if (t != truth.end()) {
      f.truth = t->second;
      f.has_truth = true;
    }
    if (r.contains("prior") && r["prior"].is_object()) f.prior = pose_of(r["prior"]);
    else if (f.has_truth) f.prior = perturbed(f.truth, f.id);
    d.frames.push_back(std::move(f));
  }
  if (d.frames.empty()) throw std::runtime_error("no frames in " + (dir / "frames.jsonl").string());
  return d;
}

// ------------------------------------------------------------------ our path

struct OurConfig {
  PlanOptions plan;
  MatchOptions match;
  CredibilityParams cred;
  const FloorPixels* floor = nullptr;  // the photometric refinement's pixels (as tilematch --calib)
};

struct OurResult {
  MatchResult m;
  CredibilityResult c;
  size_t points = 0;
};

// One thread's buffers for our_frame (as a tool's worker holds them).
struct OurWorkspace {
  MatchWorkspace match;
  PlanWorkspace plan;
  PlanEdges edges;
};

// The whole in-process path for one frame.
OurResult our_frame(const Frame& f, const PlanTable& table, const OurConfig& cfg, cv::Mat& gray, OurWorkspace& ws) {
  OurResult r;
  const cv::Mat* g = &f.raw;  // never alias `gray` to a frame's buffer (it is written next frame)
  if (f.bayer) {
    bayer_rggb_to_gray(f.raw, gray, BayerMethod::direct);
    g = &gray;
  }
  PlanEdges& pe = ws.edges;
  plan_edges(*g, table, cfg.plan, ws.plan, pe);
  r.points = pe.points.size();
  r.m = match_frame(pe, f.prior, cfg.match, &ws.match);
  if (cfg.floor) refine_match_photometric(r.m, *g, *cfg.floor, cfg.match, &ws.match.photo, f.bayer);
  r.c = assess_match(view_of(r.m), cfg.cred);
  return r;
}

// ------------------------------------------------------------------ OpenCV baseline

struct Baseline {
  cv::Mat map1, map2;  // fixed-point remap maps (prepared once)
  PlanGeometry plan;
  double low = 40, high = 250;
  int hough_threshold = 30;  // votes (plan cells) a line needs to be returned
};

Baseline make_baseline(const CalibTable& calib, EdgeThresholds thr) {
  Baseline b;
  b.plan = calib.plan;
  cv::Mat m = calib.plan_to_image.clone();
  for (int r = 0; r < m.rows; ++r) {
    cv::Vec2f* p = m.ptr<cv::Vec2f>(r);
    for (int c = 0; c < m.cols; ++c)
      if (std::isnan(p[c][0]) || std::isnan(p[c][1])) p[c] = cv::Vec2f(-10.f, -10.f);
  }
  cv::convertMaps(m, cv::noArray(), b.map1, b.map2, CV_16SC2);
  b.low = thr.low;
  b.high = thr.high;
  return b;
}

struct BaselineTimes {
  double bayer = 0, sobel = 0, remap = 0, hough = 0, peak = 0, total = 0;
};
struct BaselineResult {
  bool ok = false;
  Pose2 pose;
  long edge_cells = 0;
  size_t lines = 0;
  BaselineTimes t;
};

// Buffers reused across frames, as a competent user would.
struct BaselineWork {
  cv::Mat gray, gx, gy, mag, plan_mag, plan_edges;
  std::vector<cv::Vec3f> lx, ly;
  std::vector<float> mx, my;
};

// Robot-frame line (normal angle phi, distance rho) of a plan-image line c cos a + r sin a = rho_img.
inline void image_line_to_robot(const PlanGeometry& p, double a, double rho_img, double& phi, double& rho) {
  const double ca = std::cos(a), sa = std::sin(a);
  phi = -a;
  rho = p.cell * rho_img + p.x_min * ca - p.y_max * sa + 0.5 * p.cell * (ca + sa);
}

BaselineResult baseline_frame(const Frame& f, const Baseline& b, const MatchOptions& o, BaselineWork& w,
                              bool time_stages = true) {
  BaselineResult res;
  auto clk = [&]() { return time_stages ? thread_cpu_ms() : 0.0; };
  const double t0 = clk();
  const cv::Mat* g = &f.raw;
  if (f.bayer) {
    cv::cvtColor(f.raw, w.gray, cv::COLOR_BayerBG2GRAY);
    g = &w.gray;
  }
  const double t1 = clk();
  cv::Sobel(*g, w.gx, CV_32F, 1, 0, 3);
  cv::Sobel(*g, w.gy, CV_32F, 0, 1, 3);
  cv::magnitude(w.gx, w.gy, w.mag);
  const double t2 = clk();
  cv::remap(w.mag, w.plan_mag, b.map1, b.map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::inRange(w.plan_mag, cv::Scalar(b.low), cv::Scalar(b.high), w.plan_edges);
  const double t3 = clk();
  // Heading windows: plan-image line angle a = theta for the x family (normal -theta in the
  // robot frame, the image's rows run along -y), a = theta - 90 deg for the y family.
  const int half = std::max(1, static_cast<int>(std::lround(o.window / o.theta_step)));
  const int nk = 2 * half + 1;
  const double step = o.theta_step;
  const double th0 = f.prior.theta - half * step;
  auto wrap_pi = [](double a) { return a - kPi * std::floor(a / kPi); };  // [0, pi)
  const double ax0 = wrap_pi(th0), ay0 = wrap_pi(th0 - 0.5 * kPi);
  // +0.5 step of slack so that OpenCV's floor((max-min)/step)+1 angle count gives nk bins
  cv::HoughLines(w.plan_edges, w.lx, 1.0, step, b.hough_threshold, 0, 0, ax0, ax0 + (nk - 0.5) * step);
  cv::HoughLines(w.plan_edges, w.ly, 1.0, step, b.hough_threshold, 0, 0, ay0, ay0 + (nk - 0.5) * step);
  const double t4 = clk();
  // Peak search: fold the returned lines modulo the period, per angle bin.
  const double Px = o.grid.period_x, Py = o.grid.period_y;
  const int nrx = bins_per_period(Px, b.plan.cell), nry = bins_per_period(Py, b.plan.cell);
  w.mx.assign(static_cast<size_t>(nk) * nrx, 0.f);
  w.my.assign(static_cast<size_t>(nk) * nry, 0.f);
  auto fold = [&](const std::vector<cv::Vec3f>& lines, double a0, double phi_sign_ref, bool is_x) {
    const double P = is_x ? Px : Py;
    const int nr = is_x ? nrx : nry;
    std::vector<float>& M = is_x ? w.mx : w.my;
    for (const cv::Vec3f& l : lines) {
      const int k = static_cast<int>(std::lround((l[1] - a0) / step));
      if (k < 0 || k >= nk) continue;
      double phi, rho;
      image_line_to_robot(b.plan, l[1], l[0], phi, rho);
      // wanted normal: -theta_k (x) or 90 deg - theta_k (y); flip the line's sign if opposite
      const double th = th0 + k * step;
      const double want = is_x ? -th : 0.5 * kPi - th;
      if (std::cos(phi - want) < 0) rho = -rho;
      (void)phi_sign_ref;
      int j = static_cast<int>(std::floor(pos_mod(rho, P) / P * nr));
      if (j >= nr) j = nr - 1;
      M[static_cast<size_t>(k) * nr + j] += l[2];
    }
  };
  fold(w.lx, ax0, 0, true);
  fold(w.ly, ay0, 0, false);
  int kb = -1, jxb = 0, jyb = 0;
  double best = 0;
  for (int k = 0; k < nk; ++k) {
    const float* rx = &w.mx[static_cast<size_t>(k) * nrx];
    const float* ry = &w.my[static_cast<size_t>(k) * nry];
    const int jx = static_cast<int>(std::max_element(rx, rx + nrx) - rx);
    const int jy = static_cast<int>(std::max_element(ry, ry + nry) - ry);
    const double s = rx[jx] + ry[jy];
    if (s > best) {
      best = s;
      kb = k;
      jxb = jx;
      jyb = jy;
    }
  }
  if (kb >= 0) {
    res.ok = true;
    const double theta = th0 + kb * step;
    const double ox = (jxb + 0.5) * Px / nrx, oy = (jyb + 0.5) * Py / nry;
    res.pose = {resolve_alias(ox, Px, o.grid.origin_x, f.prior.x), resolve_alias(oy, Py, o.grid.origin_y, f.prior.y),
                wrap_angle(theta)};
  }
  const double t5 = clk();
  res.t = {t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t5 - t0};
  res.lines = w.lx.size() + w.ly.size();
  return res;
}

// ------------------------------------------------------------------ accuracy sanity (untrusted)

struct ErrStats {
  long n = 0, ok = 0, good = 0;  // good: |dx|,|dy| <= 1/2 in and |dtheta| <= 0.5 deg
  Stats pos, head;
};
void add_err(ErrStats& e, bool ok, const Pose2& est, const Frame& f) {
  ++e.n;
  if (!ok || !f.has_truth) return;
  ++e.ok;
  const double dx = est.x - f.truth.x, dy = est.y - f.truth.y, dt = angle_diff(est.theta, f.truth.theta);
  e.pos.add(std::hypot(dx, dy));
  e.head.add(std::abs(rad2deg(dt)));
  if (std::abs(dx) <= 0.5 * kInch && std::abs(dy) <= 0.5 * kInch && std::abs(rad2deg(dt)) <= 0.5) ++e.good;
}

// ------------------------------------------------------------------ machine description

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  return "unknown";
}
std::string cpu_mhz() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("cpu MHz", 0) == 0) {
      auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  return "?";
}
std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

#ifndef NDEBUG
constexpr const char* kBuild = "Debug (assertions on)";
#else
constexpr const char* kBuild = "Release (NDEBUG)";
#endif

struct Args {
  std::string run;
  int render = 0;
  size_t max_frames = 200;
  int passes = 2;
  bool scaling = true;
  int threads = 0;  // 0: hardware_concurrency
  std::string summary;
  std::string plot_dir;
  bool verbose = false;
  double base_low = std::nan(""), base_high = std::nan("");
  double profile_s = 0;  // > 0: only loop the whole path this long (for perf), print ms per frame
};

void usage() {
  std::cerr << "usage: bench_speed (--run DIR | --render N) [--max-frames N] [--passes P] [--threads T]\n"
               "                   [--no-scaling] [--summary FILE] [--plot-dir DIR] [--verbose]\n"
               "       bench_speed (--run DIR | --render N) --profile SECONDS   (whole path only, for perf)\n";
}

double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

// Runs fn(frame_index) over all frames split across n threads; returns frames/s (wall) and, in
// *cores, the CPU cores the process actually got (process CPU time / wall time): on a shared
// machine a 2-thread run that gets one core's worth of CPU cannot show its scaling.
double throughput(size_t nframes, int passes, int n, const std::function<void(int, size_t)>& fn,
                  double* cores = nullptr) {
  std::atomic<size_t> next{0};
  const size_t total = nframes * static_cast<size_t>(passes);
  const double c0 = process_cpu_ms();
  const double t0 = wall_ms();
  std::vector<std::thread> th;
  for (int t = 0; t < n; ++t)
    th.emplace_back([&, t]() {
      for (size_t i = next++; i < total; i = next++) fn(t, i % nframes);
    });
  for (auto& x : th) x.join();
  const double dt = wall_ms() - t0;
  if (cores) *cores = (process_cpu_ms() - c0) / dt;
  return 1e3 * static_cast<double>(total) / dt;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        usage();
        std::exit(2);
      }
      return argv[++i];
    };
    if (s == "--run") a.run = val();
    else if (s == "--render") a.render = std::stoi(val());
    else if (s == "--max-frames") a.max_frames = static_cast<size_t>(std::stoul(val()));
    else if (s == "--passes") a.passes = std::max(1, std::stoi(val()));
    else if (s == "--threads") a.threads = std::stoi(val());
    else if (s == "--no-scaling") a.scaling = false;
    else if (s == "--summary") a.summary = val();
    else if (s == "--verbose") a.verbose = true;
    else if (s == "--plot-dir") a.plot_dir = val();
    else if (s == "--baseline-low") a.base_low = std::stod(val());
    else if (s == "--baseline-high") a.base_high = std::stod(val());
    else if (s == "--profile") a.profile_s = std::stod(val());
    else if (s == "-h" || s == "--help") {
      usage();
      return 0;
    } else {
      usage();
      return 2;
    }
  }
  if (a.run.empty() && a.render <= 0) {
    usage();
    return 2;
  }
  try {
    cv::setNumThreads(1);  // single-thread measurements; the throughput runs thread per frame
    fs::path run = a.run;
    if (run.empty()) {
      run = fs::temp_directory_path() / ("bench_speed_run_" + std::to_string(::getpid()));
      SimOptions so;
      so.preset = "loop";
      so.frames = a.render;
      so.bayer = true;
      std::cerr << "bench_speed: rendering " << a.render << " loop frames into " << run << "\n";
      simulate_run(so, run);
    }
    RunData d = load_run(run, a.max_frames);
    const size_t nf = d.frames.size();
    const bool bayer = d.frames.front().bayer;

    OurConfig cfg;
    cfg.match.grid = d.grid;
    cfg.match.timing = false;
    cfg.plan.gradients = true;  // as tilematch --calib: the points carry their gradients
    const FloorPixels floor = FloorPixels::from_calib(d.calib, cfg.match.photo.sample);
    const PlanTable table(d.calib);
    cfg.floor = &floor;
    try {
      cfg.cred = CredibilityParams::load(share_file("credibility.json"));
    } catch (const std::exception&) {
    }
    if (a.profile_s > 0) {
      // Nothing but the whole path, frame after frame, so that a profiler sees only it.
      OurWorkspace ws;
      cv::Mat gray;
      size_t done = 0;
      const double t0 = thread_cpu_ms();
      while (thread_cpu_ms() - t0 < 1000 * a.profile_s) our_frame(d.frames[done++ % nf], table, cfg, gray, ws);
      const double per = (thread_cpu_ms() - t0) / static_cast<double>(done);
      std::cout << "profile: " << done << " frames, " << fmt(per) << " ms per frame (CPU time)\n";
      return 0;
    }
    const EdgeThresholds thr = resolve_thresholds(d.frames.front().gray, cfg.plan.edges);
    Baseline base = make_baseline(d.calib, thr);
    // The baseline gets its own best thresholds: with tileloc's (tuned for edge pixels mapped one
    // by one) the remapped, interpolated magnitude turns most of the far plan view into "edges"
    // and the baseline rarely finds the grid. Tuning: most good answers on the first frames,
    // then the fastest; candidates are listed in the output.
    struct Tune {
      double low, high;
      long good;
      double ms;
    };
    std::vector<Tune> tuning;
    const Baseline same = base;
    ErrStats e_same;
    double same_ms = 0;
    {
      const size_t nt = std::min<size_t>(d.frames.size(), 12);
      const double lows[] = {thr.low, 20, 30, 40, 60};
      const double highs[] = {thr.high, 100, 250, 1e9};
      BaselineWork w2;
      for (double lo : lows)
        for (double hi : highs) {
          if (!(hi > lo)) continue;
          Baseline b = base;
          b.low = lo;
          b.high = hi;
          ErrStats es;
          Stats st;
          for (size_t i = 0; i < nt; ++i) {
            const double t0 = thread_cpu_ms();
            const BaselineResult br = baseline_frame(d.frames[i], b, cfg.match, w2, false);
            st.add(thread_cpu_ms() - t0);
            add_err(es, br.ok, br.pose, d.frames[i]);
          }
          tuning.push_back({lo, hi, es.good, st.median()});
          if (lo == thr.low && hi == thr.high) {
            e_same = es;
            same_ms = st.median();
          }
        }
      const Tune* best = &tuning.front();
      for (const Tune& t : tuning)
        if (t.good > best->good || (t.good == best->good && t.ms < best->ms)) best = &t;
      base.low = best->low;
      base.high = best->high;
    }
    if (std::isfinite(a.base_low)) base.low = a.base_low;
    if (std::isfinite(a.base_high)) base.high = a.base_high;

    const unsigned hc = std::max(1u, std::thread::hardware_concurrency());
    const int nthreads = a.threads > 0 ? a.threads : static_cast<int>(hc);

    std::cout << "## Speed (bench_speed)\n\n";
    std::cout << "- Machine: " << cpu_model() << ", " << hc << " logical CPUs (cpu MHz " << cpu_mhz()
              << "), load average at start " << loadavg() << "\n";
    std::cout << "- Build: " << kBuild << ", compiler " << __VERSION__ << ", OpenCV " << CV_VERSION
              << " (cv::setNumThreads(1) for the single-thread runs)\n";
    std::cout << "- Data: " << nf << " tilesim frames from `" << run.filename().string() << "` ("
              << (bayer ? "raw Bayer RGGB8" : "gray8") << ", " << d.frames.front().raw.cols << "x"
              << d.frames.front().raw.rows << "), " << a.passes << " passes; plan view " << d.calib.plan.cols()
              << "x" << d.calib.plan.rows() << " cells of " << fmt(d.calib.plan.cell * 1000, 3)
              << " mm; Hough window +-" << fmt(rad2deg(cfg.match.window), 1) << " deg at "
              << fmt(rad2deg(cfg.match.theta_step), 2) << " deg; edges sobel [" << fmt(thr.low, 0) << ", "
              << fmt(thr.high, 0) << "]\n";
    std::cout << "- Baseline order: Sobel x+y and magnitude on the camera image, cv::remap of the magnitude over the "
                 "full plan view (fixed-point maps prepared once), cv::inRange [" << fmt(base.low, 0) << ", "
              << (base.high >= 1e8 ? std::string("inf") : fmt(base.high, 0))
              << "] (the baseline's own best thresholds, see below), cv::HoughLines on the two heading windows (same "
                 "angle step, rho = 1 cell, threshold "
              << base.hough_threshold << " votes), peak search folding the lines modulo the tile period.\n";
    std::cout << "- Times: CPU time of the measuring thread per frame (ms), median and p10–p90 over all "
                 "frames and passes; the split inside the matcher (Hough, mod space, pose) is match_frame's own "
                 "wall-clock timing; throughput in frames/s of wall-clock time. The stages are timed one after "
                 "the other on each frame (each finds the frame in the cache), the two whole paths each in a "
                 "stream of their own, frame after frame, as a tool runs them.\n\n";

    // ---------------------------------------------------------------- per-stage
    Stats s_bayer, s_edges, s_map, s_fused, s_fused_noguard, s_quant, s_hough, s_mod, s_refine, s_cred, s_match, s_total;
    Stats s_photo, s_photo_always;  // the default (auto) mode over all frames; always, per refined frame
    size_t photo_refined = 0, photo_frames = 0;
    PlanOptions plan_noguard = cfg.plan;
    plan_noguard.edges.guard.factor = 0;
    Stats b_bayer, b_sobel, b_remap, b_hough, b_peak, b_total;
    Stats n_points, n_cells, n_lines;
    ErrStats e_ours, e_base;
    OurWorkspace ws;
    BaselineWork bw;
    cv::Mat gray, gray_b, alt_plan, alt_gx, alt_gy, alt_mag, alt_edges;
    Stats b_alt;
    for (int pass = 0; pass < a.passes; ++pass) {
      for (size_t i = 0; i < nf; ++i) {
        const Frame& f = d.frames[i];
        // stage by stage (ours)
        double t0 = thread_cpu_ms();
        bayer_rggb_to_gray(f.raw, gray_b, BayerMethod::direct);  // gray8 frames: timed as if raw
        double t1 = thread_cpu_ms();
        s_bayer.add(t1 - t0);
        t0 = thread_cpu_ms();
        const EdgeMap em = detect_edges(f.gray, cfg.plan.edges);
        t1 = thread_cpu_ms();
        s_edges.add(t1 - t0);
        t0 = thread_cpu_ms();
        const PlanEdges pe_sep = plan_edges_from_map(em, table, cfg.plan);
        t1 = thread_cpu_ms();
        s_map.add(t1 - t0);
        t0 = thread_cpu_ms();
        PlanEdges pe, pe_ng;  // fresh per frame, as PlanRunner returns them
        plan_edges(f.gray, table, cfg.plan, ws.plan, pe);
        t1 = thread_cpu_ms();
        s_fused.add(t1 - t0);
        n_points.add(static_cast<double>(pe.points.size()));
        t0 = thread_cpu_ms();
        plan_edges(f.gray, table, plan_noguard, ws.plan, pe_ng);
        t1 = thread_cpu_ms();
        s_fused_noguard.add(t1 - t0);
        (void)pe_ng;
        (void)pe_sep;
        // the matcher as a whole (its own split gives the refinement = pose stage)
        MatchOptions mo = cfg.match;
        mo.timing = true;
        t0 = thread_cpu_ms();
        const MatchResult m = match_frame(pe, f.prior, mo, &ws.match);
        t1 = thread_cpu_ms();
        s_match.add(t1 - t0);
        s_quant.add(std::max(0.0, m.time.total - m.time.hough - m.time.modspace - m.time.refine));
        s_hough.add(m.time.hough);
        s_mod.add(m.time.modspace);
        s_refine.add(m.time.refine);
        {
          // the photometric refinement as the tools run it (auto), and on every frame (always):
          // whether it ran, and its CPU time
          auto refine_timed = [&](PhotometricMode mode) {
            MatchOptions po = mo;
            po.photometric = mode;
            MatchResult mr = m;
            const double ta = thread_cpu_ms();
            refine_match_photometric(mr, f.gray, floor, po, &ws.match.photo, f.bayer);
            return std::pair{mr.photometric.has_value(), thread_cpu_ms() - ta};
          };
          const auto [refined, auto_ms] = refine_timed(mo.photometric);
          s_photo.add(auto_ms);
          photo_refined += refined, ++photo_frames;
          const auto [ran, always_ms] = refine_timed(PhotometricMode::always);
          if (ran) s_photo_always.add(always_ms);
        }
        t0 = thread_cpu_ms();
        const CredibilityResult c = assess_match(view_of(m), cfg.cred);
        t1 = thread_cpu_ms();
        s_cred.add(t1 - t0);
        (void)c;
        // whole path in one go (for the answers; its time is measured in the stream below)
        const OurResult r = our_frame(f, table, cfg, gray, ws);
        if (pass == 0) add_err(e_ours, r.m.ok, r.m.pose, f);
        if (pass == 0 && a.verbose)
          std::fprintf(stderr, "frame %ld: ok %d dx %+.4f dy %+.4f dth %+.4f deg  prior dth %+.3f  points %zu\n", f.id,
                       r.m.ok ? 1 : 0, r.m.pose.x - f.truth.x, r.m.pose.y - f.truth.y,
                       rad2deg(angle_diff(r.m.pose.theta, f.truth.theta)), rad2deg(angle_diff(f.prior.theta, f.truth.theta)),
                       r.points);
        // baseline
        const BaselineResult br = baseline_frame(f, base, cfg.match, bw);
        b_bayer.add(br.t.bayer);
        b_sobel.add(br.t.sobel);
        b_remap.add(br.t.remap);
        b_hough.add(br.t.hough);
        b_peak.add(br.t.peak);
        n_cells.add(static_cast<double>(cv::countNonZero(bw.plan_edges)));
        {  // the other order: remap the gray image first, then Sobel + magnitude + inRange on the plan view
          t0 = thread_cpu_ms();
          cv::remap(f.gray, alt_plan, base.map1, base.map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
          cv::Sobel(alt_plan, alt_gx, CV_32F, 1, 0, 3);
          cv::Sobel(alt_plan, alt_gy, CV_32F, 0, 1, 3);
          cv::magnitude(alt_gx, alt_gy, alt_mag);
          cv::inRange(alt_mag, cv::Scalar(base.low), cv::Scalar(base.high), alt_edges);
          b_alt.add(thread_cpu_ms() - t0);
        }
        n_lines.add(static_cast<double>(br.lines));
        if (pass == 0) add_err(e_base, br.ok, br.pose, f);
        if (pass == 0 && a.verbose)
          std::fprintf(stderr, "frame %ld: baseline ok %d dx %+.4f dy %+.4f dth %+.4f deg  lines %zu\n", f.id, br.ok ? 1 : 0,
                       br.pose.x - f.truth.x, br.pose.y - f.truth.y, rad2deg(angle_diff(br.pose.theta, f.truth.theta)),
                       br.lines);
      }
    }

    // The whole paths, each in a stream of its own: frame after frame, as a tool runs them. In the
    // loop above every stage runs on a frame the stages before it have just read, so the caches
    // hold the frame and the parts of the calibration table it touches: the whole path timed
    // there came out 10-15% faster than in a stream.
    for (int pass = 0; pass < a.passes; ++pass) {
      for (size_t i = 0; i < nf; ++i) {
        const double t0 = thread_cpu_ms();
        const OurResult r = our_frame(d.frames[i], table, cfg, gray, ws);
        s_total.add(thread_cpu_ms() - t0);
        (void)r;
      }
      for (size_t i = 0; i < nf; ++i) b_total.add(baseline_frame(d.frames[i], base, cfg.match, bw).t.total);
    }

    auto row = [](const std::string& name, const Stats& ours, const Stats* base, const std::string& bname) {
      std::cout << "| " << name << " | " << ms(ours.median()) << " | " << spread(ours) << " | ";
      if (base) {
        std::cout << bname << " | " << ms(base->median()) << " | " << spread(*base) << " | "
                  << fmt(ours.median() / base->median(), 3) << " | " << fmt(base->median() / ours.median(), 1)
                  << "x |\n";
      } else {
        std::cout << " | | | | |\n";
      }
    };
    std::cout << "### Per stage, one thread\n\n";
    std::cout << "| stage (tileloc) | median ms | p10–p90 | OpenCV baseline | median ms | p10–p90 | ours/baseline | speedup |\n";
    std::cout << "|---|---:|---:|---|---:|---:|---:|---:|\n";
    row("Bayer -> gray (direct, 3x3 binomial)", s_bayer, &b_bayer, "cvtColor BayerBG2GRAY");
    row("edges (detect_edges sobel)", s_edges, &b_sobel, "Sobel x+y + magnitude");
    row("plan view (edge pixels -> floor)", s_map, &b_remap, "remap full plan view + inRange");
    {
      Stats sum_e = s_fused;  // fused edges + plan view vs the baseline's two stages
      Stats bsum;
      for (size_t i = 0; i < b_sobel.v.size(); ++i) bsum.add(b_sobel.v[i] + b_remap.v[i]);
      row("edges + plan view, fused (plan_edges)", sum_e, &bsum, "Sobel + magnitude + remap + inRange");
    }
    row("  the same without the strong-edge guard", s_fused_noguard, nullptr, "");
    row("Hough windows x+y", s_hough, &b_hough, "HoughLines x2, min/max_theta");
    {
      Stats mp;
      for (size_t i = 0; i < s_mod.v.size(); ++i) mp.add(s_mod.v[i] + s_refine.v[i] + s_quant.v[i]);
      row("mod space + pose + point setup", mp, &b_peak, "peak search over the lines");
    }
    row("  mod space (fold, confidence functions, peaks)", s_mod, nullptr, "");
    row("  pose (LS refinement + alias)", s_refine, nullptr, "");
    row("  point quantization and setup", s_quant, nullptr, "");
    row("matcher as a whole (match_frame)", s_match, nullptr, "");
    row("photometric refinement (auto: " + std::to_string(photo_refined) + " of " + std::to_string(photo_frames) +
            " frames refined)",
        s_photo, nullptr, "");
    row("  the same on every frame (always), per frame", s_photo_always, nullptr, "");
    row("credibility (assess_credibility)", s_cred, nullptr, "");
    row("**whole path per frame**", s_total, &b_total, "**whole baseline per frame**");
    std::cout << "\nThe other baseline order (cv::remap of the gray image, then Sobel + magnitude + inRange on the "
                 "plan view) costs "
              << ms(b_alt.median()) << " ms (p10–p90 " << spread(b_alt)
              << ") instead of the baseline's edges-then-remap stages above; the faster order is the one counted.\n";
    std::cout << "\nEdge points per frame (ours): median " << fmt(n_points.median(), 0) << "; baseline plan-view edge cells: median "
              << fmt(n_cells.median(), 0) << ", HoughLines lines returned (threshold " << base.hough_threshold
              << " votes): median " << fmt(n_lines.median(), 0) << ".\n";
    std::cout << "\nBaseline threshold tuning on the first " << std::min<size_t>(nf, 12)
              << " frames (good = within 1/2 in and 0.5 deg of the truth; the row marked * is used, the row marked = has "
                 "tileloc's own thresholds):\n\n";
    std::cout << "| low | high | good frames | baseline ms/frame |\n|---:|---:|---:|---:|\n";
    for (const auto& t : tuning) {
      const bool used = t.low == base.low && t.high == base.high;
      const bool own = t.low == same.low && t.high == same.high;
      std::cout << "| " << fmt(t.low, 0) << (used ? " *" : "") << (own ? " =" : "") << " | "
                << (t.high >= 1e8 ? std::string("inf") : fmt(t.high, 0)) << " | " << t.good << " | " << ms(t.ms) << " |\n";
    }
    std::cout << "\nWith tileloc's own thresholds the baseline would cost " << ms(same_ms) << " ms per frame and find the grid in "
              << e_same.good << " of " << e_same.n << " tuning frames.\n";
    auto acc = [](const char* name, const ErrStats& e) {
      std::cout << "| " << name << " | " << e.n << " | " << e.ok << " | " << e.good << " | " << fmt(e.pos.median() * 1000, 1)
                << " | " << fmt(e.head.median(), 3) << " |\n";
    };
    std::cout << "\nSanity check of the answers (all frames, no credibility gate; good = within 1/2 in and 0.5 deg):\n\n";
    std::cout << "| path | frames | results | good | median position error (mm) | median heading error (deg) |\n";
    std::cout << "|---|---:|---:|---:|---:|---:|\n";
    acc("tileloc", e_ours);
    acc("OpenCV baseline", e_base);

    // ---------------------------------------------------------------- throughput
    std::cout << "\n### Throughput (whole path, frames/s, wall clock)\n\n";
    std::cout << "| threads | tileloc frames/s | CPU cores used | tileloc frames/s per core used | baseline frames/s | ratio |\n"
                 "|---:|---:|---:|---:|---:|---:|\n";
    std::vector<int> tcounts = {1};
    if (nthreads > 1) tcounts.push_back(nthreads);
    // The host's load drifts (a shared machine), and one 1-thread run followed by one n-thread
    // run puts the drift into their ratio: the thread counts take turns, kRounds times, and the
    // medians are reported, the scaling being the median of the rounds' own ratios.
    constexpr int kRounds = 5;
    std::map<int, double> fps_ours, fps_base, cores_used;
    std::map<int, Stats> fo_rounds, cores_rounds;
    std::map<int, std::vector<OurWorkspace>> wss;
    std::map<int, std::vector<cv::Mat>> grays;
    for (int n : tcounts) wss[n].resize(static_cast<size_t>(n)), grays[n].resize(static_cast<size_t>(n));
    Stats ratios;
    for (int round = 0; round < kRounds; ++round) {
      for (int n : tcounts) {
        double cores = 0;
        fo_rounds[n].add(throughput(
            nf, a.passes, n,
            [&](int t, size_t i) {
              our_frame(d.frames[i], table, cfg, grays[n][static_cast<size_t>(t)], wss[n][static_cast<size_t>(t)]);
            },
            &cores));
        cores_rounds[n].add(cores);
      }
      if (tcounts.size() > 1) ratios.add(fo_rounds[tcounts.back()].v.back() / fo_rounds[1].v.back());
    }
    for (int n : tcounts) {
      std::vector<BaselineWork> bws(static_cast<size_t>(n));
      const double fb = throughput(nf, 1, n, [&](int t, size_t i) {
        baseline_frame(d.frames[i], base, cfg.match, bws[static_cast<size_t>(t)], false);
      });
      const double fo = fo_rounds[n].median(), cores = cores_rounds[n].median();
      fps_ours[n] = fo;
      fps_base[n] = fb;
      cores_used[n] = cores;
      std::cout << "| " << n << " | " << fmt(fo, 1) << " | " << fmt(cores, 2) << " | " << fmt(fo / cores, 1) << " | "
                << fmt(fb, 1) << " | " << fmt(fo / fb, 1) << "x |\n";
    }
    if (tcounts.size() > 1) {
      std::cout << "\ntileloc's frames/s and cores are medians over " << kRounds << " rounds in which 1 and "
                << tcounts.back() << " threads take turns (" << nf * static_cast<size_t>(a.passes)
                << " frames each); the " << tcounts.back() << "-thread/1-thread ratio of each round:";
      for (double r : ratios.v) std::cout << " " << fmt(r, 2);
      std::cout << " (median " << fmt(ratios.median(), 2) << "x). The baseline runs once per thread count.\n";
    }
    if (tcounts.size() > 1 && cores_used[tcounts.back()] < 0.9 * tcounts.back())
      std::cout << "\nThe " << tcounts.back() << "-thread run got only " << fmt(cores_used[tcounts.back()], 2)
                << " cores of CPU time (other processes were running): its frames/s do not show the scaling; "
                   "frames/s per core used does.\n";
    std::cout << "\nThesis reference: 36 ms/frame (2.33 GHz Xeon), 218 ms/frame (laptop). This run: "
              << ms(s_total.median()) << " ms/frame median on one core, " << fmt(36.0 / s_total.median(), 0)
              << "x faster than the thesis's Xeon figure.\n";

    // ---------------------------------------------------------------- scaling
    Json scaling = Json::object();
    if (a.scaling) {
      const size_t ns = std::min<size_t>(nf, 20);
      auto time_ours = [&](const CalibTable& cal, const OurConfig& c, Stats& pts) {
        Stats st;
        const PlanTable t2(cal);
        OurWorkspace w2;
        cv::Mat g2;
        for (size_t i = 0; i < ns; ++i) {
          const double t0 = thread_cpu_ms();
          const OurResult r = our_frame(d.frames[i], t2, c, g2, w2);
          st.add(thread_cpu_ms() - t0);
          pts.add(static_cast<double>(r.points));
        }
        return st.median();
      };
      auto time_base = [&](const Baseline& b, const MatchOptions& mo) {
        Stats st;
        BaselineWork w2;
        for (size_t i = 0; i < ns; ++i) {
          const double t0 = thread_cpu_ms();
          baseline_frame(d.frames[i], b, mo, w2, false);
          st.add(thread_cpu_ms() - t0);
        }
        return st.median();
      };
      std::cout << "\n### Scaling (medians over " << ns << " frames, ms per frame, whole path)\n\n";
      // plan cell size
      if (d.has_camera) {
        std::cout << "Plan-view cell size (same 10 ft x 9 ft area; rho bin = cell):\n\n";
        std::cout << "| cell | plan cells | tileloc ms | baseline ms | speedup |\n|---:|---:|---:|---:|---:|\n";
        for (double cell_ft : {0.04, 0.02, 0.01, 0.005}) {
          PlanGeometry pg;
          pg.cell = cell_ft * kFoot;
          const CalibTable cal = CalibTable::from_camera(d.camera, pg);
          Baseline b = make_baseline(cal, thr);
          b.hough_threshold = std::max(5, static_cast<int>(std::lround(base.hough_threshold * 0.01 / cell_ft)));
          Stats pts;
          const double to = time_ours(cal, cfg, pts), tb = time_base(b, cfg.match);
          std::cout << "| " << fmt(pg.cell * 1000, 2) << " mm (" << cell_ft << " ft) | " << pg.cols() * pg.rows() << " | "
                    << ms(to) << " | " << ms(tb) << " | " << fmt(tb / to, 1) << "x |\n";
          scaling["cell"].push_back({{"cell_m", pg.cell}, {"ours_ms", to}, {"baseline_ms", tb}});
        }
      }
      std::cout << "\nHough angular resolution (window +-" << fmt(rad2deg(cfg.match.window), 1) << " deg):\n\n";
      std::cout << "| step | angle bins per family | tileloc ms | baseline ms | speedup |\n|---:|---:|---:|---:|---:|\n";
      for (double st_deg : {0.5, 0.2, 0.1, 0.05, 0.02}) {
        OurConfig c = cfg;
        c.match.theta_step = deg2rad(st_deg);
        Stats pts;
        const double to = time_ours(d.calib, c, pts), tb = time_base(base, c.match);
        const int nk = 2 * std::max(1, static_cast<int>(std::lround(c.match.window / c.match.theta_step))) + 1;
        std::cout << "| " << st_deg << " deg | " << nk << " | " << ms(to) << " | " << ms(tb) << " | " << fmt(tb / to, 1) << "x |\n";
        scaling["theta_step"].push_back({{"step_deg", st_deg}, {"ours_ms", to}, {"baseline_ms", tb}});
      }
      std::cout << "\nHeading window half-width (step " << fmt(rad2deg(cfg.match.theta_step), 2) << " deg):\n\n";
      std::cout << "| window | tileloc ms | baseline ms | speedup |\n|---:|---:|---:|---:|\n";
      for (double w_deg : {1.0, 2.0, 5.0, 10.0, 20.0, 44.9}) {
        OurConfig c = cfg;
        c.match.window = deg2rad(w_deg);
        Stats pts;
        const double to = time_ours(d.calib, c, pts), tb = time_base(base, c.match);
        std::cout << "| +-" << w_deg << " deg | " << ms(to) << " | " << ms(tb) << " | " << fmt(tb / to, 1) << "x |\n";
        scaling["window"].push_back({{"window_deg", w_deg}, {"ours_ms", to}, {"baseline_ms", tb}});
      }
      std::cout << "\nEdge count (the lower Sobel threshold varied around the default " << fmt(thr.low, 0) << "; upper "
                << fmt(thr.high, 0) << "):\n\n";
      std::cout << "(the baseline's lower threshold scaled by the same factor from its own " << fmt(base.low, 0) << ")\n\n";
      std::cout << "| low threshold | tileloc edge points | tileloc ms | baseline ms | speedup |\n|---:|---:|---:|---:|---:|\n";
      for (double f : {2.0, 1.5, 1.25, 1.0, 0.8, 0.6}) {
        const double lo = std::min(thr.low * f, 0.9 * thr.high);
        OurConfig c = cfg;
        c.plan.edges.low = lo;
        Baseline b = base;
        b.low = std::min(base.low * f, 0.9 * std::min(base.high, 1e6));
        Stats pts;
        const double to = time_ours(d.calib, c, pts), tb = time_base(b, c.match);
        std::cout << "| " << fmt(lo, 1) << " | " << fmt(pts.median(), 0) << " | " << ms(to) << " | " << ms(tb) << " | "
                  << fmt(tb / to, 1) << "x |\n";
        scaling["edges"].push_back({{"low", lo}, {"points", pts.median()}, {"ours_ms", to}, {"baseline_ms", tb}});
      }
    }
    std::cout << "\n";

    if (a.scaling && !a.plot_dir.empty()) {
      fs::create_directories(a.plot_dir);
      struct Panel {
        const char* key;
        const char* xkey;
        const char* title;
        const char* xlabel;
        double xscale;
      };
      const Panel panels[] = {{"cell", "cell_m", "Plan-view cell size", "cell (mm)", 1000.0},
                              {"theta_step", "step_deg", "Hough angular resolution", "heading step (deg)", 1.0},
                              {"window", "window_deg", "Heading window", "window half-width (deg)", 1.0},
                              {"edges", "points", "Edge count", "edge points per frame", 1.0}};
      std::vector<SvgChart> charts;
      for (const Panel& pn : panels) {
        if (!scaling.contains(pn.key)) continue;
        std::vector<double> x, yo, yb;
        for (const Json& e : scaling[pn.key]) {
          x.push_back(e[pn.xkey].get<double>() * pn.xscale);
          yo.push_back(e["ours_ms"].get<double>());
          yb.push_back(e["baseline_ms"].get<double>());
        }
        SvgChart c(480, 340);
        c.title(pn.title).x_label(pn.xlabel).y_label("ms per frame (one core)").log_y(true);
        c.polyline(x, yo, line_style(kPlotColors[0], 2.0), "tileloc");
        c.scatter(x, yo, point_style(kPlotColors[0], 3.0));
        c.polyline(x, yb, line_style(kPlotColors[1], 2.0, "5 3"), "OpenCV baseline");
        c.scatter(x, yb, point_style(kPlotColors[1], 3.0, "square"));
        c.hline(2.0, line_style(kPlotColors[7], 1.0, "2 2"), "2 ms target");
        charts.push_back(std::move(c));
      }
      if (!charts.empty()) save_svg_grid(fs::path(a.plot_dir) / "scaling.svg", charts, 2);
      std::cout << "![time per frame versus the settings](scaling.svg)\n\n";
    }

    if (!a.summary.empty()) {
      Json s = {{"version", 1},
                {"cpu", cpu_model()},
                {"cpus", hc},
                {"build", kBuild},
                {"opencv", CV_VERSION},
                {"frames", nf},
                {"passes", a.passes},
                {"loadavg", loadavg()},
                {"ours_ms_median", s_total.median()},
                {"ours_ms_p10", s_total.q(0.1)},
                {"ours_ms_p90", s_total.q(0.9)},
                {"baseline_ms_median", b_total.median()},
                {"speedup", b_total.median() / s_total.median()},
                {"fps_1", fps_ours[1]},
                {"fps_n", fps_ours[tcounts.back()]},
                {"scaling_ratio", tcounts.size() > 1 ? Json(ratios.median()) : Json(nullptr)},
                {"scaling_rounds", kRounds},
                {"threads_n", tcounts.back()},
                {"baseline_fps_1", fps_base[1]},
                {"baseline_low", base.low},
                {"baseline_high", base.high},
                {"baseline_same_thresholds_ms", same_ms},
                {"baseline_same_thresholds_good", e_same.good},
                {"cores_1", cores_used[1]},
                {"cores_n", cores_used[tcounts.back()]},
                {"edge_points_median", n_points.median()},
                {"scaling", scaling}};
      write_json_file(a.summary, s);
    }
    if (a.run.empty()) fs::remove_all(run);
  } catch (const std::exception& e) {
    std::cerr << "bench_speed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
