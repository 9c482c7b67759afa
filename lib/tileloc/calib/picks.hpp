#pragma once
// Picks (tilecalib build's input): reading them, grouping the same floor point across snapshots,
// aligning each snapshot to the points' medians, robust outlier rejection, averaging and the
// per-point standard deviations.
#include <cmath>
#include <string>
#include <vector>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

// One picked point: pixel (u, v) (integer = pixel centre) of robot-frame floor point (x, y) [m].
struct Pick {
  std::string snapshot;  // as written in the record
  double u = 0, v = 0, x = 0, y = 0;
  Where where;  // file and line of the record
};

struct ReadPicksOptions {
  bool skip_invalid = false;     // bad records become counted warnings
  std::string root;              // base directory for snapshot paths (default: the picks file's)
  bool check_snapshots = true;   // the snapshot file must exist
};
// Reads a picks file (tileloc-records(5)); throws InputError for bad records, unknown snapshots.
std::vector<Pick> read_picks(const std::string& path, const ReadPicksOptions& opt = {});
Json pick_to_json(const Pick& p);

struct OutlierOptions {
  // Each snapshot's picks are first aligned to the points' medians by a homography of the image
  // (a robot re-aligned a little differently moves all its picks coherently: that is alignment
  // error, reported per snapshot, not a bad pick). A pick is then rejected when its aligned
  // distance to its point's median pixel exceeds
  // max(sigma * robust_sd, min_px); robust_sd = max(the point's, the pooled one) from the
  // median distance (Rayleigh: median = 1.1774 sd),
  // corrected for the n-1 degrees of freedom left after taking the point's median. sigma <= 0 disables rejection.
  double sigma = 5.0;
  double min_px = 2.0;
};

struct GroupOptions {
  double merge_distance = 0.005;  // picks of floor points closer than this are the same point [m]
  OutlierOptions outliers;
};

struct RejectedPick {
  Pick pick;
  double distance = 0;   // px from the point's median
  double threshold = 0;  // px
};

// A floor point with all its picks.
struct CalibPoint {
  double x = 0, y = 0;           // floor position [m] (mean of the grouped picks' x, y)
  double u = 0, v = 0;           // mean pixel over the kept picks
  double sd_u = NAN, sd_v = NAN; // sample standard deviation (n-1) of the kept picks; NaN if n < 2
  double median_u = 0, median_v = 0;
  int n = 0;                     // kept picks
  int n_rejected = 0;
  std::vector<double> us, vs;    // kept pick pixels
  std::vector<std::string> snapshots;
};

struct SnapshotStats {
  std::string snapshot;
  int picks = 0, rejected = 0;
  bool aligned = false;      // enough picks (8) for the alignment homography
  double shift_rms = 0;      // RMS displacement of its picks from the medians, raw [px]
  double residual_rms = 0;   // RMS after the alignment homography [px]
};

struct PointSet {
  std::vector<CalibPoint> points;
  std::vector<RejectedPick> rejected;
  std::vector<SnapshotStats> snapshot_stats;  // sorted by name
  int snapshots = 0;
  double pooled_sd = 0;  // robust per-axis pick s.d. after alignment, over all points [px]
};

// Groups, rejects outliers, averages. Deterministic (points sorted by x, then y).
PointSet group_picks(const std::vector<Pick>& picks, const GroupOptions& opt = {});

// The JSON report of the points (the per-point table) and rejected picks.
Json points_report(const PointSet& ps);

}  // namespace tileloc
