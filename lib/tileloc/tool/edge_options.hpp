#pragma once
// The edge-detection options shared by tileplan and tilematch --calib (one definition, so the two
// tools take the same flags with the same defaults and the same meaning).
#include <limits>
#include <string>

#include <CLI/CLI.hpp>

#include "tileloc/plan/plan.hpp"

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
  double smooth = EdgeOptions{}.smooth;  // Gaussian pre-smoothing sigma, pixels
  std::string weight = "none";           // none, strength, area, strength+area
  double direction = 0;                  // direction filter tolerance (rad); 0 = off
  bool thin = false;                     // sobel: thin edges at sub-pixel positions
};

// Adds --detector, --low, --high, --fixed-threshold, --guard, --guard-radius, --bayer, --mask,
// --edge-smooth, --weight, --direction-filter and --thin. `prefix` starts every description (e.g. "With
// --calib: "). `smooth_names` names the pre-smoothing option: tileplan keeps its own --smooth as
// well ("--smooth,--edge-smooth"), tilematch's --smooth being its mod-space smoothing.
void add_edge_cli_options(CLI::App& app, EdgeCliOptions& o, const std::string& prefix = "",
                          const std::string& smooth_names = "--edge-smooth");

// Fills the edge part of `ro` (detector, thresholds, guard, Bayer method, mask, pre-smoothing,
// point weights, direction filter, thin edges). Throws UsageError / InputError for a bad
// detector name, a direction filter outside [0, 45deg), --thin with another detector than sobel
// or an unreadable mask.
void apply_edge_cli_options(const EdgeCliOptions& o, PlanRunOptions& ro);

// Whether any of these options differs from its default (for "needs --calib" checks).
bool edge_cli_options_given(const EdgeCliOptions& o);

}  // namespace tileloc
