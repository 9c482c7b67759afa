#pragma once
// IEEE-1394 (IIDC) cameras through libdc1394 2.2 (the thesis's Point Grey Firefly MV).
//
// Resources: open() allocates an ISO channel and bandwidth (dc1394_capture_setup with
// DC1394_CAPTURE_FLAGS_DEFAULT) and starts transmission; close() - also run by the destructor,
// so on every exit path including exceptions and SIGINT/SIGTERM (the loop sees the stop flag,
// unwinds, and the destructor runs) - switches transmission off, stops capture, and calls
// dc1394_iso_release_all, so the next run does not find the bus "busy".
//
// Timestamps: t = frame->timestamp * 1e-6. libdc1394 (Linux juju backend) computes it at dequeue
// from the IEEE-1394 cycle timer: the host's CLOCK_REALTIME (microseconds of Unix time) read
// together with the bus time, minus the bus time elapsed since the frame's first packet, i.e.
// the Unix time at which the camera started sending the frame (just after the exposure ended).
// t_host = CLOCK_REALTIME right after dequeue. A backend that leaves the timestamp at 0 gives
// t = t_host.
#include <cstdint>
#include <string>
#include <vector>

#include "tileloc/capture/capture.hpp"

struct __dc1394_t;
struct __dc1394_camera;

namespace tileloc {

struct Dc1394CameraInfo {
  unsigned long long guid = 0;
  int unit = 0;
  std::string vendor, model;
};

// Enumerates the cameras on the bus. Throws UnavailableError (exit 5) when libdc1394 cannot
// start (no FireWire platform); returns an empty list when the bus has no camera.
std::vector<Dc1394CameraInfo> list_dc1394_cameras();

// Why no camera is visible, for messages: looks at /dev/fw* (absent: no controller or the
// firewire-ohci module is not loaded; present but not read/writable: the udev rule/group fix).
std::string firewire_diagnosis();

// A parsed --mode: a standard IIDC mode or Format7.
struct Dc1394Mode {
  int video_mode = 0;  // dc1394video_mode_t
  bool format7 = false;
  int coding = 0;      // dc1394color_coding_t for Format7
  int width = 0, height = 0;
};
// "640x480_mono8" (also 160x120 ... 1600x1200 _mono8), "format7_0" (raw8), "format7_0_raw8",
// "format7_0_mono8". Throws UsageError listing the accepted names.
Dc1394Mode parse_dc1394_mode(const std::string& s);
// Nearest IIDC frame rate to fps (1.875, 3.75, 7.5, 15, 30, 60, 120, 240); throws UsageError
// when fps is not positive or far (> 10%) from all of them.
int dc1394_framerate_for(double fps);
double dc1394_framerate_value(int framerate);
// 100, 200, 400, 800, 1600, 3200 -> dc1394speed_t; throws UsageError.
int dc1394_iso_speed_for(int mbps);

// A feature setting: --shutter/--gain/--exposure values.
struct FeatureSetting {
  enum Kind { keep, automatic, raw, absolute } kind = automatic;
  unsigned raw_value = 0;
  double abs_value = 0;  // shutter: seconds; gain: dB; exposure: EV
};
// "auto", "keep", an integer register value ("400"), or a physical value with unit
// (shutter: a duration "10ms"; gain: "6dB"; exposure: "0.5EV"). Throws UsageError.
FeatureSetting parse_feature_setting(const std::string& feature, const std::string& s);

class Dc1394Source : public FrameSource {
 public:
  Dc1394Source(Dc1394Options o, SensorKind sensor);
  ~Dc1394Source() override;
  void open() override;
  bool next(Frame& f) override;
  void close() override;
  std::string describe() const override;
  long dropped() const override { return dropped_; }
  bool live() const override { return true; }

 private:
  void apply_feature(int feature, const std::string& name, const FeatureSetting& s);

  Dc1394Options o_;
  SensorKind sensor_;
  Dc1394Mode mode_;
  PixelFormat pixel_ = PixelFormat::gray8;
  __dc1394_t* d_ = nullptr;
  __dc1394_camera* cam_ = nullptr;
  bool capturing_ = false, transmitting_ = false;
  long dropped_ = 0;
  std::string desc_ = "dc1394 camera";
};

}  // namespace tileloc
