#include "tileloc/tool/cli.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/units.hpp"
#include "tileloc/core/version.hpp"

namespace tileloc {

void add_logging_options(CLI::App& app, CommonOptions& o) {
  app.add_flag("-q,--quiet", o.quiet, "Print nothing on stderr but errors");
  app.add_flag("-v,--verbose", o.verbose, "Print more detail on stderr");
  app.set_version_flag("--version", version_line(app.get_name()), "Print the version and exit");
}

void add_record_options(CLI::App& app, CommonOptions& o) {
  app.add_flag("--skip-invalid", o.skip_invalid,
               "Skip bad records with a counted warning instead of stopping");
  app.add_option("--root", o.root, "Resolve relative paths in records against DIR")->type_name("DIR");
}

void add_common_options(CLI::App& app, CommonOptions& o) {
  add_logging_options(app, o);
  add_record_options(app, o);
}

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

namespace {
std::string range_text(const Range& r) {
  const bool deg = std::string(r.unit) == "deg";
  auto b = [&](double v) { return short_number(deg ? rad2deg(v) : v); };
  const std::string u = *r.unit ? std::string(" ") + r.unit : std::string();
  if (r.hi >= kUnbounded) return (r.lo_open ? "> " : ">= ") + b(r.lo) + u;
  return (r.lo_open ? "(" : "[") + b(r.lo) + ", " + b(r.hi) + "]" + u;
}
// "" when v is finite and in r, else why.
std::string range_error(double v, const Range& r) {
  if (!std::isfinite(v)) return "is not a finite number";
  if (v < r.lo || v > r.hi || (r.lo_open && v == r.lo))
    return std::string(r.hi >= kUnbounded ? "must be " : "must be within ") + range_text(r);
  return "";
}
}  // namespace

CLI::Validator in_range(Range r) {
  return CLI::Validator(
      [r](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (end == s.c_str()) return "'" + s + "' is not a number";
        const std::string why = range_error(v, r);
        return why.empty() ? why : "'" + s + "' " + why;
      },
      range_text(r));
}

namespace {
CLI::Option* add_parsed(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                        double (*parse)(const std::string&, const std::string&), const char* unit,
                        const char* type, std::optional<Range> range) {
  auto* opt = app.add_option_function<std::string>(
      name,
      [&target, parse, unit, name, range](const std::string& s) {
        double v;
        try {
          v = parse(s, unit);
        } catch (const UsageError& e) {
          throw CLI::ValidationError(name, e.what());
        }
        if (range)
          if (const std::string why = range_error(v, *range); !why.empty())
            throw CLI::ValidationError(name, "'" + s + "' " + why);
        target = v;
      },
      range ? desc + " " + range_text(*range) : desc);
  opt->type_name(type);
  return opt;
}
}  // namespace

CLI::Option* add_length_option(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                               std::optional<Range> range) {
  return add_parsed(app, name, target, desc, &parse_length, "m", "LEN", range);
}
CLI::Option* add_angle_option(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                              std::optional<Range> range) {
  return add_parsed(app, name, target, desc, &parse_angle, "deg", "ANGLE", range);
}
CLI::Option* add_duration_option(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                                 std::optional<Range> range) {
  return add_parsed(app, name, target, desc, &parse_duration, "s", "TIME", range);
}

namespace {
// Option values that are files, directories or words, not numbers ("inf" may name a file).
bool names_a_thing(const CLI::Option& o) {
  const std::string t = o.get_type_name();
  for (const char* k : {"FILE", "DIR", "INPUT", "IMAGE", "PATH", "NAME", "KIND", "METHOD", "MODE", "HEX"})
    if (t.find(k) != std::string::npos) return true;
  return o.get_positional();
}
// Each comma-separated item of a value that reads as a non-finite number: "nan", "inf", "1e999",
// "-Infinity", also with a unit suffix ("nanm", "infdeg").
bool non_finite_item(const std::string& value) {
  std::stringstream ss(value);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const char* s = item.c_str();
    while (std::isspace(static_cast<unsigned char>(*s))) ++s;
    char* end = nullptr;
    const double v = std::strtod(s, &end);
    if (end != s && !std::isfinite(v)) return true;
  }
  return false;
}
// The central NaN/infinity check, run after parsing over the options of the app and its
// subcommands: CLI11 reads "nan" into a double option as a number.
void refuse_non_finite(const CLI::App& app) {
  for (const CLI::Option* o : app.get_options()) {
    if (o->count() == 0 || names_a_thing(*o)) continue;
    for (const std::string& v : o->results())
      if (non_finite_item(v)) throw UsageError(o->get_name() + ": '" + v + "' is not a finite number");
  }
  for (const CLI::App* sub : app.get_subcommands())
    if (sub->parsed()) refuse_non_finite(*sub);
}
}  // namespace

ProcessNoise ProcessNoiseOptions::resolve() const {
  ProcessNoise q = file.empty() ? ProcessNoise{} : ProcessNoise::load(file);
  const std::array<double*, 4> targets = q.fields();
  for (size_t i = 0; i < 4; ++i)
    if (overrides[i]) {
      if (!(*overrides[i] >= 0) || !std::isfinite(*overrides[i]))
        throw UsageError("--noise-*: variances must be finite and >= 0");
      *targets[i] = *overrides[i];
    }
  return q;
}

void add_process_noise_options(CLI::App& app, ProcessNoiseOptions& o, const std::string& what) {
  app.add_option("--noise", o.file, what + ": odometry error model file (tilefuse --learn-noise; default: the built-in values)")
      ->type_name("FILE");
  const ProcessNoise def;
  const std::array<std::pair<const char*, std::string>, 4> opts = {{
      {"--noise-forward", "forward variance per metre travelled, m^2/m"},
      {"--noise-lateral", "lateral variance per metre travelled, m^2/m"},
      {"--noise-turn", "heading variance per radian turned, rad^2/rad"},
      {"--noise-heading-drift", "heading variance per metre travelled, rad^2/m"},
  }};
  const double defs[4] = {def.forward, def.lateral, def.turn, def.heading_drift};
  for (size_t i = 0; i < 4; ++i) {
    std::ostringstream d;
    d << what << ": " << opts[i].second << " (default " << defs[i] << ")";
    app.add_option(opts[i].first, o.overrides[i], d.str())->type_name("VAR");
  }
}

Eigen::Vector3d parse_pose_std(const std::string& text, const std::string& option) {
  const Pose2 s = parse_pose(text);
  if (!(s.x > 0 && s.y > 0 && s.theta > 0)) throw UsageError(option + ": standard deviations must be positive");
  return Eigen::Vector3d(s.x, s.y, s.theta);
}

void add_tile_options(CLI::App& app, TileGrid& grid) {
  app.add_option_function<std::string>(
         "--tile",
         [&grid](const std::string& s) {
           try {
             grid.period_x = grid.period_y = parse_length(s, "m");
           } catch (const UsageError& e) {
             throw CLI::ValidationError("--tile", e.what());
           }
           if (!(grid.period_x >= kTileRange.lo && grid.period_x <= kTileRange.hi))
             throw CLI::ValidationError("--tile", "'" + s + "' must be within " + range_text(kTileRange));
         },
         "Square tile period (default 12in) " + range_text(kTileRange))
      ->type_name("LEN");
  add_length_option(app, "--tile-x", grid.period_x, "Tile period along world x (rectangular tiles)", kTileRange);
  add_length_option(app, "--tile-y", grid.period_y, "Tile period along world y (rectangular tiles)", kTileRange);
  app.add_option_function<std::string>(
         "--grid-origin",
         [&grid](const std::string& s) {
           try {
             auto v = parse_length_list(s, "m");
             if (v.size() != 2) throw UsageError("expected X,Y");
             grid.origin_x = v[0];
             grid.origin_y = v[1];
           } catch (const UsageError& e) {
             throw CLI::ValidationError("--grid-origin", e.what());
           }
         },
         "World position X,Y of one grid-line crossing (default 0,0)")
      ->type_name("X,Y");
}

void add_plan_options(CLI::App& app, PlanGeometry& plan) {
  add_length_option(app, "--plan-x-min", plan.x_min, "Plan view: nearest robot x (default 1.5ft)");
  add_length_option(app, "--plan-x-max", plan.x_max, "Plan view: farthest robot x (default 11.5ft)");
  add_length_option(app, "--plan-y-min", plan.y_min, "Plan view: rightmost robot y (default -4.5ft)");
  add_length_option(app, "--plan-y-max", plan.y_max, "Plan view: leftmost robot y (default 4.5ft)");
  add_length_option(app, "--plan-cell", plan.cell, "Plan view: cell size (default 0.01ft)");
}

int run_tool(CLI::App& app, int argc, char** argv, CommonOptions& common, const std::function<void()>& body) {
  set_tool_name(app.get_name());
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << printable(e.what()) << " (see --help)\n";
    return static_cast<int>(ExitCode::usage);
  }
  try {
    refuse_non_finite(app);
  } catch (const UsageError& e) {
    std::cerr << app.get_name() << ": " << printable(e.what()) << " (see --help)\n";
    return static_cast<int>(ExitCode::usage);
  }
  set_log_level(common.quiet ? LogLevel::quiet : common.verbose ? LogLevel::verbose : LogLevel::normal);
  try {
    body();
    return static_cast<int>(ExitCode::ok);
  } catch (const Error& e) {
    std::cerr << app.get_name() << ": " << printable(e.what()) << '\n';
    return static_cast<int>(e.code());
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << printable(e.what()) << '\n';
    return static_cast<int>(ExitCode::usage);
  } catch (const std::exception& e) {
    std::cerr << app.get_name() << ": internal error: " << printable(e.what()) << '\n';
    return static_cast<int>(ExitCode::internal);
  }
}

}  // namespace tileloc
