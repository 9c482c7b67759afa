#include "tileloc/core/log.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/version.hpp"

namespace tileloc {
namespace {
LogLevel g_level = LogLevel::normal;
std::string g_tool = "tileloc";
double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

void set_log_level(LogLevel l) { g_level = l; }
LogLevel log_level() { return g_level; }
void set_tool_name(const std::string& name) { g_tool = name; }
const std::string& tool_name() { return g_tool; }
void log_info(const std::string& msg) {
  if (g_level >= LogLevel::normal) std::cerr << g_tool << ": " << msg << '\n';
}
void log_warn(const std::string& msg) {
  if (g_level >= LogLevel::normal) std::cerr << g_tool << ": warning: " << printable(msg) << '\n';
}
void log_verbose(const std::string& msg) {
  if (g_level >= LogLevel::verbose) std::cerr << g_tool << ": " << msg << '\n';
}

std::string version_line(const std::string& tool) {
  return tool + " (tileloc) " + kVersionString;
}

std::string share_file(const std::string& name) {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("TILELOC_SHARE")) {
    if (fs::exists(fs::path(env) / name)) return (fs::path(env) / name).string();
  }
  for (const char* dir : {TILELOC_SHARE_DIR, TILELOC_SOURCE_SHARE_DIR})
    if (fs::exists(fs::path(dir) / name)) return (fs::path(dir) / name).string();
  throw IoError("cannot find share/tileloc/" + name + " (set TILELOC_SHARE)");
}

Progress::Progress(std::string what, long total)
    : what_(std::move(what)), total_(total), active_(isatty(STDERR_FILENO) && g_level >= LogLevel::normal) {}

void Progress::step(long n) {
  done_ += n;
  if (!active_) return;
  const double t = now_s();
  if (t - last_ < 0.2 && done_ != total_) return;
  last_ = t;
  if (total_ > 0)
    std::fprintf(stderr, "\r%s: %s %ld/%ld (%3.0f%%)", g_tool.c_str(), what_.c_str(), done_, total_,
                 100.0 * double(done_) / double(total_));
  else
    std::fprintf(stderr, "\r%s: %s %ld", g_tool.c_str(), what_.c_str(), done_);
}

Progress::~Progress() {
  if (active_ && done_ > 0) std::fprintf(stderr, "\n");
}

}  // namespace tileloc
