#include "tileloc/core/errors.hpp"

#include <cstdio>

namespace tileloc {

namespace {
// Length of the valid UTF-8 sequence at s[i] (1 to 4), or 0 when it is not one.
size_t utf8_length(const std::string& s, size_t i) {
  const auto c = static_cast<unsigned char>(s[i]);
  size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
  if (n == 0 || i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k)
    if ((static_cast<unsigned char>(s[i + k]) & 0xc0) != 0x80) return 0;
  if (n == 2 && c < 0xc2) return 0;  // overlong
  return n;
}
}  // namespace

std::string printable(const std::string& msg) {
  std::string out;
  out.reserve(msg.size());
  for (size_t i = 0; i < msg.size();) {
    const auto c = static_cast<unsigned char>(msg[i]);
    const size_t n = utf8_length(msg, i);
    if (n == 0 || (n == 1 && (c < 0x20 || c == 0x7f))) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
      ++i;
    } else {
      out.append(msg, i, n);
      i += n;
    }
  }
  return out;
}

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
