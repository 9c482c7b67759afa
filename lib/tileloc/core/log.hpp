#pragma once
// Logging and progress on stderr (stdout carries data only), the version line and the location of
// share/tileloc/. The tools set the level from --quiet/--verbose (tool/cli.hpp, run_tool); the
// library logs through these without depending on the command-line code.
#include <string>

namespace tileloc {

// Logging to stderr; level set by run_tool (tool/cli.hpp) from --quiet/--verbose.
enum class LogLevel { quiet = 0, normal = 1, verbose = 2 };
void set_log_level(LogLevel l);
LogLevel log_level();
void set_tool_name(const std::string& name);
const std::string& tool_name();
void log_info(const std::string& msg);     // shown unless --quiet
void log_warn(const std::string& msg);     // shown unless --quiet, prefixed "warning: "
void log_verbose(const std::string& msg);  // shown with --verbose

// A progress line on stderr, only when stderr is a terminal and not --quiet.
class Progress {
 public:
  Progress(std::string what, long total);  // total <= 0: unknown
  void step(long n = 1);
  ~Progress();

 private:
  std::string what_;
  long total_, done_ = 0;
  bool active_;
  double last_ = 0;
};

// The version line every tool prints for --version.
std::string version_line(const std::string& tool);
// Locates a file of share/tileloc/: $TILELOC_SHARE, then the installed dir, then the source tree.
std::string share_file(const std::string& name);

}  // namespace tileloc
