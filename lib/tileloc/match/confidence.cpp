#include "tileloc/match/confidence.hpp"

#include <string>

namespace tileloc {

Json ConfidenceFunction::to_json() const {
  return Json{{"start", start}, {"step", step}, {"period", period}, {"values", values}};
}

ConfidenceFunction ConfidenceFunction::from_json(const Json& rec, std::string_view path, const Where& w) {
  const std::string p(path);
  ConfidenceFunction f;
  f.start = require_number(rec, p + ".start", w);
  f.step = require_number(rec, p + ".step", w);
  f.period = optional_number(rec, p + ".period", w).value_or(0.0);
  f.values = require_number_array(rec, p + ".values", w);
  if (f.values.empty()) throw_field_error(w, p + ".values", "empty confidence function");
  if (!(f.step > 0)) throw_field_error(w, p + ".step", "must be positive");
  if (f.period < 0) throw_field_error(w, p + ".period", "must not be negative");
  return f;
}

}  // namespace tileloc
