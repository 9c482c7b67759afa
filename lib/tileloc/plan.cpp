#include "tileloc/plan.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "tileloc/errors.hpp"
#include "tileloc/frame_image.hpp"
#include "tileloc/image_io.hpp"

namespace tileloc {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Maps accepted edge pixels to floor points: the part shared by the fused and the generic path.
class PointSink {
 public:
  PointSink(const CalibTable& calib, const PlanOptions& opt, EdgeThresholds thr, PlanEdges& out, PlanStats& st)
      : F_(calib.image_to_floor), opt_(opt), out_(out), st_(st),
        filter_(opt.edges.direction_tolerance > 0 && opt.edges.heading
                    ? DirectionFilter(*opt.edges.heading, opt.edges.direction_tolerance)
                    : DirectionFilter()),
        need_jacobian_(filter_.enabled() || opt.weight_area),
        inv_cell2_(1.0 / (calib.plan.cell * calib.plan.cell)),
        inv_high_(thr.high > 0 ? 1.0 / thr.high : 0.0) {}

  // (u, v): pixel; gu, gv: image gradient; strength: detector strength.
  void add(int u, int v, int gu, int gv, double strength) { add(u, v, F_.ptr<cv::Vec2f>(v)[u], gu, gv, strength); }
  // f: image_to_floor at (u, v).
  void add(int u, int v, const cv::Vec2f f, int gu, int gv, double strength) {
    ++st_.image_edges;
    if (std::isnan(f[0])) {
      ++st_.off_floor;
      return;
    }
    double w = 1.0;
    if (need_jacobian_) {
      double xu, yu, xv, yv;
      if (!diff(u, v, 1, 0, f, xu, yu) || !diff(u, v, 0, 1, f, xv, yv)) {
        ++st_.off_floor;  // an isolated floor pixel: no local geometry
        return;
      }
      if (!filter_.keep_image_gradient(gu, gv, xu, xv, yu, yv)) {
        ++st_.direction_rejected;
        return;
      }
      if (opt_.weight_area) w *= std::abs(xu * yv - xv * yu) * inv_cell2_;
    }
    if (opt_.weight_strength) w *= std::min(1.0, strength * inv_high_);
    out_.points.push_back({f[0], f[1], static_cast<float>(w)});
  }

 private:
  // Central (or one-sided at a gap) difference of image_to_floor along (du, dv).
  bool diff(int u, int v, int du, int dv, cv::Vec2f f, double& dx, double& dy) const {
    const int u1 = u + du, v1 = v + dv, u0 = u - du, v0 = v - dv;
    const bool has1 = u1 < F_.cols && v1 < F_.rows && !std::isnan(F_.at<cv::Vec2f>(v1, u1)[0]);
    const bool has0 = u0 >= 0 && v0 >= 0 && !std::isnan(F_.at<cv::Vec2f>(v0, u0)[0]);
    if (has1 && has0) {
      const cv::Vec2f a = F_.at<cv::Vec2f>(v1, u1), b = F_.at<cv::Vec2f>(v0, u0);
      dx = 0.5 * (double(a[0]) - b[0]);
      dy = 0.5 * (double(a[1]) - b[1]);
    } else if (has1) {
      const cv::Vec2f a = F_.at<cv::Vec2f>(v1, u1);
      dx = double(a[0]) - f[0];
      dy = double(a[1]) - f[1];
    } else if (has0) {
      const cv::Vec2f b = F_.at<cv::Vec2f>(v0, u0);
      dx = double(f[0]) - b[0];
      dy = double(f[1]) - b[1];
    } else {
      return false;
    }
    return true;
  }

  const cv::Mat& F_;
  const PlanOptions& opt_;
  PlanEdges& out_;
  PlanStats& st_;
  DirectionFilter filter_;
  bool need_jacobian_;
  double inv_cell2_, inv_high_;
};

// GCC's -O2 does not vectorize this loop; -O3 does (about 3x faster).
#if defined(__GNUC__) && !defined(__clang__)
#define TILELOC_VECTORIZE __attribute__((optimize("O3")))
#else
#define TILELOC_VECTORIZE
#endif

// One row of the fused pass: flags[u] = 1 when lo2 <= gx^2 + gy^2 <= hi2 and the mask is clear.
// flags[0] and flags[w-1] stay 0 (image border).
TILELOC_VECTORIZE void sobel_flags_row(const uchar* __restrict r0, const uchar* __restrict r1,
                                       const uchar* __restrict r2, const uchar* __restrict mk,
                                       uint8_t* __restrict flags, int w, int32_t lo2, int32_t hi2) {
  for (int u = 1; u < w - 1; ++u) {
    const int16_t gx = static_cast<int16_t>((r0[u + 1] - r0[u - 1]) + 2 * (r1[u + 1] - r1[u - 1]) + (r2[u + 1] - r2[u - 1]));
    const int16_t gy = static_cast<int16_t>((r2[u - 1] + 2 * r2[u] + r2[u + 1]) - (r0[u - 1] + 2 * r0[u] + r0[u + 1]));
    const int32_t q = int32_t(gx) * gx + int32_t(gy) * gy;
    flags[u] = static_cast<uint8_t>((q >= lo2) & (q <= hi2) & (q > 0));
  }
  if (mk)
    for (int u = 1; u < w - 1; ++u) flags[u] = static_cast<uint8_t>(flags[u] & (mk[u] == 0));
}

void check_sizes(const cv::Mat& gray, const CalibTable& calib, const PlanOptions& opt) {
  if (gray.empty() || gray.type() != CV_8UC1) throw InputError("image: expected an 8-bit single-channel image");
  if (calib.image_to_floor.type() != CV_32FC2 || calib.image_to_floor.rows != calib.image_height ||
      calib.image_to_floor.cols != calib.image_width)
    throw InputError("calibration: image_to_floor table missing or of the wrong size");
  calib.check_image_size(gray.cols, gray.rows, "image");
  const cv::Mat& m = opt.edges.mask;
  if (!m.empty() && (m.type() != CV_8UC1 || m.size() != gray.size()))
    throw InputError("mask: expected an 8-bit single-channel image of " + std::to_string(gray.cols) + "x" +
                     std::to_string(gray.rows) + " pixels, got " + std::to_string(m.cols) + "x" +
                     std::to_string(m.rows));
}

}  // namespace

PlanEdges plan_edges_from_map(const EdgeMap& e, const CalibTable& calib, const PlanOptions& opt, PlanStats* stats) {
  PlanStats local;
  PlanStats& st = stats ? *stats : local;
  const auto t0 = std::chrono::steady_clock::now();
  st = PlanStats{};
  st.thresholds = e.thresholds;
  PlanEdges out;
  out.plan = calib.plan;
  if (e.strength.size() != cv::Size(calib.image_width, calib.image_height))
    calib.check_image_size(e.strength.cols, e.strength.rows, "image");
  out.points.reserve(static_cast<size_t>(e.count));
  PointSink sink(calib, opt, e.thresholds, out, st);
  for (int v = 0; v < e.strength.rows; ++v) {
    const float* s = e.strength.ptr<float>(v);
    const short* a = e.gx.ptr<short>(v);
    const short* b = e.gy.ptr<short>(v);
    for (int u = 0; u < e.strength.cols; ++u)
      if (s[u] > 0) sink.add(u, v, a[u], b[u], s[u]);
  }
  st.plan_edges = static_cast<long>(out.points.size());
  st.plan_ms = ms_since(t0);
  return out;
}

PlanEdges plan_edges(const cv::Mat& gray, const CalibTable& calib, const PlanOptions& opt, PlanStats* stats) {
  check_sizes(gray, calib, opt);
  PlanStats local;
  PlanStats& st = stats ? *stats : local;
  if (opt.edges.detector != EdgeDetector::sobel) {
    const auto t0 = std::chrono::steady_clock::now();
    const EdgeMap e = detect_edges(gray, opt.edges);
    const double edges_ms = ms_since(t0);
    PlanEdges out = plan_edges_from_map(e, calib, opt, &st);
    st.edges_ms = edges_ms;
    return out;
  }
  const auto t0 = std::chrono::steady_clock::now();
  st = PlanStats{};
  const cv::Mat g = smooth_for_edges(gray, opt.edges);
  const EdgeThresholds thr = resolve_thresholds_smoothed(g, opt.edges);
  st.thresholds = thr;
  // Integer bounds equivalent to low^2 <= m2 <= high^2 for integer m2.
  const double lo2d = std::max(0.0, thr.low) * std::max(0.0, thr.low);
  const double hi2d = thr.high < 0 ? -1.0 : thr.high * thr.high;
  const int32_t lo2 = static_cast<int32_t>(std::min(std::ceil(lo2d), 4.0e6));
  const int32_t hi2 = static_cast<int32_t>(std::min(std::floor(hi2d), 4.0e6));
  PlanEdges out;
  out.plan = calib.plan;
  out.points.reserve(32768);
  PointSink sink(calib, opt, thr, out, st);
  const int w = g.cols, h = g.rows;
  std::vector<uint8_t> flagbuf(static_cast<size_t>(w) + 8, 0);
  uint8_t* flags = flagbuf.data();
  const bool masked = !opt.edges.mask.empty();
  for (int v = 1; v < h - 1; ++v) {
    const uchar* r0 = g.ptr<uchar>(v - 1);
    const uchar* r1 = g.ptr<uchar>(v);
    const uchar* r2 = g.ptr<uchar>(v + 1);
    sobel_flags_row(r0, r1, r2, masked ? opt.edges.mask.ptr<uchar>(v) : nullptr, flags, w, lo2, hi2);
    // The (few) accepted pixels: skip empty runs 8 flags at a time.
    for (int u = 1; u < w - 1;) {
      uint64_t word;
      std::memcpy(&word, flags + u, sizeof word);  // flags has 8 bytes of zero padding
      if (word == 0) {
        u += 8;
        continue;
      }
      const int end = std::min(u + 8, w - 1);
      const cv::Vec2f* frow = calib.image_to_floor.ptr<cv::Vec2f>(v);
      for (; u < end; ++u) {
        if (!flags[u]) continue;
        const int gx = (r0[u + 1] - r0[u - 1]) + 2 * (r1[u + 1] - r1[u - 1]) + (r2[u + 1] - r2[u - 1]);
        const int gy = (r2[u - 1] + 2 * r2[u] + r2[u + 1]) - (r0[u - 1] + 2 * r0[u] + r0[u + 1]);
        sink.add(u, v, frow[u], gx, gy, std::sqrt(static_cast<double>(gx * gx + gy * gy)));
      }
    }
  }
  st.plan_edges = static_cast<long>(out.points.size());
  st.edges_ms = ms_since(t0);
  st.plan_ms = 0;
  return out;
}

cv::Mat plan_view_gray(const cv::Mat& gray, const CalibTable& calib) {
  if (gray.empty() || gray.type() != CV_8UC1) throw InputError("image: expected an 8-bit single-channel image");
  calib.check_image_size(gray.cols, gray.rows, "image");
  cv::Mat map = calib.plan_to_image.clone();
  for (int r = 0; r < map.rows; ++r) {
    cv::Vec2f* p = map.ptr<cv::Vec2f>(r);
    for (int c = 0; c < map.cols; ++c)
      if (std::isnan(p[c][0]) || std::isnan(p[c][1])) p[c] = cv::Vec2f(-10.f, -10.f);
  }
  cv::Mat out;
  cv::remap(gray, out, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

}  // namespace tileloc

// ---- the record stage ------------------------------------------------------------------------
namespace tileloc {
namespace fs = std::filesystem;

std::string weight_name(const PlanOptions& o) {
  if (o.weight_strength && o.weight_area) return "strength+area";
  if (o.weight_strength) return "strength";
  if (o.weight_area) return "area";
  return "none";
}

std::string path_relative_to(const fs::path& p, const fs::path& base) {
  const fs::path ap = fs::absolute(p).lexically_normal();
  const fs::path ab = fs::absolute(base).lexically_normal();
  const fs::path rel = ap.lexically_relative(ab);
  return (rel.empty() ? ap : rel).generic_string();
}

PlanRunner::PlanRunner(const CalibTable& calib, PlanRunOptions opt) : calib_(calib), opt_(std::move(opt)) {
  for (const fs::path& d : {opt_.save_plan_dir, opt_.preview_dir}) {
    if (d.empty()) continue;
    std::error_code ec;
    fs::create_directories(d, ec);
    if (ec || !fs::is_directory(d)) throw IoError(d.string() + ": cannot create directory: " + ec.message());
  }
  if (!opt_.plan.edges.mask.empty())
    calib_.check_image_size(opt_.plan.edges.mask.cols, opt_.plan.edges.mask.rows, "mask");
}

PlanEdges PlanRunner::process(Json& rec, const Where& w, const fs::path& base_dir, long index) {
  const auto t0 = std::chrono::steady_clock::now();
  PlanOptions po = opt_.plan;
  if (po.edges.direction_tolerance > 0) po.edges.heading = require_number(rec, "prior.theta", w);
  long long frame = index;
  if (rec.contains("frame")) frame = require_int(rec, "frame", w);
  const FrameImage fi = load_frame_gray(rec, w, base_dir, opt_.bayer);
  if (fi.gray.cols != calib_.image_width || fi.gray.rows != calib_.image_height)
    throw InputError(w.file, w.line, "image",
                     fi.path.string() + " is " + std::to_string(fi.gray.cols) + "x" + std::to_string(fi.gray.rows) +
                         " but " + opt_.calib_name + " is for " + std::to_string(calib_.image_width) + "x" +
                         std::to_string(calib_.image_height) + " images");
  const double load_ms = ms_since(t0);

  PlanStats st;
  PlanEdges edges = plan_edges(fi.gray, calib_, po, &st);

  const auto t1 = std::chrono::steady_clock::now();
  char name[64];
  std::string image_rel, preview_rel;
  if (!opt_.save_plan_dir.empty()) {
    std::snprintf(name, sizeof name, "plan-%06lld.pgm", frame);
    const fs::path p = opt_.save_plan_dir / name;
    write_image(p, plan_edges_to_image(edges));
    image_rel = path_relative_to(p, base_dir);
  }
  if (!opt_.preview_dir.empty()) {
    std::snprintf(name, sizeof name, "preview-%06lld.png", frame);
    const fs::path p = opt_.preview_dir / name;
    write_image(p, plan_view_gray(fi.gray, calib_));
    preview_rel = path_relative_to(p, base_dir);
  }
  const double save_ms = ms_since(t1);

  const PlanGeometry& g = calib_.plan;
  Json plan = Json::object();
  plan["edges"] = st.plan_edges;
  plan["detector"] = to_string(po.edges.detector);
  plan["low"] = st.thresholds.low;
  plan["high"] = st.thresholds.high;
  const bool autothr = po.edges.auto_threshold &&
                       (po.edges.detector == EdgeDetector::sobel || po.edges.detector == EdgeDetector::canny) &&
                       (std::isnan(po.edges.low) || std::isnan(po.edges.high));
  plan["threshold"] = autothr ? "auto" : "fixed";
  plan["smooth"] = po.edges.smooth > 0 ? po.edges.smooth : 0.0;
  plan["image_edges"] = st.image_edges;
  plan["off_floor"] = st.off_floor;
  if (po.edges.direction_tolerance > 0)
    plan["direction_filter"] = Json{{"tolerance", po.edges.direction_tolerance},
                                    {"heading", *po.edges.heading},
                                    {"rejected", st.direction_rejected}};
  plan["masked"] = !po.edges.mask.empty();
  plan["weight"] = weight_name(po);
  plan["pixel"] = to_string(fi.pixel);
  if (fi.pixel == PixelFormat::bayer_rggb8) plan["bayer"] = to_string(opt_.bayer);
  plan["geometry"] = Json{{"x_min", g.x_min}, {"x_max", g.x_max}, {"y_min", g.y_min}, {"y_max", g.y_max}, {"cell", g.cell}};
  if (!image_rel.empty()) plan["image"] = image_rel;
  if (!preview_rel.empty()) plan["preview"] = preview_rel;
  if (opt_.timing)
    plan["time_ms"] = Json{{"load", load_ms}, {"edges", st.edges_ms + st.plan_ms}, {"save", save_ms},
                           {"total", ms_since(t0)}};
  rec["plan"] = std::move(plan);
  return edges;
}

}  // namespace tileloc
