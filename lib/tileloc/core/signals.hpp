#pragma once
// A process-wide "stop requested" flag set by SIGINT/SIGTERM (and SIGHUP: a closed terminal), for tools that run until told to
// stop (tilecap) or that want to finish the current record and exit with the stream complete.
//
//   tileloc::StopSignals guard;            // installs the handlers, restores them on destruction
//   while (!tileloc::stop_requested()) { ... one record ... }
//
// The first signal only sets the flag (and interrupts blocking calls with EINTR: the handlers are
// installed without SA_RESTART). A second signal of the same kind while a stop is already pending
// restores the default action and re-raises it, so a stuck program can still be killed.
#include <csignal>

namespace tileloc {

// True once SIGINT, SIGTERM or SIGHUP arrived (or request_stop() was called).
bool stop_requested();
// The signal number that requested the stop (0 when none, or when request_stop() was used).
int stop_signal();
// Sets the flag by hand (tests, or a tool stopping itself).
void request_stop();
// Clears the flag (tests).
void reset_stop();

// Ignores SIGPIPE so that writing to a closed pipe fails with EPIPE (an IoError) instead of
// killing the process before it can release resources.
void ignore_sigpipe();
// True when errno says the last write failed because the reader went away (EPIPE).
bool last_error_was_broken_pipe();

// Temporary files (AtomicFile's) that a signal ending the process must not leave behind. The
// first registration installs, for SIGINT/SIGTERM/SIGHUP still at their default action, a
// handler that unlinks the registered files and then dies of the signal as before; a StopSignals
// handler does the same when a second signal kills the process. Returns a slot for
// unregister_temp_file (-1 when all slots are taken: the file is then not cleaned up).
int register_temp_file(const char* path);
void unregister_temp_file(int slot);
// Unlinks every registered temporary file (async-signal-safe).
void remove_temp_files();

// RAII: installs the SIGINT/SIGTERM/SIGHUP handlers and restores the previous ones when destroyed.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_{}, old_term_{}, old_hup_{};
};

}  // namespace tileloc
