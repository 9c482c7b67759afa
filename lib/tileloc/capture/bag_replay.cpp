#include "tileloc/capture/bag_replay.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/signals.hpp"
#include "tileloc/io/odometry.hpp"

namespace tileloc {

namespace {
const std::vector<std::string> kImageTypes = {"sensor_msgs/Image", "sensor_msgs/CompressedImage"};
const std::vector<std::string> kOdometryTypes = {"nav_msgs/Odometry"};

bool one_of(const std::string& s, const std::vector<std::string>& v) {
  return std::find(v.begin(), v.end(), s) != v.end();
}
std::string join_topics(const std::vector<BagTopic>& topics, const std::vector<std::string>& types) {
  std::string s;
  for (const auto& t : topics)
    if (types.empty() || one_of(t.type, types)) s += (s.empty() ? "" : ", ") + t.topic + " (" + t.type + ")";
  return s.empty() ? "none" : s;
}
}  // namespace

bool is_bag_path(const std::string& path) {
  if (path.size() < 4) return false;
  std::string e = path.substr(path.size() - 4);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e == ".bag";
}

std::string choose_bag_topic(const std::string& bag, const std::vector<BagTopic>& topics,
                             const std::vector<std::string>& types, const std::string& wanted,
                             const std::string& flag) {
  const std::string kinds = types == kOdometryTypes ? "odometry" : "image";
  if (!wanted.empty()) {
    for (const auto& t : topics) {
      if (t.topic != wanted) continue;
      if (!one_of(t.type, types))
        throw UsageError(flag + " " + wanted + ": " + bag + " has it as " + t.type + "; its " + kinds +
                         " topics: " + join_topics(topics, types));
      return wanted;
    }
    throw UsageError(flag + " " + wanted + ": no such topic in " + bag + "; its " + kinds +
                     " topics: " + join_topics(topics, types));
  }
  std::vector<std::string> found;
  for (const auto& t : topics)
    if (one_of(t.type, types)) found.push_back(t.topic);
  if (found.empty())
    throw InputError(bag + ": no " + kinds + " topic (" + types.front() + (types.size() > 1 ? ", ..." : "") +
                     "); its topics: " + join_topics(topics, {}));
  if (found.size() > 1)
    throw UsageError(bag + " has several " + kinds + " topics (" + join_topics(topics, types) +
                     "): choose one with " + flag);
  return found.front();
}

namespace {
cv::Mat wrap_raw(BagImage& m, int type, const std::string& where) {
  const int ch = CV_MAT_CN(type);
  if (m.width == 0 || m.height == 0 || m.width > 1u << 15 || m.height > 1u << 15)
    throw InputError(where + ": image size " + std::to_string(m.width) + "x" + std::to_string(m.height));
  const std::size_t row = std::size_t(m.width) * std::size_t(ch);
  if (m.step < row || m.data.size() < std::size_t(m.step) * (m.height - 1) + row)
    throw InputError(where + ": " + std::to_string(m.data.size()) + " data bytes with step " +
                     std::to_string(m.step) + " do not hold a " + std::to_string(m.width) + "x" +
                     std::to_string(m.height) + " " + m.encoding + " image");
  return cv::Mat(int(m.height), int(m.width), type, m.data.data(), m.step);
}
}  // namespace

void decode_bag_image(BagImage& m, SensorKind sensor, const std::string& where, cv::Mat& image, PixelFormat& pixel) {
  const std::string& e = m.encoding;
  pixel = PixelFormat::gray8;
  if (m.compressed) {
    cv::Mat d = cv::imdecode(cv::Mat(1, int(m.data.size()), CV_8UC1, m.data.data()), cv::IMREAD_UNCHANGED);
    if (d.empty()) throw InputError(where + ": compressed image (format \"" + e + "\") does not decode");
    if (d.depth() != CV_8U) throw InputError(where + ": compressed image (format \"" + e + "\") is not 8-bit");
    if (d.channels() == 3) cv::cvtColor(d, image, cv::COLOR_BGR2GRAY);
    else if (d.channels() == 4) cv::cvtColor(d, image, cv::COLOR_BGRA2GRAY);
    else {
      image = d;
      pixel = e.rfind("bayer_rggb8", 0) == 0 ? PixelFormat::bayer_rggb8 : sensor_pixel(sensor, PixelFormat::gray8);
    }
    return;
  }
  if (e == "mono8" || e == "8UC1") {
    image = wrap_raw(m, CV_8UC1, where).clone();
    pixel = sensor_pixel(sensor, PixelFormat::gray8);
  } else if (e == "bayer_rggb8") {
    image = wrap_raw(m, CV_8UC1, where).clone();
    pixel = PixelFormat::bayer_rggb8;
  } else if (e == "bayer_bggr8" || e == "bayer_gbrg8" || e == "bayer_grbg8") {
    image = bayer_rggb_to_gray(wrap_raw(m, CV_8UC1, where), BayerMethod::direct);
  } else if (e == "rgb8" || e == "bgr8") {
    cv::cvtColor(wrap_raw(m, CV_8UC3, where), image, e == "rgb8" ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
  } else if (e == "rgba8" || e == "bgra8") {
    cv::cvtColor(wrap_raw(m, CV_8UC4, where), image, e == "rgba8" ? cv::COLOR_RGBA2GRAY : cv::COLOR_BGRA2GRAY);
  } else {
    throw InputError(where + ": encoding \"" + e +
                     "\" is not supported (mono8, 8UC1, bayer_*8, rgb8, bgr8, rgba8, bgra8, or a CompressedImage)");
  }
}

BagReplaySource::BagReplaySource(ReplayOptions o, SensorKind sensor) : o_(std::move(o)), sensor_(sensor) {}
BagReplaySource::~BagReplaySource() = default;

void BagReplaySource::open() {
  if (o_.loop) throw UsageError("--loop does not apply to bags");
  reader_ = std::make_unique<BagReader>(o_.path);
  topic_ = choose_bag_topic(o_.path, reader_->topics(), kImageTypes, o_.image_topic, "--image-topic");
  reader_->select(topic_);
}

bool BagReplaySource::next(Frame& f) {
  if (!reader_) throw Error(ExitCode::internal, "bag replay: next() before open()");
  if (stop_requested()) return false;
  if (!reader_->next_image(msg_)) return false;
  f = Frame{};
  decode_bag_image(msg_, sensor_, o_.path + ": topic " + topic_ + ": message " + std::to_string(msg_.index), f.image,
                   f.pixel);
  f.t = msg_.stamp;
  f.t_host = msg_.receive;
  f.number = msg_.index;
  return true;
}

std::string BagReplaySource::describe() const { return "ROS bag " + o_.path + ", topic " + topic_; }

long extract_bag_odometry(const std::string& bag, const std::string& topic, const std::string& out_path) {
  BagReader r(bag);
  const std::string t = choose_bag_topic(bag, r.topics(), kOdometryTypes, topic, "--odom-topic");
  r.select(t);
  RecordOutput out(out_path);
  BagOdometry m;
  std::optional<double> last;
  long n = 0;
  while (r.next_odometry(m)) {
    const std::string where = bag + ": topic " + t + ": message " + std::to_string(m.index);
    if (last && !(m.stamp > *last))
      throw InputError(where + ": header.stamp " + std::to_string(m.stamp) + " is not after the previous " +
                       std::to_string(*last) + " (odometry must be in time order)");
    last = m.stamp;
    OdomSample s;
    s.t = m.stamp;
    s.pose.x = m.x;
    s.pose.y = m.y;
    s.pose.theta = std::atan2(2 * (m.qw * m.qz + m.qx * m.qy), 1 - 2 * (m.qy * m.qy + m.qz * m.qz));
    if (!std::isfinite(s.pose.x) || !std::isfinite(s.pose.y) || !std::isfinite(s.pose.theta))
      throw InputError(where + ": pose is not finite");
    out.write(odometry_record(s));
    ++n;
  }
  out.commit();
  log_verbose(bag + ": " + std::to_string(n) + " odometry samples from " + t);
  return n;
}

std::string bag_listing(const std::string& bag) {
  BagReader r(bag);
  std::string s;
  for (const auto& t : r.topics()) s += t.topic + '\t' + t.type + '\t' + std::to_string(t.messages) + '\n';
  return s;
}

}  // namespace tileloc
