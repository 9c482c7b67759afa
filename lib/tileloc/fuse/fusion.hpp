#pragma once
// Fusion of odometry and vision (tilefuse): an extended Kalman filter on the world pose
// (x, y, theta), predicted by odometry increments and updated by the trusted axes of the vision
// measurements, with outlier gating and measurements applied at their capture time (a history of
// states is kept; a late measurement rewinds the filter to the state before it, is applied there
// and the filter is re-predicted through the stored odometry and later measurements, as
// robot_localization's smooth_lagged_data does).
#include <array>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/motion/process_noise.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

struct FusionOptions {
  ProcessNoise noise;
  double gate = 5.0;     // Mahalanobis distance above which a measurement is rejected; <= 0: no gate
  int gate_reset = 5;    // after this many consecutive gated measurements the next one is applied
                         // ungated (the filter, not the vision, is assumed lost); 0: never
  double history = 2.0;  // s of states kept for late measurements
  double max_extrapolation = 0.5;  // s: at the end, measurements up to this far after the last
                                   // odometry sample are applied with the pose held
};

enum Axis { kAxisX = 0, kAxisY = 1, kAxisTheta = 2 };

// One vision measurement: the world pose from tilematch with tilecred's verdict per axis.
struct VisionMeasurement {
  double t = 0;      // capture time (record "t" minus the declared latency)
  bool ok = false;   // match.ok
  Pose2 pose;        // match.pose (world)
  std::array<bool, 3> trusted{false, false, false};  // x, y, theta
  std::array<double, 3> variance{0, 0, 0};           // m^2, m^2, rad^2 (trusted axes)
  // error correlation of (x, y), (x, theta), (y, theta) from cred.correlation (0 when absent):
  // the measurement covariance between two trusted axes a, b is rho_ab sqrt(variance_a variance_b)
  std::array<double, 3> correlation{0, 0, 0};
  long long frame = -1;                              // frame number when the record has one
  bool any_trusted() const { return ok && (trusted[0] || trusted[1] || trusted[2]); }
  bool all_trusted() const { return ok && trusted[0] && trusted[1] && trusted[2]; }
  // Measurement covariance between axes a and b (variance on the diagonal).
  double covariance(int a, int b) const;
};

// Parses a measurement record (frame record with "match" and "cred"); capture time = t - latency.
// A record whose match is not ok is returned with ok = false (nothing trusted). Throws InputError.
VisionMeasurement parse_measurement(const Json& rec, const Where& w, double latency = 0.0);

struct FusedState {
  double t = 0;
  Pose2 pose;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
};
// {"version":1,"t","x","y","theta","cov":[9]}
Json fused_record(const FusedState& s);
// Parses a fused record (for tests and plots). Throws InputError.
FusedState parse_fused(const Json& rec, const Where& w);

struct FusionCounts {
  long odometry = 0;         // odometry samples
  long measurements = 0;     // measurement records given
  long applied = 0;          // measurements that updated the filter (>= 1 axis)
  long gated = 0;            // rejected by the Mahalanobis gate
  long untrusted = 0;        // no trusted axis (or match not ok)
  long too_old = 0;          // capture time before the kept history: dropped
  long outside_odometry = 0; // before the first / too far after the last odometry sample: dropped
  long before_init = 0;      // no start pose yet (waiting for a fully trusted measurement)
  long rewinds = 0;          // late measurements that rewound the filter
  long gate_resets = 0;      // measurements applied ungated after gate_reset gated ones
  std::array<long, 3> axes_applied{0, 0, 0};
};
Json counts_json(const FusionCounts& c);

// The filter with its history. Feed odometry samples (strictly increasing time) and measurements
// (any order, at most `history` late); outputs go to the sink as they become final.
class Fusion {
 public:
  enum class OutputRate { odom, frames };
  using Sink = std::function<void(const FusedState&)>;

  explicit Fusion(FusionOptions opt = {}, OutputRate rate = OutputRate::odom, Sink sink = {});

  // The pose and covariance at the first odometry sample. Without it the filter starts at the
  // first measurement whose three axes are trusted. Call before the first odometry sample.
  void set_start(const Pose2& pose, const Eigen::Matrix3d& cov);

  // Throws InputError(w, "t") when s.t is not after the previous sample.
  void add_odometry(const OdomSample& s, const Where& w = {});
  void add_measurement(const VisionMeasurement& m);
  // End of input: applies or drops the measurements still waiting for odometry.
  void finish();

  bool initialized() const;
  // The newest state (throws std::logic_error before initialization).
  FusedState current() const;
  const FusionCounts& counts() const { return counts_; }
  // world <- odometry frame transform fixed at initialization (for plotting odometry alone):
  // world pose of odometry alone = world_from_odom().compose(odometry pose).
  std::optional<Pose2> world_from_odom() const { return world_from_odom_; }
  double time() const;  // time of the newest event (NaN when none)

  // The filter's two steps (exposed for tests).
  static void predict(Eigen::Vector3d& x, Eigen::Matrix3d& P, const Pose2& increment, const ProcessNoise& q);
  // Returns false (and changes nothing) when gated; *d2 gets the squared Mahalanobis distance.
  static bool update(Eigen::Vector3d& x, Eigen::Matrix3d& P, const VisionMeasurement& m, double gate,
                     double* d2 = nullptr);

 private:
  enum class Status { none, applied, gated, untrusted, before_init };
  struct Event {
    double t = 0;
    bool is_vision = false;
    Pose2 odom;  // cumulative odometry pose at t (interpolated for vision events)
    VisionMeasurement meas;
    bool has_state = false;
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
    Status status = Status::none;
    std::array<bool, 3> used{false, false, false};  // axes applied
    int gated_run = 0;  // consecutive gated measurements up to this event
    bool reset = false; // applied ungated after a run of gated ones
  };

  void process(std::size_t k);          // recomputes events_[k] from events_[k-1]
  void replay(std::size_t from);        // process(from..end)
  void insert_vision(const VisionMeasurement& m, const Pose2& odom, bool emit);
  void set_status(Event& e, Status s, std::array<bool, 3> used = {false, false, false});
  void trim();
  void emit(const Event& e);

  FusionOptions opt_;
  OutputRate rate_;
  Sink sink_;
  std::optional<Pose2> start_pose_;
  Eigen::Matrix3d start_cov_ = Eigen::Matrix3d::Zero();
  std::optional<Pose2> world_from_odom_;
  OdometryTrack odom_;
  std::deque<Event> events_;
  std::vector<VisionMeasurement> pending_;  // waiting for odometry past their time, sorted by t
  FusionCounts counts_;
  double first_odom_t_ = 0;
};

}  // namespace tileloc

namespace tileloc {

// The streaming driver behind tilefuse: reads odometry and measurement records merged by
// their "t" (odometry first on ties), runs the filter and writes fused records as they are
// produced (one line each, flushed).
struct FuseStreamsOptions {
  FusionOptions filter;
  Fusion::OutputRate rate = Fusion::OutputRate::odom;
  double latency = 0.0;                 // s subtracted from each measurement's "t"
  std::optional<Pose2> start;           // world pose at the first odometry sample
  Eigen::Vector3d start_std{0.05, 0.05, 0.035};  // its standard deviations (m, m, rad)
  bool skip_invalid = false;
  std::string root;
  bool keep = false;                    // keep the inputs and outputs in the result (plots, truth)
  Fusion::Sink also;                    // called with each fused state after its record (--bag-out)
};

struct FuseRun {
  FusionCounts counts;
  long skipped = 0;                     // invalid records skipped (--skip-invalid)
  long written = 0;
  std::optional<Pose2> world_from_odom;
  // with keep:
  std::vector<OdomSample> odometry;
  std::vector<VisionMeasurement> measurements;
  std::vector<FusedState> fused;
};

// meas_path "" = no measurements (odometry alone, needs a start pose); "-" = stdin.
FuseRun fuse_streams(const std::string& odom_path, const std::string& meas_path, RecordWriter& out,
                     const FuseStreamsOptions& opt);

}  // namespace tileloc
