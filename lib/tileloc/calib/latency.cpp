#include "tileloc/calib/latency.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/frame_image.hpp"
#include "tileloc/core/geometry.hpp"
#include "tileloc/plot/svg_plot.hpp"

namespace tileloc {
namespace {
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::floor(q * (v.size() - 1) + 0.5)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// Total on-time of bit i in [0, T] (T >= 0) for a counter floor(T / P).
double on_time(double T, int bit, double P) {
  const double C = P * std::ldexp(1.0, bit + 1), half = 0.5 * C;
  const double cycles = std::floor(T / C);
  const double rem = T - cycles * C;
  return cycles * half + std::max(0.0, rem - half);
}

// Fraction of the exposure [tc - E/2, tc + E/2] during which bit i is on.
double on_fraction(double tc, int bit, double P, double E) {
  if (E <= 0) {
    const double C = P * std::ldexp(1.0, bit + 1);
    return pos_mod(tc, C) >= 0.5 * C ? 1.0 : 0.0;
  }
  return (on_time(tc + 0.5 * E, bit, P) - on_time(tc - 0.5 * E, bit, P)) / E;
}

double cost_at(const std::vector<double>& lv, double tc, const LedBoard& b, double gain) {
  double c = 0;
  for (size_t i = 0; i < lv.size(); ++i) {
    if (!std::isfinite(lv[i])) continue;
    const double pred = std::min(1.0, gain * on_fraction(tc, static_cast<int>(i), b.period, b.exposure));
    c += (lv[i] - pred) * (lv[i] - pred);
  }
  return c;
}

std::string f3(double v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}
}  // namespace

LedBoard load_led_board(const std::string& path) {
  const Json j = read_json_file(path);
  const Where w{path, 0};
  LedBoard b;
  if (auto p = optional_number(j, "period", w)) b.period = *p;
  if (auto e = optional_number(j, "exposure_time", w)) b.exposure = *e;
  const Json* leds = find_field(j, "leds");
  if (!leds || !leds->is_array() || leds->empty()) throw InputError(path, 0, "leds", "expected a non-empty array");
  const bool msb = j.value("order", std::string("lsb_first")) == "msb_first";
  const int n = static_cast<int>(leds->size());
  b.uv.assign(n, cv::Point2d(NAN, NAN));
  for (int k = 0; k < n; ++k) {
    const Json& l = (*leds)[k];
    const int bit = l.contains("bit") ? static_cast<int>(require_int(l, "bit", w)) : (msb ? n - 1 - k : k);
    if (bit < 0 || bit >= n) throw InputError(path, 0, "leds.bit", "bit index out of range");
    const bool vis = !l.contains("visible") || require_bool(l, "visible", w);
    if (vis) b.uv[bit] = {require_number(l, "u", w), require_number(l, "v", w)};
  }
  if (!(b.period > 0)) throw InputError(path, 0, "period", "must be positive");
  if (b.exposure < 0) throw InputError(path, 0, "exposure_time", "must not be negative");
  return b;
}

std::vector<double> sample_leds(const cv::Mat& img, const LedBoard& b, double radius_px) {
  std::vector<double> out;
  const double r = std::max(0.5, radius_px);
  for (const cv::Point2d& p : b.uv) {
    if (!std::isfinite(p.x)) {
      out.push_back(NAN);
      continue;
    }
    double sum = 0;
    int n = 0;
    for (int v = static_cast<int>(std::floor(p.y - r)); v <= static_cast<int>(std::ceil(p.y + r)); ++v)
      for (int u = static_cast<int>(std::floor(p.x - r)); u <= static_cast<int>(std::ceil(p.x + r)); ++u) {
        if (u < 0 || v < 0 || u >= img.cols || v >= img.rows) continue;
        if ((u - p.x) * (u - p.x) + (v - p.y) * (v - p.y) > r * r) continue;
        sum += img.at<uchar>(v, u);
        ++n;
      }
    out.push_back(n ? sum / n : NAN);
  }
  return out;
}

void decode_counter(const std::vector<double>& lv, double t, const LedBoard& b, double gain,
                    const LatencyOptions& opt, FrameLatency& out) {
  const int nbits = static_cast<int>(lv.size());
  int visible = 0;
  out.raw = 0;
  for (int i = 0; i < nbits; ++i) {
    if (!std::isfinite(lv[i])) continue;
    ++visible;
    if (lv[i] > 0.5) out.raw |= (1LL << i);
  }
  if (visible == 0) {
    out.ok = false;
    out.reason = "no LED visible";
    return;
  }
  const double wrap = b.period * std::ldexp(1.0, nbits);
  const double W = std::min(opt.max_latency, 0.5 * wrap - b.period);
  const double step = b.period / 4;
  double best = std::numeric_limits<double>::infinity(), tbest = t;
  std::vector<std::pair<double, double>> scan;
  for (double tc = t - W; tc <= t + W; tc += step) {
    const double c = cost_at(lv, tc, b, gain);
    scan.push_back({tc, c});
    if (c < best) {
      best = c;
      tbest = tc;
    }
  }
  // Fine search around the best, over the exposure: the centre of the flat minimum (an
  // instantaneous exposure, or saturated LEDs, leave a range of equally good times).
  const double span = 0.5 * b.exposure + 2 * b.period, fstep = b.period / 100;
  const int nk = static_cast<int>(std::ceil(span / fstep));
  std::vector<std::pair<double, double>> fine;
  double fbest = std::numeric_limits<double>::infinity();
  int kbest = 0;
  for (int k = -nk; k <= nk; ++k) {
    const double tc = tbest + k * fstep;
    const double c = cost_at(lv, tc, b, gain);
    fine.push_back({tc, c});
    if (c < fbest) {
      fbest = c;
      kbest = static_cast<int>(fine.size()) - 1;
    }
  }
  const double eps = 1e-9 + 1e-6 * fbest;
  int lo = kbest, hi = kbest;
  while (lo > 0 && fine[lo - 1].second <= fbest + eps) --lo;
  while (hi + 1 < static_cast<int>(fine.size()) && fine[hi + 1].second <= fbest + eps) ++hi;
  const double tc = 0.5 * (fine[lo].first + fine[hi].first);
  // Second-best distinct solution.
  const double sep = b.exposure + 2 * b.period;
  double second = std::numeric_limits<double>::infinity();
  for (const auto& [tt, c] : scan)
    if (std::abs(tt - tc) > sep) second = std::min(second, c);
  out.rms = std::sqrt(fbest / visible);
  out.t_counter = tc;
  out.latency = t - tc;
  const double cnt_val = std::floor(tc / b.period + 1e-9);
  out.counter = static_cast<long long>(pos_mod(cnt_val, std::ldexp(1.0, nbits)));
  if (out.rms > opt.max_rms) {
    out.ok = false;
    out.reason = "poor fit (rms " + f3(out.rms) + ")";
  } else if (second < opt.ambiguity * fbest + 0.02) {
    out.ok = false;
    out.reason = "ambiguous (another counter time fits nearly as well: cost " + f3(second) + " vs " + f3(fbest) + ")";
  } else {
    out.ok = true;
  }
}

Json LatencyResult::to_json() const {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return Json{{"version", kRecordVersion}, {"frames", frames.size()}, {"used", used}, {"excluded", excluded},
              {"mean", num(mean)}, {"sd", num(sd)}, {"median", num(median)}, {"min", num(min)}, {"max", num(max)},
              {"levels", {{"off", off_level}, {"on", on_level}, {"gain", gain}}},
              {"tilefuse_latency", num(mean)}};
}

LatencyResult measure_latency(const std::string& frames_path, const LatencyOptions& opt) {
  if (opt.board.uv.empty()) throw UsageError("no LED positions (give --leds FILE or --led U,V)");
  if (opt.board.uv.size() > 48) throw UsageError("at most 48 LEDs");
  LatencyResult res;
  auto reader = RecordReader::open(frames_path, opt.root);
  std::vector<std::vector<double>> raw;
  long skipped = 0;
  for (;;) {
    Json rec;
    try {
      if (!reader->next(rec)) break;
      const Where& w = reader->where();
      FrameLatency f;
      f.t = require_number(rec, "t", w);
      if (has_field(rec, "frame")) f.frame = require_int(rec, "frame", w);
      const FrameImage img = load_frame_gray(rec, w, *reader);
      raw.push_back(sample_leds(img.gray, opt.board, opt.radius_px));
      f.record = std::move(rec);
      res.frames.push_back(std::move(f));
    } catch (const InputError& e) {
      if (!opt.skip_invalid) throw;
      log_warn(std::string("skipped: ") + e.what());
      ++skipped;
    }
  }
  if (skipped) log_warn(std::to_string(skipped) + " invalid frame record(s) skipped");
  if (res.frames.empty()) throw InputError(frames_path, 0, "", "no frames");
  // Levels.
  std::vector<double> all;
  for (const auto& r : raw)
    for (double v : r)
      if (std::isfinite(v)) all.push_back(v);
  if (all.empty()) throw InputError("no LED is visible in the frames");
  const double lo = percentile(all, 0.01), hi = percentile(all, 0.99);
  res.off_level = lo;
  res.on_level = opt.threshold ? 2 * *opt.threshold - lo : hi;
  if (!(res.on_level - res.off_level > 10))
    throw InputError(frames_path + ": LEDs show no on/off contrast (levels " + f3(res.off_level) + " .. " +
                     f3(res.on_level) + " DN); check the positions or give --threshold");
  std::vector<std::vector<double>> lv(raw.size());
  for (size_t k = 0; k < raw.size(); ++k)
    for (double v : raw[k])
      lv[k].push_back(std::isfinite(v) ? std::clamp((v - res.off_level) / (res.on_level - res.off_level), 0.0, 1.0) : NAN);
  // Saturation gain: fitted on up to 40 frames unless given.
  if (opt.gain) {
    res.gain = std::max(1.0, *opt.gain);
  } else {
    double bestc = std::numeric_limits<double>::infinity();
    const size_t stride = std::max<size_t>(1, lv.size() / 40);
    for (double g : {1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0}) {
      double c = 0;
      for (size_t k = 0; k < lv.size(); k += stride) {
        FrameLatency f;
        decode_counter(lv[k], res.frames[k].t, opt.board, g, opt, f);
        if (std::isfinite(f.rms)) c += std::min(f.rms * f.rms, 0.25);
      }
      if (c < bestc - 1e-12) {
        bestc = c;
        res.gain = g;
      }
    }
  }
  std::vector<double> lat;
  for (size_t k = 0; k < res.frames.size(); ++k) {
    FrameLatency& f = res.frames[k];
    f.levels = lv[k];
    decode_counter(lv[k], f.t, opt.board, res.gain, opt, f);
    if (f.ok) {
      lat.push_back(f.latency);
      ++res.used;
    } else {
      ++res.excluded;
      log_warn(reader->where().file + ": frame " + std::to_string(f.frame) + " (t " + f3(f.t) + "): excluded: " + f.reason);
    }
  }
  if (!lat.empty()) {
    double s = 0;
    for (double v : lat) s += v;
    res.mean = s / lat.size();
    double ss = 0;
    for (double v : lat) ss += (v - res.mean) * (v - res.mean);
    res.sd = lat.size() > 1 ? std::sqrt(ss / (lat.size() - 1)) : 0.0;
    res.median = percentile(lat, 0.5);
    res.min = *std::min_element(lat.begin(), lat.end());
    res.max = *std::max_element(lat.begin(), lat.end());
  }
  return res;
}

void save_latency_plot(const LatencyResult& r, const std::string& path) {
  std::vector<double> x, y, xb, yb;
  for (size_t k = 0; k < r.frames.size(); ++k) {
    const FrameLatency& f = r.frames[k];
    const double idx = f.frame >= 0 ? static_cast<double>(f.frame) : static_cast<double>(k);
    if (f.ok) {
      x.push_back(idx);
      y.push_back(1e3 * f.latency);
    } else if (std::isfinite(f.latency)) {
      xb.push_back(idx);
      yb.push_back(1e3 * f.latency);
    }
  }
  SvgChart c(720, 420);
  char sub[160];
  std::snprintf(sub, sizeof sub, "mean %.2f ms, s.d. %.2f ms, %d frames used, %d excluded", 1e3 * r.mean, 1e3 * r.sd,
                r.used, r.excluded);
  c.title("Camera latency: frame t minus LED counter time").subtitle(sub).x_label("frame").y_label("latency (ms)");
  c.scatter(x, y, point_style(kPlotColors[0], 2.5), "decoded");
  if (!xb.empty()) c.scatter(xb, yb, point_style(kPlotColors[3], 3, "cross"), "excluded");
  if (std::isfinite(r.mean)) {
    c.hline(1e3 * r.mean, line_style(kPlotColors[1], 1.5), "mean");
    c.hline(1e3 * (r.mean + r.sd), line_style(kPlotColors[2], 1.0, "4 3"), "mean +- s.d.");
    c.hline(1e3 * (r.mean - r.sd), line_style(kPlotColors[2], 1.0, "4 3"));
  }
  c.save(path);
}

}  // namespace tileloc
