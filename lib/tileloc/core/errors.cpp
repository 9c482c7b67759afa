#include "tileloc/core/errors.hpp"

namespace tileloc {

std::string format_position(const std::string& file, long line, const std::string& field,
                            const std::string& what) {
  std::string s;
  if (!file.empty()) s += file;
  if (line > 0) s += (s.empty() ? "line " : ":") + std::to_string(line);
  if (!s.empty()) s += ": ";
  if (!field.empty()) s += field + ": ";
  return s + what;
}

InputError::InputError(const std::string& file, long line, const std::string& field,
                       const std::string& what)
    : Error(ExitCode::bad_input, format_position(file, line, field, what)),
      file_(file), field_(field), what_(what), line_(line) {}

}  // namespace tileloc
