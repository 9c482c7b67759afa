#pragma once
// tilecred's two jobs over record streams: scoring every match (apply) and collecting the
// labelled measurements that learning reads (learn_credibility in cred/learn.hpp).
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tileloc/cred/credibility.hpp"
#include "tileloc/cred/learn.hpp"
#include "tileloc/io/record_loop.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

struct CredApplyStats {
  long records = 0;
  long no_result = 0;                // matches that are not ok
  std::array<long, 3> trusted{};     // x, y, theta
  long gated = 0;                    // untrusted by the prior gate
  long tracked = 0;                  // tested with the tracked thresholds
  long skipped = 0;                  // invalid records skipped
  std::vector<EstimatePoint> points;  // with keep_points: every ok match's pose and trust
};

// Adds "cred" to every record of `input` and writes it to `out`.
CredApplyStats apply_credibility(const std::string& input, RecordWriter& out, const CredibilityParams& params,
                                 const RecordInputOptions& in, bool keep_points = false);

// The measurements of `inputs` labelled against the truth: by frame id from `truth`, or every one
// against `fixed` when given. A frame missing from the truth is an input error.
std::vector<CredSample> read_labelled_samples(const std::vector<std::string>& inputs, const RecordInputOptions& in,
                                              const std::map<long long, Pose2>& truth, const std::optional<Pose2>& fixed,
                                              const std::string& truth_name, const LabelOptions& label,
                                              const CredibilityParams& scoring);

}  // namespace tileloc
