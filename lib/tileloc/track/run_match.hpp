#pragma once
// tilematch's loop: every input record matched, in input order, and written out as soon as it is
// done (one flush per record). With priors in the records the frames are independent and run on a
// pool of threads; in tracking mode each prior comes from the previous frames' trusted matches and
// the odometry (track/tracker.hpp), so the frames run in order on one thread.
#include <optional>
#include <string>

#include <Eigen/Core>

#include "tileloc/cred/credibility.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/io/record_loop.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/match/frame_matcher.hpp"
#include "tileloc/motion/process_noise.hpp"

namespace tileloc {

struct TrackingOptions {
  OdometryTrack odometry;
  Pose2 start;                                         // the world pose at the first frame's time
  Eigen::Matrix3d start_cov = Eigen::Matrix3d::Zero();  // its covariance (m^2, rad^2)
  ProcessNoise noise;                                  // how the prior's covariance grows
  int gate_reset = 3;                                  // PoseTracker::set_gate_reset
  double gate_reset_time = 2.0;                        // s
  CredibilityParams cred;                              // which matches re-anchor the tracker
};

struct RunMatchOptions {
  FrameMatcherOptions frame;
  RecordInputOptions input;
  int threads = 1;  // without tracking
  std::optional<TrackingOptions> tracking;
};

struct RunMatchStats {
  long matched = 0;      // records written
  long failed = 0;       // of them, without a result (match.ok false)
  long skipped = 0;      // invalid records skipped (--skip-invalid)
  long trusted = 0;      // tracking: matches that re-anchored the tracker
  long gate_resets = 0;  // tracking
};

// Reads `in` to its end and writes each record with its "match" object to `out`. Throws
// InputError for a bad record (unless input.skip_invalid), IoError for a failed write.
RunMatchStats run_match(RecordReader& in, RecordWriter& out, const RunMatchOptions& opt);

}  // namespace tileloc
