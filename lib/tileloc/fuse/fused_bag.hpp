#pragma once
// Fused poses as a ROS bag (tilefuse --bag-out): one nav_msgs/Odometry message per fused record,
// stamped with the record's t, pose x, y and the yaw as a quaternion about z, and the record's 3x3
// covariance of (x, y, theta) placed in the message's 6x6 (rows/columns 0, 1 and 5), so that rviz
// and a robot's ROS stack read the trajectory as any other odometry. Written atomically.
#include <memory>
#include <string>

#include "tileloc/fuse/fusion.hpp"
#include "tileloc/io/ros_bag.hpp"

namespace tileloc {

struct FusedBagOptions {
  std::string path;
  std::string topic = "/tileloc/pose";
  std::string frame_id = "map";              // header.frame_id: the world (tile grid) frame
  std::string child_frame_id = "base_link";  // the robot frame the pose is of
};

class FusedBagOutput {
 public:
  // Throws UnavailableError when built without bag support, IoError when the bag cannot be made.
  explicit FusedBagOutput(const FusedBagOptions& o);
  void write(const FusedState& s);
  void commit();  // renames the finished bag into place
  long count() const { return writer_.count(); }

 private:
  OdometryBagWriter writer_;
};

}  // namespace tileloc
