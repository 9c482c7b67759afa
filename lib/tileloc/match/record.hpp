#pragma once
// The "match" record object (tileloc-records(5)): its writer and its reader side by side, and the
// view of a match that the credibility test reads (cred/credibility.hpp, assess_match), made
// either from a record (tilecred) or from a match in memory (tilematch's tracker).
#include <optional>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/match/confidence.hpp"
#include "tileloc/match/evidence.hpp"
#include "tileloc/match/match.hpp"

namespace tileloc {

// The match object of a record (tilematch(1), RECORD FORMAT).
Json to_json(const MatchResult& r, const MatchOptions& o);

// What tilecred reads from one record's "match" object.
struct MatchView {
  bool ok = false;
  bool has_conf = false;
  Pose2 pose;  // world pose (when ok)
  ConfidenceFunction theta, x, y;
  LineEvidence evidence;  // match.refine.contrast_x/y and polarity_x/y (NaN when absent)
  FitUncertainty uncertainty;  // match.refine.sigma_* and corr_* (NaN when absent)
  std::optional<PriorWithCovariance> prior;  // match.prior with match.prior.cov (when it has one)
};
// Parses rec["match"]; throws InputError naming the field (no "match", malformed confidence
// functions, an ok match without "pose"/"conf").
MatchView read_match(const Json& rec, const Where& w);

// The view of a match in memory, as read_match() would read it back from to_json()'s record.
MatchView view_of(const MatchResult& m);
// What tilecred reads of a match's line evidence (contrast, polarity, the photometric depths).
LineEvidence line_evidence_of(const MatchResult& m);
// The uncertainty of the match's pose: the photometric refinement's when it succeeded, else the
// edge fit's.
const FitUncertainty& pose_uncertainty(const MatchResult& m);

}  // namespace tileloc
