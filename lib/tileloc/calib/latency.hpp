#pragma once
// Camera latency from an LED millisecond counter in the camera's view (tilecalib latency; the
// thesis's section 3.4): each LED shows one bit of a counter of the true time; decoding the
// counter in a frame and comparing it with the frame record's "t" gives the latency of that frame.
//
// Decoding models the exposure: an LED whose bit toggles during the exposure is lit for a
// fraction of it, so the low bits of a millisecond counter seen with an 8 ms exposure read as
// grey. The decoder normalizes each LED's brightness into [0, 1] (off/on levels automatic, or
// from a threshold), and finds the counter time tc whose predicted on-fractions min(1, g * F_i(tc))
// best fit all LEDs (g >= 1 models LEDs brighter than the sensor's saturation), searching tc near
// the frame's "t" (within max_latency). A frame is ambiguous when a second, distinct tc fits
// nearly as well, and bad when the best fit is poor; both are reported and excluded.
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/io/records.hpp"

namespace tileloc {

struct LedBoard {
  std::vector<cv::Point2d> uv;      // pixel of the LED of bit i (LSB first); NaN = not visible
  double period = 1e-3;             // s per counter step
  double exposure = 0.0;            // s (0 = instantaneous)
};
// Reads leds.json (tilesim: {"count","order","period","exposure_time","leds":[{"bit","u","v","visible"}]}).
LedBoard load_led_board(const std::string& path);

struct LatencyOptions {
  LedBoard board;
  double radius_px = 1.5;            // LED sampling disc radius
  std::optional<double> threshold;   // DN midpoint between off and on; empty = automatic
  std::optional<double> gain;        // saturation gain g; empty = automatic (fitted over all frames)
  double max_latency = 0.5;          // s: search |t - tc| up to this
  double max_rms = 0.2;              // fit residual (normalized levels) above which a frame is bad
  double ambiguity = 2.0;            // second-best cost must exceed best * this (+ a floor)
  bool skip_invalid = false;
  std::string root;
};

struct FrameLatency {
  long long frame = -1;
  double t = 0;
  bool ok = false;
  std::string reason;                // why excluded
  double t_counter = NAN;            // decoded counter time (centre of exposure), s, unwrapped near t
  double latency = NAN;              // t - t_counter
  long long counter = -1;            // counter value at t_counter (mod 2^bits)
  long long raw = -1;                // plain thresholded bits (level > 0.5), for reference
  double rms = NAN;                  // fit residual
  std::vector<double> levels;        // normalized LED levels
  Json record;                       // the input frame record
};

struct LatencyResult {
  std::vector<FrameLatency> frames;
  int used = 0, excluded = 0;
  double mean = NAN, sd = NAN, median = NAN, min = NAN, max = NAN;
  double off_level = 0, on_level = 0, gain = 1;
  Json to_json() const;
};

// Sample the LEDs of one image (mean DN in a disc per LED; NaN for invisible LEDs).
std::vector<double> sample_leds(const cv::Mat& img, const LedBoard& b, double radius_px);

// Decodes one frame's normalized levels near time t. Fills ok/reason/t_counter/latency/counter/rms.
void decode_counter(const std::vector<double>& levels, double t, const LedBoard& b, double gain,
                    const LatencyOptions& opt, FrameLatency& out);

// The whole analysis over a frames file. Records are read with their images.
LatencyResult measure_latency(const std::string& frames_path, const LatencyOptions& opt);

// The plot like the thesis's figure 9: latency per frame, mean and +-1 s.d. lines, histogram.
void save_latency_plot(const LatencyResult& r, const std::string& path);

}  // namespace tileloc
