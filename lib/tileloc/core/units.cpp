#include "tileloc/core/units.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/geometry.hpp"

namespace tileloc {
namespace {

// Splits "12.5in" into 12.5 and "in"; the whole numeric prefix must parse and be finite.
void split_number(const std::string& text, double& value, std::string& unit, const char* what) {
  std::string t = text;
  while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.pop_back();
  size_t b = 0;
  while (b < t.size() && std::isspace(static_cast<unsigned char>(t[b]))) ++b;
  t = t.substr(b);
  const char* s = t.c_str();
  char* end = nullptr;
  value = std::strtod(s, &end);
  if (end == s) throw UsageError(std::string("not a ") + what + ": '" + text + "'");
  unit = std::string(end);
  if (!std::isfinite(value)) throw UsageError(std::string("not a finite ") + what + ": '" + text + "'");
}

}  // namespace

double parse_length(const std::string& text, const std::string& default_unit) {
  double v;
  std::string u;
  split_number(text, v, u, "length");
  if (u.empty()) u = default_unit;
  if (u == "m") return v;
  if (u == "cm") return v * 0.01;
  if (u == "mm") return v * 0.001;
  if (u == "in") return v * kInch;
  if (u == "ft") return v * kFoot;
  if (u == "km") return v * 1000.0;
  throw UsageError("unknown length unit '" + u + "' in '" + text + "' (use m, cm, mm, in, ft)");
}

double parse_angle(const std::string& text, const std::string& default_unit) {
  double v;
  std::string u;
  split_number(text, v, u, "angle");
  if (u.empty()) u = default_unit;
  if (u == "rad") return v;
  if (u == "deg") return deg2rad(v);
  if (u == "mrad") return v * 1e-3;
  throw UsageError("unknown angle unit '" + u + "' in '" + text + "' (use deg, rad, mrad)");
}

double parse_duration(const std::string& text, const std::string& default_unit) {
  double v;
  std::string u;
  split_number(text, v, u, "duration");
  if (u.empty()) u = default_unit;
  if (u == "s") return v;
  if (u == "ms") return v * 1e-3;
  if (u == "us") return v * 1e-6;
  if (u == "min") return v * 60.0;
  throw UsageError("unknown time unit '" + u + "' in '" + text + "' (use s, ms, us, min)");
}

std::vector<double> parse_length_list(const std::string& text, const std::string& default_unit) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(parse_length(item, default_unit));
  if (out.empty()) throw UsageError("empty list: '" + text + "'");
  return out;
}

Pose2 parse_pose(const std::string& text) {
  std::stringstream ss(text);
  std::string a, b, c, extra;
  if (!std::getline(ss, a, ',') || !std::getline(ss, b, ',') || !std::getline(ss, c, ',') ||
      std::getline(ss, extra, ','))
    throw UsageError("a pose is 'x,y,theta' (e.g. 1m,2m,90deg), got '" + text + "'");
  return Pose2{parse_length(a), parse_length(b), parse_angle(c)};
}

}  // namespace tileloc
