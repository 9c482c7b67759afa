#pragma once
// Reading ROS 1 bags (format 2.0, as rosbag record writes them) through librosbag_storage:
// messages are read one at a time from their chunks (one decompressed chunk is held at a time),
// so a bag of any size replays in constant memory apart from the bag's index. The interface uses
// standard types only: its implementation (bag_reader_ros.cpp) is the one C++17 unit that sees
// ROS's headers, and without them (TILELOC_ROSBAG=OFF) every call throws UnavailableError saying
// how to enable bag support.
//
// Errors: a file that cannot be opened -> IoError; not a bag, an unindexed (cut-off) bag, a
// chunk that does not decompress, a message that does not deserialize -> InputError naming the
// bag, and the topic and message number where there is one.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tileloc/io/ros_bag.hpp"

namespace tileloc {

struct BagTopic {
  std::string topic, type;  // "/camera/image_raw", "sensor_msgs/Image"
  long messages = 0;
};

// A sensor_msgs/Image or sensor_msgs/CompressedImage message.
struct BagImage {
  long index = 0;          // 0-based number of the message on its topic
  double stamp = 0;        // header.stamp, s
  double receive = 0;      // the bag's receive time, s
  bool compressed = false;
  std::string encoding;    // Image: "mono8", "bayer_rggb8", ...; CompressedImage: its format
  std::uint32_t height = 0, width = 0, step = 0;  // Image only
  std::vector<std::uint8_t> data;
};

// A nav_msgs/Odometry message (the pose part).
struct BagOdometry {
  long index = 0;
  double stamp = 0, receive = 0;
  double x = 0, y = 0, z = 0;
  double qx = 0, qy = 0, qz = 0, qw = 1;
};

class BagReader {
 public:
  // Opens the bag for reading (its index only). Throws as above.
  explicit BagReader(const std::string& path);
  ~BagReader();
  BagReader(const BagReader&) = delete;
  BagReader& operator=(const BagReader&) = delete;

  const std::string& path() const { return path_; }
  // Every topic with its message type and count, sorted by topic.
  std::vector<BagTopic> topics() const;

  // Starts reading the messages of one topic in receive-time order (the topic must exist).
  void select(const std::string& topic);
  // The next message of the selected topic; false at the end. The topic's type decides which
  // one applies: next_image on a topic of another type throws InputError naming the type.
  bool next_image(BagImage& m);
  bool next_odometry(BagOdometry& m);

 private:
  struct Impl;
  std::string path_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tileloc
