#include "tileloc/core/signals.hpp"

#include <cerrno>
#include <cstring>

namespace tileloc {
namespace {
volatile std::sig_atomic_t g_stop = 0;

extern "C" void tileloc_stop_handler(int sig) {
  if (g_stop != 0 && g_stop == sig) {
    // Second signal of the same kind: the user insists.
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
