#pragma once
// Everything one record needs to be matched: its plan-view edges (from tileplan's plan image, or
// found in-process from the frame's image through a calibration), the grid match against a prior,
// the photometric refinement, the record's "match" object and, on request, the pictures.
#include <array>
#include <filesystem>
#include <memory>
#include <optional>

#include <opencv2/core.hpp>

#include "tileloc/calib/table.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/match/match.hpp"
#include "tileloc/match/photometric.hpp"
#include "tileloc/plan/plan.hpp"

namespace tileloc {

struct FrameMatcherOptions {
  MatchOptions match;
  // In-process edges (tilematch --calib): the calibration and how to find the edges. Null: the
  // records carry tileplan's plan.image.
  const CalibTable* calib = nullptr;
  PlanRunOptions plan;
  std::filesystem::path overlay_dir;  // empty: no pictures
  bool use_polarity = true;           // read plan.gradient_image when a record names one
};

// One thread's buffers for FrameMatcher::match, owned by the caller (one per thread).
struct FrameWorkspace {
  MatchWorkspace match;
  PlanWorkspace plan;  // the in-process edges (with a calibration)
};

class FrameMatcher {
 public:
  // Creates the overlay directory (IoError when that fails). base_dir: where the records' relative
  // paths resolve.
  FrameMatcher(const FrameMatcherOptions& opt, std::filesystem::path base_dir);
  // Matches one record against `prior` and sets rec["match"]; prior_cov (row-major x, y, theta)
  // is recorded with it. Throws InputError for a bad record or image. The workspace is the
  // caller's, one per thread.
  MatchResult match(Json& rec, const Where& w, long index, const Pose2& prior,
                    const std::optional<std::array<double, 9>>& prior_cov, FrameWorkspace& ws) const;
  const MatchOptions& match_options() const { return opt_.match; }

 private:
  PlanEdges edges_of(Json& rec, const Where& w, long index, double heading, PlanWorkspace& ws, cv::Mat* gray) const;
  void write_pictures(const Json& rec, long index, const PlanEdges& e, const MatchResult& r) const;

  FrameMatcherOptions opt_;
  std::filesystem::path base_dir_;
  std::unique_ptr<PlanRunner> runner_;
  std::unique_ptr<FloorPixels> floor_;  // with a calibration: the photometric refinement's pixels
};

}  // namespace tileloc
