#include "tileloc/io/truth.hpp"

#include <algorithm>
#include <vector>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

TruthRecords read_truth(const std::string& path, const std::string& root) {
  TruthRecords t;
  auto reader = RecordReader::open(path, root);
  std::vector<OdomSample> samples;
  Json rec;
  while (reader->next(rec)) {
    const Where& w = reader->where();
    const Json* kind = find_field(rec, "kind");
    if (!kind || !kind->is_string()) throw_field_error(w, "kind", "missing (not a tilesim truth file?)");
    OdomSample s;
    s.t = require_number(rec, "t", w);
    s.pose = {require_number(rec, "x", w), require_number(rec, "y", w), require_number(rec, "theta", w)};
    samples.push_back(s);
    if (kind->get<std::string>() != "frame") continue;
    const long long f = require_int(rec, "frame", w);
    if (!t.frames.emplace(f, s.pose).second)
      throw_field_error(w, "frame", "frame " + std::to_string(f) + " appears twice");
    if (!t.first_frame) t.first_frame = s.pose;
  }
  if (samples.empty()) throw InputError(path, 0, "", "no truth records");
  std::stable_sort(samples.begin(), samples.end(), [](const OdomSample& a, const OdomSample& b) { return a.t < b.t; });
  for (const auto& s : samples)
    if (t.track.empty() || s.t > t.track.t_end()) t.track.push(s);
  log_verbose(path + ": " + std::to_string(t.frames.size()) + " frame truths (" + std::to_string(samples.size()) +
              " records)");
  return t;
}

}  // namespace tileloc
