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

long for_each_record(const std::vector<std::string>& inputs, const RecordInputOptions& in,
                     const std::function<void(Json& rec, const Where& w)>& body) {
  InvalidRecords invalid(in.skip_invalid);
  for (const auto& input : inputs) {
    auto reader = RecordReader::open(input, in.root);
    Json rec;
    for (;;) {
      try {
        if (!reader->next(rec)) break;
        body(rec, reader->where());
      } catch (const InputError&) {
        invalid.skip(std::current_exception());
      }
    }
  }
  invalid.report();
  return invalid.count();
}

}  // namespace tileloc
