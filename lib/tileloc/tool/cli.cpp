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

namespace {
CLI::Option* add_parsed(CLI::App& app, const std::string& name, double& target, const std::string& desc,
                        double (*parse)(const std::string&, const std::string&), const char* unit,
                        const char* type) {
  auto* opt = app.add_option_function<std::string>(
      name,
      [&target, parse, unit, name](const std::string& s) {
        try {
          target = parse(s, unit);
        } catch (const UsageError& e) {
          throw CLI::ValidationError(name, e.what());
        }
      },
      desc);
  opt->type_name(type);
  return opt;
}
}  // namespace

CLI::Option* add_length_option(CLI::App& app, const std::string& name, double& target, const std::string& desc) {
  return add_parsed(app, name, target, desc, &parse_length, "m", "LEN");
}
CLI::Option* add_angle_option(CLI::App& app, const std::string& name, double& target, const std::string& desc) {
  return add_parsed(app, name, target, desc, &parse_angle, "deg", "ANGLE");
}
CLI::Option* add_duration_option(CLI::App& app, const std::string& name, double& target, const std::string& desc) {
  return add_parsed(app, name, target, desc, &parse_duration, "s", "TIME");
}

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
           if (!(grid.period_x > 0)) throw CLI::ValidationError("--tile", "must be positive");
         },
         "Square tile period (default 12in)")
      ->type_name("LEN");
  add_length_option(app, "--tile-x", grid.period_x, "Tile period along world x (rectangular tiles)");
  add_length_option(app, "--tile-y", grid.period_y, "Tile period along world y (rectangular tiles)");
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
    std::cerr << app.get_name() << ": " << e.what() << " (see --help)\n";
    return static_cast<int>(ExitCode::usage);
  }
  set_log_level(common.quiet ? LogLevel::quiet : common.verbose ? LogLevel::verbose : LogLevel::normal);
  try {
    body();
    return static_cast<int>(ExitCode::ok);
  } catch (const Error& e) {
    std::cerr << app.get_name() << ": " << e.what() << '\n';
    return static_cast<int>(e.code());
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << e.what() << '\n';
    return static_cast<int>(ExitCode::usage);
  } catch (const std::exception& e) {
    std::cerr << app.get_name() << ": internal error: " << e.what() << '\n';
    return static_cast<int>(ExitCode::internal);
  }
}

}  // namespace tileloc
