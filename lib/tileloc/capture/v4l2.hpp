#pragma once
// V4L2/UVC cameras through OpenCV's VideoCapture with the CAP_V4L2 backend.
//
// Timestamps: t = the driver's buffer timestamp (CAP_PROP_POS_MSEC) when it reports one. UVC
// drivers stamp buffers on CLOCK_MONOTONIC; the value is moved onto CLOCK_REALTIME by the offset
// between the two clocks at dequeue (a driver stamping on CLOCK_REALTIME is recognised and kept).
// Without a driver timestamp t = t_host = CLOCK_REALTIME right after the frame was read.
#include <memory>
#include <string>
#include <vector>

#include "tileloc/capture/capture.hpp"

namespace cv {
class VideoCapture;
}

namespace tileloc {

// /dev/video* devices with their sysfs names ("/dev/video0  UVC Camera (046d:0825)").
struct V4l2DeviceInfo {
  std::string path, name;
};
std::vector<V4l2DeviceInfo> list_v4l2_devices();

// Converts a driver timestamp (seconds on an unknown clock) to CLOCK_REALTIME seconds, given
// both host clocks read at about the same moment: the clock the timestamp is nearer to wins.
double v4l2_timestamp_to_realtime(double ts, double realtime, double monotonic);

class V4l2Source : public FrameSource {
 public:
  V4l2Source(V4l2Options o, SensorKind sensor);
  ~V4l2Source() override;
  void open() override;
  bool next(Frame& f) override;
  void close() override;
  std::string describe() const override;
  bool live() const override { return true; }

 private:
  V4l2Options o_;
  SensorKind sensor_;
  std::unique_ptr<cv::VideoCapture> cap_;
  std::string desc_;
  cv::Mat buf_;
  bool warned_no_ts_ = false;
};

}  // namespace tileloc
