#pragma once
// The one exit-code table of the suite and the exceptions that map onto it.
// Every tool documents this table in its man page (EXIT STATUS) and in tileloc(7).
#include <stdexcept>
#include <string>

namespace tileloc {

enum class ExitCode : int {
  ok = 0,
  usage = 2,        // bad command line (CLI11 errors are mapped here)
  bad_input = 3,    // malformed record, missing/wrong field, bad image, mismatched calibration
  io = 4,           // cannot read or write a file or stream
  unavailable = 5,  // a resource is missing or busy: no camera, no FireWire access, bandwidth
  internal = 6,     // a bug: an invariant failed
  refused = 7,      // the data do not agree with one model (e.g. calibration points): no output
};

// Base of all tileloc errors; what() is the complete one-line message.
class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& msg) : std::runtime_error(msg), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

class UsageError : public Error {
 public:
  explicit UsageError(const std::string& msg) : Error(ExitCode::usage, msg) {}
};

// Bad input data. Carries the position so that the message reads "file:line: field: what".
class InputError : public Error {
 public:
  InputError(const std::string& file, long line, const std::string& field, const std::string& what);
  explicit InputError(const std::string& msg) : Error(ExitCode::bad_input, msg) {}
  const std::string& file() const { return file_; }
  long line() const { return line_; }
  const std::string& field() const { return field_; }
  const std::string& what_only() const { return what_; }

 private:
  std::string file_, field_, what_;
  long line_ = 0;
};

class IoError : public Error {
 public:
  explicit IoError(const std::string& msg) : Error(ExitCode::io, msg) {}
};

class UnavailableError : public Error {
 public:
  explicit UnavailableError(const std::string& msg) : Error(ExitCode::unavailable, msg) {}
};

// The data are readable but do not agree with one model, so any result would be wrong (tilecalib
// detect's points against one camera); the message says what to do.
class RefusedError : public Error {
 public:
  explicit RefusedError(const std::string& msg) : Error(ExitCode::refused, msg) {}
};
// A message as it may go to a terminal: valid UTF-8 kept, control characters and invalid bytes
// (a record's raw path, say) written as \xNN. Every message the tools print passes through it.
std::string printable(const std::string& msg);

// Formats "file:line: field: what" (parts that are empty are left out).
std::string format_position(const std::string& file, long line, const std::string& field,
                            const std::string& what);

}  // namespace tileloc
