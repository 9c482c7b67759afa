#pragma once
// Odometry records (tileloc-records(5)): {"version":1,"t":s,"x":m,"y":m,"theta":rad}, the
// cumulative pose of the robot in the odometry frame, one record per sample, times strictly
// increasing. This module reads and validates them and interpolates the cumulative pose at any
// time between two samples (used by tilefuse's process model and tilematch's tracking mode).
#include <cstddef>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

// Physical bounds of odometry (tileloc-records(5)): a sample beyond them is bad input (exit 3),
// not a pose for the filter. A floor robot is far inside them; 1e300 is not.
inline constexpr double kMaxOdomPosition = 1e6;  // m from the odometry origin
inline constexpr double kMaxOdomSpeed = 50;      // m/s between consecutive samples
inline constexpr double kMaxOdomTurnRate = 50;   // rad/s between consecutive samples

struct OdomSample {
  double t = 0;  // s
  Pose2 pose;    // cumulative pose in the odometry frame
};

// Parses one odometry record (fields t, x, y, theta; all finite numbers). Throws InputError
// naming w and the field.
OdomSample parse_odometry(const Json& rec, const Where& w);
// The record of a sample ("version" first).
Json odometry_record(const OdomSample& s);

// Interpolates between two samples a (at a.t) and b (at b.t > a.t): x and y linearly, heading
// along the shorter arc. t outside [a.t, b.t] extrapolates linearly.
Pose2 interpolate_pose(const OdomSample& a, const OdomSample& b, double t);

// A time-ordered sequence of odometry samples with interpolation.
class OdometryTrack {
 public:
  // Appends a sample. Throws InputError(w, "t", ...) when t is not strictly greater than the
  // last sample's time (out-of-order or duplicate odometry is never reordered silently).
  void push(const OdomSample& s, const Where& w = {});
  bool empty() const { return samples_.empty(); }
  std::size_t size() const { return samples_.size(); }
  const OdomSample& front() const { return samples_.front(); }
  const OdomSample& back() const { return samples_.back(); }
  const OdomSample& operator[](std::size_t i) const { return samples_[i]; }
  double t_begin() const { return samples_.front().t; }
  double t_end() const { return samples_.back().t; }

  // The cumulative odometry pose at time t, interpolated between the samples around t;
  // nullopt when t is outside [t_begin, t_end] (or the track is empty).
  std::optional<Pose2> interpolate(double t) const;
  // As interpolate(), but clamps t into the track's span (the pose is held before the first
  // and after the last sample). Throws std::logic_error on an empty track.
  Pose2 interpolate_clamped(double t) const;
  // Index of the last sample with time <= t, or -1 when t < t_begin.
  long index_at(double t) const;

  // Forgets samples that are no longer needed to interpolate at times >= t (keeps the last
  // sample at or before t).
  void trim_before(double t);

 private:
  std::deque<OdomSample> samples_;
};

// Reads odometry records one at a time, validating each and the time order.
class OdometryReader {
 public:
  // path "-" = stdin. Throws IoError when the file cannot be opened.
  explicit OdometryReader(const std::string& path, const std::string& root = "");
  // Reads the next sample. Throws InputError (file:line: field: what) for a malformed record
  // or a time not after the previous sample's; the reader stays usable afterwards (the bad
  // record is dropped), so --skip-invalid can go on.
  bool next(OdomSample& s);
  const Where& where() const { return reader_->where(); }

 private:
  std::unique_ptr<RecordReader> reader_;
  std::optional<OdomSample> last_;
};

// Reads a whole odometry file into a track (errors propagate; with skip_invalid, bad records
// are dropped with a counted warning).
OdometryTrack read_odometry_file(const std::string& path, bool skip_invalid = false, const std::string& root = "");

}  // namespace tileloc
