// Fuzzes the JSON Lines record reader, the typed field accessors, tilecred's reading and
// scoring of a match and its parameter file: any byte string must give records or InputErrors, never a crash, hang or
// other exception.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "tileloc/match/confidence.hpp"
#include "tileloc/cred/learn.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/records.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  tileloc::RecordReader reader(in, "fuzz.jsonl", "/tmp");
  tileloc::Json rec;
  for (int i = 0; i < 1000; ++i) {
    try {
      if (!reader.next(rec)) break;
      const tileloc::Where& w = reader.where();
      for (const char* f : {"t", "x", "y", "theta", "prior.x", "match.pose.x"}) {
        try { (void)tileloc::require_number(rec, f, w); } catch (const tileloc::InputError&) {}
      }
      try { (void)tileloc::require_int(rec, "frame", w); } catch (const tileloc::InputError&) {}
      try { (void)tileloc::require_string(rec, "image", w); } catch (const tileloc::InputError&) {}
      try { (void)tileloc::ConfidenceFunction::from_json(rec, "match.conf.x", w); } catch (const tileloc::InputError&) {}
      // what tilecred does with a record: parse the match (prior covariance included), score it
      // (prior gate included) and write the cred object
      try {
        const tileloc::MatchView m = tileloc::read_match(rec, w);
        (void)tileloc::to_json(tileloc::assess_match(m, tileloc::CredibilityParams{}));
      } catch (const tileloc::InputError&) {
      }
      // a record read as a credibility parameter file (tracked thresholds included)
      try {
        (void)tileloc::CredibilityParams::from_json(rec, "fuzz.json").to_json();
      } catch (const tileloc::InputError&) {
      }
      std::ostringstream out;
      tileloc::RecordWriter(out).write(rec);
    } catch (const tileloc::InputError&) {
    }
  }
  return 0;
}
