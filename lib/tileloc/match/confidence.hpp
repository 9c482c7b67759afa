#pragma once
// A sampled confidence function: the interface between tilematch (which computes the heading and
// offset confidence functions from mod space) and tilecred (which scores them). In records it is
// {"start": s, "step": d, "period": P, "values": [...]} (SI units; period 0 = not cyclic).
#include <vector>

#include "tileloc/io/records.hpp"

namespace tileloc {

struct ConfidenceFunction {
  double start = 0;   // abscissa of values[0] (rad for heading, m for offsets)
  double step = 0;    // sample spacing
  double period = 0;  // > 0: the abscissa is cyclic with this period (offsets, mod space)
  std::vector<double> values;

  double at(size_t i) const { return start + step * static_cast<double>(i); }
  Json to_json() const;
  // Throws InputError naming `path` when malformed (missing fields, empty or non-finite values).
  static ConfidenceFunction from_json(const Json& j, std::string_view path, const Where& w);
};

}  // namespace tileloc
