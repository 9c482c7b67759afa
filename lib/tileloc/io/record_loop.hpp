#pragma once
// How a tool reads its input records: where relative paths resolve, and whether a bad record ends
// the run (the default) or is skipped with a counted warning (--skip-invalid).
#include <exception>
#include <functional>
#include <string>
#include <vector>

#include "tileloc/io/records.hpp"

namespace tileloc {

struct RecordInputOptions {
  bool skip_invalid = false;  // record-level errors (InputError) become counted warnings
  std::string root;           // base directory for relative paths in records ("" = the input's)
};

// The skipped-record bookkeeping of one input. skip(e) rethrows e unless it is an InputError and
// skipping is on; then it warns "<message> (skipped)" and counts it. report() warns the total.
class InvalidRecords {
 public:
  explicit InvalidRecords(bool skip_invalid) : skip_(skip_invalid) {}
  void skip(const std::exception_ptr& e);
  long count() const { return count_; }
  void report() const;  // "skipped N invalid record(s)", when N > 0

 private:
  bool skip_;
  long count_ = 0;
};

// Runs body on every record of every input in turn ("-" = stdin), paths resolving against
// in.root; an InputError from reading or from body ends the run, or with in.skip_invalid is a
// counted warning. Returns the number skipped (and warns it once at the end).
long for_each_record(const std::vector<std::string>& inputs, const RecordInputOptions& in,
                     const std::function<void(Json& rec, const Where& w)>& body);

}  // namespace tileloc
