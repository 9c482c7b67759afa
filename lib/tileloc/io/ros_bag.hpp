#pragma once
// ROS 1 bags: whether the suite was built with bag support (TILELOC_ROSBAG), ROS time, and the
// writer of nav_msgs/Odometry bags (tilefuse --bag-out). Standard types only: the implementation
// (ros_bag_ros.cpp) is a C++17 unit that sees ROS's headers; without them every call throws
// UnavailableError saying how to enable bag support. Reading bags: capture/bag_reader.hpp.
#include <cstdint>
#include <memory>
#include <string>

namespace tileloc {

// True when the suite was built with ROS bag support.
bool bag_support_built();
// The one-line explanation used when it was not ("built without ROS bag support: ...").
std::string bag_support_missing();

// ROS time is unsigned whole nanoseconds: seconds -> (sec, nsec), rounded to the nearest
// nanosecond. Throws InputError(what, ...) for a negative or non-finite time.
struct RosStamp {
  std::uint32_t sec = 0, nsec = 0;
};
RosStamp to_ros_stamp(double t, const std::string& what);
inline double from_ros_stamp(std::uint32_t sec, std::uint32_t nsec) { return double(sec) + 1e-9 * double(nsec); }

// Writes nav_msgs/Odometry messages into a new bag, under a temporary name renamed over the final
// name by commit(), so that a failed run never leaves a partial bag behind.
struct BagPose {
  double stamp = 0;              // s (>= 0: ROS time is unsigned)
  double x = 0, y = 0, yaw = 0;  // m, m, rad
  double cov[9] = {};            // 3x3 of (x, y, yaw), row-major
};

class OdometryBagWriter {
 public:
  OdometryBagWriter(const std::string& path, std::string topic, std::string frame_id, std::string child_frame_id);
  ~OdometryBagWriter();
  OdometryBagWriter(const OdometryBagWriter&) = delete;
  OdometryBagWriter& operator=(const OdometryBagWriter&) = delete;
  void write(const BagPose& p);  // throws IoError (disk full) or InputError (negative stamp)
  void commit();
  long count() const { return count_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  long count_ = 0;
};

}  // namespace tileloc
