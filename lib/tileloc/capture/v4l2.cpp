#include "tileloc/capture/v4l2.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <system_error>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/signals.hpp"

namespace tileloc {
namespace fs = std::filesystem;

std::vector<V4l2DeviceInfo> list_v4l2_devices() {
  std::vector<V4l2DeviceInfo> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev", ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 5 && n.compare(0, 5, "video") == 0 && std::isdigit(static_cast<unsigned char>(n[5]))) {
      V4l2DeviceInfo d;
      d.path = e.path().string();
      std::ifstream name("/sys/class/video4linux/" + n + "/name");
      std::getline(name, d.name);
      out.push_back(d);
    }
  }
  std::sort(out.begin(), out.end(), [](const V4l2DeviceInfo& a, const V4l2DeviceInfo& b) {
    return a.path.size() != b.path.size() ? a.path.size() < b.path.size() : a.path < b.path;
  });
  return out;
}

double v4l2_timestamp_to_realtime(double ts, double realtime, double monotonic) {
  if (std::abs(ts - realtime) < std::abs(ts - monotonic)) return ts;
  return ts + (realtime - monotonic);
}

V4l2Source::V4l2Source(V4l2Options o, SensorKind sensor) : o_(std::move(o)), sensor_(sensor) {
  if (o_.device.empty()) throw UsageError("--device: empty");
  if (o_.width <= 0 || o_.height <= 0) throw UsageError("--width/--height must be positive");
  if (!(o_.fps > 0)) throw UsageError("--fps must be positive");
}

V4l2Source::~V4l2Source() { close(); }

std::string V4l2Source::describe() const { return desc_.empty() ? "V4L2 device " + o_.device : desc_; }

void V4l2Source::open() {
  close();
  cap_ = std::make_unique<cv::VideoCapture>();
  const bool is_index = o_.device.find_first_not_of("0123456789") == std::string::npos;
  std::string path = is_index ? "/dev/video" + o_.device : o_.device;
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw UnavailableError("no V4L2 device " + path + " (tilecap --list shows the cameras; is the camera plugged in?)");
  bool ok = is_index ? cap_->open(std::stoi(o_.device), cv::CAP_V4L2) : cap_->open(o_.device, cv::CAP_V4L2);
  if (!ok || !cap_->isOpened())
    throw UnavailableError("cannot open V4L2 device " + path +
                           " (busy in another program, or no permission: add your user to group 'video')");
  cap_->set(cv::CAP_PROP_FRAME_WIDTH, o_.width);
  cap_->set(cv::CAP_PROP_FRAME_HEIGHT, o_.height);
  cap_->set(cv::CAP_PROP_FPS, o_.fps);
  desc_ = "V4L2 device " + path;
  warned_no_ts_ = false;
  log_verbose("capturing from " + desc_ + " at " + std::to_string(int(cap_->get(cv::CAP_PROP_FRAME_WIDTH))) + "x" +
              std::to_string(int(cap_->get(cv::CAP_PROP_FRAME_HEIGHT))));
}

bool V4l2Source::next(Frame& f) {
  if (!cap_) throw Error(ExitCode::internal, "v4l2: next() before open()");
  if (stop_requested()) return false;
  if (!cap_->read(buf_) || buf_.empty()) {
    if (stop_requested()) return false;
    throw UnavailableError(desc_ + ": no frame (camera unplugged or stopped streaming)");
  }
  const double t_host = realtime_now();
  const double mono = monotonic_now();
  f = Frame{};
  if (buf_.channels() == 3)
    cv::cvtColor(buf_, f.image, cv::COLOR_BGR2GRAY);
  else if (buf_.channels() == 4)
    cv::cvtColor(buf_, f.image, cv::COLOR_BGRA2GRAY);
  else
    buf_.copyTo(f.image);
  if (f.image.depth() != CV_8U) f.image.convertTo(f.image, CV_8U, 1.0 / 256);
  f.pixel = sensor_pixel(sensor_, PixelFormat::gray8);
  f.t_host = t_host;
  const double ms = cap_->get(cv::CAP_PROP_POS_MSEC);
  if (std::isfinite(ms) && ms > 0) {
    f.t = v4l2_timestamp_to_realtime(ms * 1e-3, t_host, mono);
  } else {
    if (!warned_no_ts_) log_verbose(desc_ + ": the driver gives no timestamp; t = host receive time");
    warned_no_ts_ = true;
    f.t = t_host;
  }
  return true;
}

void V4l2Source::close() {
  if (cap_) cap_->release();
  cap_.reset();
}

}  // namespace tileloc
