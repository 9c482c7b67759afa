#include "tileloc/core/signals.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>

namespace tileloc {
namespace {
volatile std::sig_atomic_t g_stop = 0;

// The registered temporary files: a slot is free (0), being filled (1) or holds a path (2).
constexpr int kTempSlots = 64;
struct TempSlot {
  std::atomic<int> state{0};
  char path[4096];
};
TempSlot g_temp[kTempSlots];

void die_of(int sig) {
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  sigaction(sig, &dfl, nullptr);
  raise(sig);
}

extern "C" void tileloc_cleanup_handler(int sig) {
  remove_temp_files();
  die_of(sig);
}

void install_cleanup_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      if (sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;  // ignored or taken
      struct sigaction sa {};
      sa.sa_handler = tileloc_cleanup_handler;
      sigemptyset(&sa.sa_mask);
      sigaction(sig, &sa, nullptr);
    }
  });
}

extern "C" void tileloc_stop_handler(int sig) {
  if (g_stop != 0 && g_stop == sig) {
    // Second signal of the same kind: the user insists.
    remove_temp_files();
    struct sigaction dfl {};
    dfl.sa_handler = SIG_DFL;
    sigemptyset(&dfl.sa_mask);
    sigaction(sig, &dfl, nullptr);
    raise(sig);
    return;
  }
  g_stop = sig;
}
}  // namespace

int register_temp_file(const char* path) {
  if (std::strlen(path) >= sizeof g_temp[0].path) return -1;
  install_cleanup_handlers();
  for (int i = 0; i < kTempSlots; ++i) {
    int free_slot = 0;
    if (!g_temp[i].state.compare_exchange_strong(free_slot, 1)) continue;
    std::strcpy(g_temp[i].path, path);
    g_temp[i].state.store(2);
    return i;
  }
  return -1;
}

void unregister_temp_file(int slot) {
  if (slot >= 0 && slot < kTempSlots) g_temp[slot].state.store(0);
}

void remove_temp_files() {
  for (auto& t : g_temp)
    if (t.state.load() == 2) ::unlink(t.path);
}

bool stop_requested() { return g_stop != 0; }
int stop_signal() { return g_stop > 0 ? static_cast<int>(g_stop) : 0; }
void request_stop() {
  if (g_stop == 0) g_stop = -1;
}
void reset_stop() { g_stop = 0; }

void ignore_sigpipe() {
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGPIPE, &ign, nullptr);
}

bool last_error_was_broken_pipe() { return errno == EPIPE; }

StopSignals::StopSignals() {
  struct sigaction sa {};
  sa.sa_handler = tileloc_stop_handler;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: blocking poll()/read() return EINTR so the loop sees the flag
  sigaction(SIGINT, &sa, &old_int_);
  sigaction(SIGTERM, &sa, &old_term_);
  sigaction(SIGHUP, &sa, &old_hup_);
}

StopSignals::~StopSignals() {
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
  sigaction(SIGHUP, &old_hup_, nullptr);
}

}  // namespace tileloc
