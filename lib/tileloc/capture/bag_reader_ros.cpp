// C++17 unit (see cmake/TilelocRosbag.cmake): ROS 1's message headers do not compile as C++20.
#include "tileloc/capture/bag_reader.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <optional>
#include <filesystem>
#include <map>
#include <system_error>

#include "tileloc/core/errors.hpp"

#if TILELOC_HAVE_ROSBAG
#include <console_bridge/console.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#endif

namespace tileloc {
namespace fs = std::filesystem;

#if TILELOC_HAVE_ROSBAG

namespace {
const char* const kImage = "sensor_msgs/Image";
const char* const kCompressed = "sensor_msgs/CompressedImage";
const char* const kOdometry = "nav_msgs/Odometry";

double seconds(const ros::Time& t) { return from_ros_stamp(t.sec, t.nsec); }

// The bag header's index_pos (where the index starts), read directly so that a bag cut short
// (whose index is gone) gets its own message; nullopt when the header is not readable.
std::optional<std::uint64_t> index_position(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[13];
  if (!in.read(magic, 13) || std::string(magic, 13) != "#ROSBAG V2.0\n") return std::nullopt;
  std::uint32_t header_len = 0;
  if (!in.read(reinterpret_cast<char*>(&header_len), 4) || header_len > 4096) return std::nullopt;
  std::string h(header_len, '\0');
  if (!in.read(h.data(), header_len)) return std::nullopt;
  for (std::size_t pos = 0; pos + 4 <= h.size();) {  // fields: uint32 length, "name=value"
    std::uint32_t n = 0;
    std::memcpy(&n, h.data() + pos, 4);
    pos += 4;
    if (n > h.size() - pos) return std::nullopt;
    const std::string field = h.substr(pos, n);
    pos += n;
    if (field.rfind("index_pos=", 0) == 0 && field.size() == 10 + 8) {
      std::uint64_t v = 0;
      std::memcpy(&v, field.data() + 10, 8);
      return v;
    }
  }
  return std::nullopt;
}
}  // namespace

struct BagReader::Impl {
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> view;
  rosbag::View::iterator it;
  std::string topic, type;
  long index = 0;
};

BagReader::BagReader(const std::string& path) : path_(path), impl_(std::make_unique<Impl>()) {
  // rosbag reports through console_bridge as well as by exceptions: the exception is the message
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw IoError(path + ": no such bag file");
  if (FILE* f = std::fopen(path.c_str(), "rb"))
    std::fclose(f);
  else
    throw IoError(path + ": cannot open for reading");
  const auto index_pos = index_position(path);
  const auto size = fs::file_size(path, ec);
  if (index_pos && !ec && *index_pos >= size)
    throw InputError(path + ": truncated: its index should start at byte " + std::to_string(*index_pos) +
                     " of a " + std::to_string(size) + "-byte file ('rosbag reindex " + path +
                     "' recovers the complete chunks)");
  try {
    impl_->bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException&) {
    throw InputError(path + ": the bag has no index (a recording cut off before it closed?): "
                            "'rosbag reindex " + path + "' repairs it");
  } catch (const std::exception& e) {
    throw InputError(path + ": not a readable ROS bag (format 2.0): " + e.what());
  }
}

BagReader::~BagReader() = default;

std::vector<BagTopic> BagReader::topics() const {
  std::map<std::string, BagTopic> by_topic;
  rosbag::View all(impl_->bag);
  for (const rosbag::ConnectionInfo* c : all.getConnections()) {
    BagTopic& t = by_topic[c->topic];
    t.topic = c->topic;
    t.type = c->datatype;
  }
  for (auto& [name, t] : by_topic) {
    rosbag::View one(impl_->bag, rosbag::TopicQuery(name));
    t.messages = long(one.size());
  }
  std::vector<BagTopic> out;
  for (auto& [name, t] : by_topic) out.push_back(t);
  return out;
}

void BagReader::select(const std::string& topic) {
  impl_->view = std::make_unique<rosbag::View>(impl_->bag, rosbag::TopicQuery(topic));
  const auto conns = impl_->view->getConnections();
  if (conns.empty()) throw InputError(path_ + ": no topic " + topic + " in the bag");
  impl_->type = conns.front()->datatype;
  for (const auto* c : conns)
    if (c->datatype != impl_->type)
      throw InputError(path_ + ": topic " + topic + " carries both " + impl_->type + " and " + c->datatype);
  impl_->topic = topic;
  impl_->index = 0;
  try {
    impl_->it = impl_->view->begin();
  } catch (const std::exception& e) {
    throw InputError(path_ + ": topic " + topic + ": message 0: " + e.what());
  }
}

namespace {
// Runs one read step, turning rosbag's and the deserializer's exceptions into InputError naming
// the message (a chunk that does not decompress, a message cut short).
template <class F>
void guarded(const std::string& path, const std::string& topic, long index, F&& f) {
  try {
    f();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path + ": topic " + topic + ": message " + std::to_string(index) + ": " + e.what());
  }
}
}  // namespace

bool BagReader::next_image(BagImage& m) {
  if (!impl_->view) throw Error(ExitCode::internal, "BagReader::next_image before select()");
  if (impl_->type != kImage && impl_->type != kCompressed)
    throw InputError(path_ + ": topic " + impl_->topic + " carries " + impl_->type + ", not images");
  bool got = false;
  guarded(path_, impl_->topic, impl_->index, [&] {
    if (impl_->it == impl_->view->end()) return;
    const rosbag::MessageInstance& mi = *impl_->it;
    m = BagImage{};
    m.index = impl_->index;
    m.receive = seconds(mi.getTime());
    if (impl_->type == kImage) {
      auto p = mi.instantiate<sensor_msgs::Image>();
      if (!p) throw std::runtime_error("message definition differs from sensor_msgs/Image");
      m.stamp = seconds(p->header.stamp);
      m.encoding = p->encoding;
      m.height = p->height;
      m.width = p->width;
      m.step = p->step;
      m.data = std::move(p->data);
    } else {
      auto p = mi.instantiate<sensor_msgs::CompressedImage>();
      if (!p) throw std::runtime_error("message definition differs from sensor_msgs/CompressedImage");
      m.compressed = true;
      m.stamp = seconds(p->header.stamp);
      m.encoding = p->format;
      m.data = std::move(p->data);
    }
    ++impl_->it;
    got = true;
  });
  if (got) ++impl_->index;
  return got;
}

bool BagReader::next_odometry(BagOdometry& m) {
  if (!impl_->view) throw Error(ExitCode::internal, "BagReader::next_odometry before select()");
  if (impl_->type != kOdometry)
    throw InputError(path_ + ": topic " + impl_->topic + " carries " + impl_->type + ", not " + kOdometry);
  bool got = false;
  guarded(path_, impl_->topic, impl_->index, [&] {
    if (impl_->it == impl_->view->end()) return;
    const rosbag::MessageInstance& mi = *impl_->it;
    auto p = mi.instantiate<nav_msgs::Odometry>();
    if (!p) throw std::runtime_error("message definition differs from nav_msgs/Odometry");
    m = BagOdometry{};
    m.index = impl_->index;
    m.receive = seconds(mi.getTime());
    m.stamp = seconds(p->header.stamp);
    const auto& q = p->pose.pose;
    m.x = q.position.x;
    m.y = q.position.y;
    m.z = q.position.z;
    m.qx = q.orientation.x;
    m.qy = q.orientation.y;
    m.qz = q.orientation.z;
    m.qw = q.orientation.w;
    ++impl_->it;
    got = true;
  });
  if (got) ++impl_->index;
  return got;
}

#else  // built without ROS bag support

struct BagReader::Impl {};
BagReader::BagReader(const std::string& path) : path_(path) {
  throw UnavailableError(path + ": " + bag_support_missing());
}
BagReader::~BagReader() = default;
std::vector<BagTopic> BagReader::topics() const { return {}; }
void BagReader::select(const std::string&) {}
bool BagReader::next_image(BagImage&) { return false; }
bool BagReader::next_odometry(BagOdometry&) { return false; }

#endif

}  // namespace tileloc
