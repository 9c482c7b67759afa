#pragma once
// The edge-detection options shared by tileplan and tilematch --calib (one definition, so the two
// tools take the same flags with the same defaults and the same meaning).
#include <limits>
#include <string>

#include <CLI/CLI.hpp>

#include "tileloc/plan.hpp"

namespace tileloc {

struct EdgeCliOptions {
  std::string detector = "sobel";
  double low = std::numeric_limits<double>::quiet_NaN();
  double high = std::numeric_limits<double>::quiet_NaN();
  bool fixed_threshold = false;  // default: thresholds from each frame's gradient histogram
  double guard = EdgeGuardOptions{}.factor;
  int guard_radius = EdgeGuardOptions{}.radius;
  std::string bayer = "direct";
  std::string mask;  // path of the static mask image, empty = none
};

// Adds --detector, --low, --high, --fixed-threshold, --guard, --guard-radius, --bayer and --mask.
// `prefix` starts every description (e.g. "With --calib: ").
void add_edge_cli_options(CLI::App& app, EdgeCliOptions& o, const std::string& prefix = "");

// Fills the edge part of `ro` (detector, thresholds, guard, Bayer method, mask). Throws
// UsageError / InputError for a bad detector name or an unreadable mask.
void apply_edge_cli_options(const EdgeCliOptions& o, PlanRunOptions& ro);

// Whether any of these options differs from its default (for "needs --calib" checks).
bool edge_cli_options_given(const EdgeCliOptions& o);

}  // namespace tileloc
