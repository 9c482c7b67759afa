#pragma once
// ROS bags as recorded runs (tilecap --replay RUN.bag): the frames of one image topic as a frame
// source, the odometry of one nav_msgs/Odometry topic as odometry records, and a listing of the
// bag's topics. Frame t = the message's header.stamp, t_host = the bag's receive time, frame
// number = the message's 0-based number on its topic.
//
// Image encodings: mono8 and 8UC1 (gray8, or raw with --sensor bayer-rggb), bayer_rggb8 (raw
// bayer_rggb8), the other 8-bit Bayer patterns (converted to gray by the direct method, which
// weighs R, G and B the same whatever the pattern), rgb8, bgr8, rgba8, bgra8 (converted to gray);
// sensor_msgs/CompressedImage in any format OpenCV decodes (PNG, JPEG; raw bayer_rggb8 when the
// format says "bayer_rggb8; ..." and the image has one channel). Anything else: InputError naming
// the bag, topic, message and encoding.
#include <memory>
#include <string>
#include <vector>

#include "tileloc/capture/bag_reader.hpp"
#include "tileloc/capture/capture.hpp"

namespace tileloc {

// True for a path ending in ".bag".
bool is_bag_path(const std::string& path);

// The topic to read: `wanted` when given (UsageError when the bag has no such topic, or it is of
// another type, listing the bag's topics of the right types); else the one topic of one of
// `types` (InputError when there is none, UsageError naming them when there are several; `flag`
// is the option that chooses).
std::string choose_bag_topic(const std::string& bag, const std::vector<BagTopic>& topics,
                             const std::vector<std::string>& types, const std::string& wanted,
                             const std::string& flag);

// Converts one image message into a frame's image and pixel format (see above). Throws InputError.
void decode_bag_image(BagImage& m, SensorKind sensor, const std::string& where, cv::Mat& image, PixelFormat& pixel);

class BagReplaySource : public FrameSource {
 public:
  BagReplaySource(ReplayOptions o, SensorKind sensor);
  ~BagReplaySource() override;
  void open() override;
  bool next(Frame& f) override;
  void close() override { reader_.reset(); }
  std::string describe() const override;

 private:
  ReplayOptions o_;
  SensorKind sensor_;
  std::unique_ptr<BagReader> reader_;
  std::string topic_;
  BagImage msg_;
};

// Writes the odometry of `topic` (empty: the bag's one nav_msgs/Odometry topic) as odometry
// records (t = header.stamp, x, y, theta = the yaw of the orientation) to out_path (atomic;
// "-" = stdout). Throws InputError when the stamps do not increase. Returns the samples written.
long extract_bag_odometry(const std::string& bag, const std::string& topic, const std::string& out_path);

// The bag's topics, one per line: "TOPIC<TAB>TYPE<TAB>MESSAGES".
std::string bag_listing(const std::string& bag);

}  // namespace tileloc
