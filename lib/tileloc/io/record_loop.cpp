#include "tileloc/io/record_loop.hpp"

#include "tileloc/core/errors.hpp"
#include "tileloc/core/log.hpp"

namespace tileloc {

void InvalidRecords::skip(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const InputError& ex) {
    if (!skip_) throw;
    ++count_;
    log_warn(std::string(ex.what()) + " (skipped)");
  }
}

void InvalidRecords::report() const {
  if (count_) log_warn("skipped " + std::to_string(count_) + " invalid record(s)");
}

}  // namespace tileloc
