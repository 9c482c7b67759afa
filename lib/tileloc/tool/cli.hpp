#pragma once
// What every tool shares: option groups defined once, logging to stderr, and the mapping of
// errors to the exit-code table (errors.hpp). A tool's main() is:
//
//   int main(int argc, char** argv) {
//     CLI::App app{"one-line description", "tilefoo"};
//     tileloc::CommonOptions common; tileloc::add_common_options(app, common);
//     FooOptions opt; ...add its own options...
//     return tileloc::run_tool(app, argc, argv, common, [&] { foo(opt, ...); });
//   }
#include <array>
#include <functional>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include "tileloc/core/geometry.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/units.hpp"
#include "tileloc/motion/process_noise.hpp"

namespace tileloc {

struct CommonOptions {
  bool quiet = false;
  bool verbose = false;
  bool skip_invalid = false;  // record-level errors become counted warnings
  std::string root;           // base directory for relative paths in records
};

// --quiet, --verbose, --version (and --help from CLI11).
void add_logging_options(CLI::App& app, CommonOptions& o);
// --skip-invalid, --root DIR (for tools that read records).
void add_record_options(CLI::App& app, CommonOptions& o);
// Both of the above.
void add_common_options(CLI::App& app, CommonOptions& o);
// --tile LEN (square), --tile-x LEN, --tile-y LEN, --grid-origin X,Y.
void add_tile_options(CLI::App& app, TileGrid& grid);
// --plan-x-min ... --plan-cell: the plan-view area.
void add_plan_options(CLI::App& app, PlanGeometry& plan);
// A numeric option's documented range, in SI units (metres, radians, seconds) for the options
// with unit suffixes: values outside [lo, hi] are a usage error (exit 2) naming the option and the
// range. Size-like options get bounds from what the work would cost (tileloc(7), LIMITS).
struct Range {
  double lo = -1e300, hi = 1e300;
  const char* unit = "";  // how the bounds print: "m", "deg" (printed in degrees), "s" or ""
  bool lo_open = false;   // (lo, hi]: lo itself is out
};
inline constexpr double kUnbounded = 1e300;  // a hi of this prints as "> lo" or ">= lo"
// Every option of every tool refuses NaN and infinities (checked by run_tool after parsing, for
// all options whose value looks like a number); this validator adds the range.
CLI::Validator in_range(Range r);
// The tile period's range: a tile of 1 cm to 10 m (tileloc(7), LIMITS; mod space and the
// offset functions grow with the period over the Hough rho step).
inline constexpr Range kTileRange{0.01, 10.0, "m"};
// A length/angle/duration option parsed with unit suffixes (units.hpp) into SI.
CLI::Option* add_length_option(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                               std::optional<Range> range = std::nullopt);
CLI::Option* add_angle_option(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                              std::optional<Range> range = std::nullopt);
CLI::Option* add_duration_option(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                                 std::optional<Range> range = std::nullopt);
// "1e+300" and not a 300-digit number: how option values and bounds print in messages.
std::string short_number(double v);

// The odometry error model's options (tilefuse, tilematch's tracking mode): --noise FILE (a
// process noise file, e.g. from `tilefuse --learn-noise`) and --noise-forward/-lateral/-turn/
// -heading-drift VAR, which override the file's value (or the built-in default) one by one.
struct ProcessNoiseOptions {
  std::string file;
  std::array<std::optional<double>, 4> overrides;  // forward, lateral, turn, heading_drift
  // The model: the file's (or the defaults), then the overrides. Throws UsageError for a
  // negative or non-finite override, InputError / IoError for a bad file.
  ProcessNoise resolve() const;
};
void add_process_noise_options(CLI::App& app, ProcessNoiseOptions& o, const std::string& what);
// Parses SX,SY,STHETA (unit suffixes as for a pose, e.g. 5cm,5cm,2deg) into standard deviations
// in m, m, rad; throws UsageError naming `option` unless all three are positive.
Eigen::Vector3d parse_pose_std(const std::string& text, const std::string& option);

// Parses, runs body, maps exceptions to exit codes and prints one line "tool: message" to stderr.
int run_tool(CLI::App& app, int argc, char** argv, CommonOptions& common, const std::function<void()>& body);

}  // namespace tileloc
