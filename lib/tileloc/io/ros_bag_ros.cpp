// C++17 unit (see cmake/TilelocRosbag.cmake): ROS 1's message headers do not compile as C++20.
#include "tileloc/io/ros_bag.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "tileloc/core/errors.hpp"

#if TILELOC_HAVE_ROSBAG
#include <console_bridge/console.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#endif

namespace tileloc {
namespace fs = std::filesystem;

RosStamp to_ros_stamp(double t, const std::string& what) {
  if (!std::isfinite(t) || t < 0 || t >= 4294967296.0)
    throw InputError(what + ": time " + std::to_string(t) + " s cannot be a ROS time (unsigned seconds)");
  const long long ns = std::llround(t * 1e9);
  RosStamp s;
  s.sec = static_cast<std::uint32_t>(ns / 1000000000LL);
  s.nsec = static_cast<std::uint32_t>(ns % 1000000000LL);
  return s;
}

#if TILELOC_HAVE_ROSBAG

bool bag_support_built() { return true; }
std::string bag_support_missing() { return ""; }

struct OdometryBagWriter::Impl {
  fs::path final_path, temp_path;
  std::string topic, frame_id, child_frame_id;
  rosbag::Bag bag;
  bool open = false, committed = false;
};

OdometryBagWriter::OdometryBagWriter(const std::string& path, std::string topic, std::string frame_id,
                                     std::string child_frame_id)
    : impl_(std::make_unique<Impl>()) {
  // rosbag reports through console_bridge as well as by exceptions: the exception is the message
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  impl_->final_path = path;
  impl_->temp_path = fs::path(path).concat(".tmp");
  impl_->topic = std::move(topic);
  impl_->frame_id = std::move(frame_id);
  impl_->child_frame_id = std::move(child_frame_id);
  try {
    impl_->bag.open(impl_->temp_path.string(), rosbag::bagmode::Write);
  } catch (const std::exception& e) {
    throw IoError(path + ": cannot create the bag: " + e.what());
  }
  impl_->open = true;
}

OdometryBagWriter::~OdometryBagWriter() {
  if (!impl_ || impl_->committed) return;
  try {
    if (impl_->open) impl_->bag.close();
  } catch (...) {
  }
  std::error_code ec;
  fs::remove(impl_->temp_path, ec);
}

void OdometryBagWriter::write(const BagPose& p) {
  const RosStamp s = to_ros_stamp(p.stamp, impl_->final_path.string());
  nav_msgs::Odometry m;
  m.header.seq = static_cast<std::uint32_t>(count_);
  m.header.stamp = ros::Time(s.sec, s.nsec);
  m.header.frame_id = impl_->frame_id;
  m.child_frame_id = impl_->child_frame_id;
  m.pose.pose.position.x = p.x;
  m.pose.pose.position.y = p.y;
  m.pose.pose.orientation.z = std::sin(0.5 * p.yaw);
  m.pose.pose.orientation.w = std::cos(0.5 * p.yaw);
  // The 6x6 is over (x, y, z, rotation about x, y, z): x, y and yaw are rows/columns 0, 1, 5. The
  // pose is planar, so z, roll and pitch are exactly 0 and their rows and columns stay 0.
  const int axis[3] = {0, 1, 5};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m.pose.covariance[std::size_t(6 * axis[i] + axis[j])] = p.cov[3 * i + j];
  m.twist.covariance[0] = -1;  // no velocity estimate (the sensor_msgs convention for "not given")
  try {
    impl_->bag.write(impl_->topic, m.header.stamp, m);
  } catch (const std::exception& e) {
    throw IoError(impl_->final_path.string() + ": write failed: " + e.what());
  }
  ++count_;
}

void OdometryBagWriter::commit() {
  try {
    impl_->bag.close();
    impl_->open = false;
  } catch (const std::exception& e) {
    throw IoError(impl_->final_path.string() + ": write failed: " + e.what());
  }
  std::error_code ec;
  fs::rename(impl_->temp_path, impl_->final_path, ec);
  if (ec) throw IoError(impl_->final_path.string() + ": cannot rename the finished bag into place: " + ec.message());
  impl_->committed = true;
}

#else  // built without ROS bag support

bool bag_support_built() { return false; }
std::string bag_support_missing() {
  return "this tileloc was built without ROS bag support: apt-get install -y librosbag-storage-dev "
         "libsensor-msgs-dev libnav-msgs-dev, then reconfigure (cmake -DTILELOC_ROSBAG=ON) and rebuild";
}

struct OdometryBagWriter::Impl {};
OdometryBagWriter::OdometryBagWriter(const std::string&, std::string, std::string, std::string) {
  throw UnavailableError(bag_support_missing());
}
OdometryBagWriter::~OdometryBagWriter() = default;
void OdometryBagWriter::write(const BagPose&) { throw UnavailableError(bag_support_missing()); }
void OdometryBagWriter::commit() { throw UnavailableError(bag_support_missing()); }

#endif

}  // namespace tileloc
