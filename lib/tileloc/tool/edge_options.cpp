#include "tileloc/tool/edge_options.hpp"

#include <cmath>

#include "tileloc/tool/cli.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/core/units.hpp"

namespace tileloc {

void add_edge_cli_options(CLI::App& app, EdgeCliOptions& o, const std::string& prefix, const std::string& smooth_names) {
  app.add_option("--detector", o.detector, prefix + "edge detector sobel (default), canny, laplace, wlv")
      ->type_name("NAME")
      ->check(CLI::IsMember({"sobel", "canny", "laplace", "wlv"}));
  app.add_option("--low", o.low, prefix + "lower edge threshold, in the detector's strength units (see tileplan(1))")
      ->type_name("T")
      ->check(in_range({0, kUnbounded}));
  app.add_option("--high", o.high, prefix + "upper edge threshold (canny: hysteresis seeds; the others drop stronger responses)")
      ->type_name("T")
      ->check(in_range({0, kUnbounded}));
  app.add_flag("--fixed-threshold", o.fixed_threshold,
               prefix + "fixed thresholds instead of ones from each frame's response histogram");
  app.add_option("--guard", o.guard,
                 prefix + "sobel: no edge near a gradient above F times the upper threshold (default 1.5; 0 = off)")
      ->type_name("F")
      ->check(in_range({0, kUnbounded}));
  app.add_option("--guard-radius", o.guard_radius, prefix + "sobel: the guard's reach in pixels (default 3)")
      ->type_name("PX")
      ->check(in_range({0, 50}));
  app.add_option("--bayer", o.bayer, prefix + "Bayer RGGB to gray: direct (default) or demosaic")
      ->type_name("METHOD")
      ->check(CLI::IsMember({"direct", "demosaic"}));
  app.add_option("--mask", o.mask, prefix + "static mask image (calibration size; nonzero = never floor)")
      ->type_name("FILE");
  app.add_option(smooth_names, o.smooth, prefix + "Gaussian pre-smoothing sigma in pixels (default 2; 0 = none)")
      ->type_name("SIGMA")
      ->check(in_range({0.0, 20.0}));
  app.add_option("--weight", o.weight, prefix + "vote weight of an edge point: none (default), strength, area, strength+area")
      ->type_name("W")
      ->check(CLI::IsMember({"none", "strength", "area", "strength+area"}));
  add_angle_option(app, "--direction-filter", o.direction,
                   prefix + "keep edges whose floor gradient is within ANGLE of a grid normal (uses the prior's heading)");
  app.add_flag("--thin", o.thin, prefix + "sobel: keep only the gradient maxima across each edge, at sub-pixel positions");
}

void apply_edge_cli_options(const EdgeCliOptions& o, PlanRunOptions& ro) {
  ro.plan.edges.detector = parse_edge_detector(o.detector);
  ro.plan.edges.low = o.low;
  ro.plan.edges.high = o.high;
  ro.plan.edges.auto_threshold = !o.fixed_threshold;
  ro.plan.edges.guard.factor = o.guard;
  ro.plan.edges.guard.radius = o.guard_radius;
  ro.bayer = parse_bayer_method(o.bayer);
  if (!(o.direction >= 0) || o.direction >= deg2rad(45)) throw UsageError("--direction-filter: must be in [0, 45deg)");
  ro.plan.edges.smooth = o.smooth;
  ro.plan.edges.direction_tolerance = o.direction;
  if (o.thin && ro.plan.edges.detector != EdgeDetector::sobel) throw UsageError("--thin: the sobel detector only");
  ro.plan.edges.thin = o.thin;
  ro.plan.weight_strength = o.weight == "strength" || o.weight == "strength+area";
  ro.plan.weight_area = o.weight == "area" || o.weight == "strength+area";
  if (!o.mask.empty()) ro.plan.edges.mask = load_mono8(o.mask, "--mask");
}

bool edge_cli_options_given(const EdgeCliOptions& o) {
  const EdgeCliOptions d;
  return o.detector != d.detector || !std::isnan(o.low) || !std::isnan(o.high) || o.fixed_threshold != d.fixed_threshold ||
         o.guard != d.guard || o.guard_radius != d.guard_radius || o.bayer != d.bayer || !o.mask.empty() ||
         o.smooth != d.smooth || o.weight != d.weight || o.direction != d.direction || o.thin;
}

}  // namespace tileloc
