#include "tileloc/capture/dc1394.hpp"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <dc1394/dc1394.h>

#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/signals.hpp"
#include "tileloc/core/units.hpp"

namespace tileloc {
namespace fs = std::filesystem;

namespace {

std::string fmt_num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

struct NamedMode {
  const char* name;
  dc1394video_mode_t mode;
  int w, h;
};
constexpr NamedMode kModes[] = {
    {"640x480_mono8", DC1394_VIDEO_MODE_640x480_MONO8, 640, 480},
    {"800x600_mono8", DC1394_VIDEO_MODE_800x600_MONO8, 800, 600},
    {"1024x768_mono8", DC1394_VIDEO_MODE_1024x768_MONO8, 1024, 768},
    {"1280x960_mono8", DC1394_VIDEO_MODE_1280x960_MONO8, 1280, 960},
    {"1600x1200_mono8", DC1394_VIDEO_MODE_1600x1200_MONO8, 1600, 1200},
};

constexpr double kRates[] = {1.875, 3.75, 7.5, 15, 30, 60, 120, 240};

std::string hex_guid(unsigned long long g) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%016llx", g);
  return buf;
}

std::string err_str(dc1394error_t e) {
  const char* s = dc1394_error_get_string(e);
  return s ? s : "unknown libdc1394 error";
}

// libdc1394 prints its own errors to stderr; route them to --verbose so that the user sees one
// clear message from tilecap instead.
void dc_log(dc1394log_t type, const char* msg, void*) {
  std::string m = msg ? msg : "";
  while (!m.empty() && (m.back() == '\n' || m.back() == '\r')) m.pop_back();
  log_verbose(std::string("libdc1394 ") + (type == DC1394_LOG_ERROR ? "error" : "warning") + ": " + m);
}

void quiet_libdc1394() {
  static bool done = false;
  if (done) return;
  done = true;
  dc1394_log_register_handler(DC1394_LOG_ERROR, dc_log, nullptr);
  dc1394_log_register_handler(DC1394_LOG_WARNING, dc_log, nullptr);
}

dc1394_t* new_context() {
  quiet_libdc1394();
  dc1394_t* d = dc1394_new();
  if (!d)
    throw UnavailableError("libdc1394 cannot start: no usable IEEE-1394 (FireWire) platform; " +
                           firewire_diagnosis());
  return d;
}

struct ListGuard {
  dc1394camera_list_t* l = nullptr;
  ~ListGuard() {
    if (l) dc1394_camera_free_list(l);
  }
};

struct ContextGuard {
  dc1394_t* d = nullptr;
  ~ContextGuard() {
    if (d) dc1394_free(d);
  }
};

}  // namespace

std::string firewire_diagnosis() {
  std::vector<std::string> nodes, denied;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev", ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 2 && n.compare(0, 2, "fw") == 0 && std::isdigit(static_cast<unsigned char>(n[2]))) {
      nodes.push_back(e.path().string());
      if (::access(e.path().c_str(), R_OK | W_OK) != 0) denied.push_back(e.path().string());
    }
  }
  if (nodes.empty())
    return "there are no /dev/fw* device nodes: no IEEE-1394 controller, or its kernel driver is not loaded "
           "(modprobe firewire-ohci)";
  if (!denied.empty()) {
    std::string list;
    for (const auto& d : denied) list += (list.empty() ? "" : ", ") + d;
    return "no read/write access to " + list +
           ": add your user to the group owning them (ls -l /dev/fw*; usually: adduser $USER video, then log "
           "in again), or install a udev rule for IIDC cameras, e.g. /etc/udev/rules.d/50-iidc.rules with "
           "SUBSYSTEM==\"firewire\", ATTR{units}==\"*0x00a02d:0x00010*\", GROUP=\"video\", MODE=\"0660\"";
  }
  return "the bus has no IIDC camera: check the cable, the camera's power (6-pin port or powered hub) and "
         "dmesg";
}

std::vector<Dc1394CameraInfo> list_dc1394_cameras() {
  ContextGuard ctx{new_context()};
  ListGuard list;
  const dc1394error_t e = dc1394_camera_enumerate(ctx.d, &list.l);
  if (e != DC1394_SUCCESS)
    throw UnavailableError("cannot enumerate IEEE-1394 cameras (" + err_str(e) + "); " + firewire_diagnosis());
  std::vector<Dc1394CameraInfo> out;
  for (uint32_t i = 0; list.l && i < list.l->num; ++i) {
    Dc1394CameraInfo info;
    info.guid = list.l->ids[i].guid;
    info.unit = list.l->ids[i].unit;
    if (dc1394camera_t* c = dc1394_camera_new_unit(ctx.d, info.guid, info.unit)) {
      info.vendor = c->vendor ? c->vendor : "";
      info.model = c->model ? c->model : "";
      dc1394_camera_free(c);
    } else {
      info.model = "(cannot open: " + firewire_diagnosis() + ")";
    }
    out.push_back(info);
  }
  return out;
}

Dc1394Mode parse_dc1394_mode(const std::string& s) {
  for (const auto& m : kModes)
    if (s == m.name) return Dc1394Mode{int(m.mode), false, int(DC1394_COLOR_CODING_MONO8), m.w, m.h};
  if (s.size() >= 9 && s.compare(0, 8, "format7_") == 0 && s[8] >= '0' && s[8] <= '7') {
    const std::string rest = s.substr(9);
    Dc1394Mode m;
    m.video_mode = int(DC1394_VIDEO_MODE_FORMAT7_0) + (s[8] - '0');
    m.format7 = true;
    if (rest.empty() || rest == "_raw8")
      m.coding = int(DC1394_COLOR_CODING_RAW8);
    else if (rest == "_mono8")
      m.coding = int(DC1394_COLOR_CODING_MONO8);
    else
      m = Dc1394Mode{};
    if (m.video_mode) return m;
  }
  std::string names;
  for (const auto& m : kModes) names += std::string(m.name) + ", ";
  throw UsageError("--mode: unknown video mode '" + s + "' (accepted: " + names +
                   "format7_N, format7_N_raw8, format7_N_mono8 with N = 0..7)");
}

int dc1394_framerate_for(double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) throw UsageError("--fps must be positive");
  int best = 0;
  for (int i = 1; i < 8; ++i)
    if (std::abs(std::log(fps / kRates[i])) < std::abs(std::log(fps / kRates[best]))) best = i;
  if (std::abs(std::log(fps / kRates[best])) > std::log(1.1))
    throw UsageError("--fps " + fmt_num(fps) +
                     ": IIDC cameras run at 1.875, 3.75, 7.5, 15, 30, 60, 120 or 240 fps (other rates need a "
                     "format7 mode)");
  return int(DC1394_FRAMERATE_1_875) + best;
}

double dc1394_framerate_value(int framerate) {
  const int i = framerate - int(DC1394_FRAMERATE_1_875);
  if (i < 0 || i >= 8) return 0;
  return kRates[i];
}

int dc1394_iso_speed_for(int mbps) {
  switch (mbps) {
    case 100: return DC1394_ISO_SPEED_100;
    case 200: return DC1394_ISO_SPEED_200;
    case 400: return DC1394_ISO_SPEED_400;
    case 800: return DC1394_ISO_SPEED_800;
    case 1600: return DC1394_ISO_SPEED_1600;
    case 3200: return DC1394_ISO_SPEED_3200;
    default: break;
  }
  throw UsageError("--iso-speed " + std::to_string(mbps) + ": expected 100, 200, 400, 800, 1600 or 3200 (Mb/s)");
}

FeatureSetting parse_feature_setting(const std::string& feature, const std::string& s) {
  FeatureSetting f;
  if (s == "auto") return f;
  if (s == "keep") {
    f.kind = FeatureSetting::keep;
    return f;
  }
  const auto bad = [&](const std::string& why) {
    return UsageError("--" + feature + " '" + s + "': " + why);
  };
  if (!s.empty() && s.find_first_not_of("0123456789") == std::string::npos) {
    f.kind = FeatureSetting::raw;
    try {
      const unsigned long v = std::stoul(s);
      if (v > 0xfffu) throw bad("register values are 0..4095");
      f.raw_value = unsigned(v);
    } catch (const std::out_of_range&) {
      throw bad("register values are 0..4095");
    }
    return f;
  }
  f.kind = FeatureSetting::absolute;
  const auto number_with = [&](const std::string& unit) {
    if (s.size() <= unit.size() || s.compare(s.size() - unit.size(), unit.size(), unit) != 0)
      throw bad("expected auto, keep, a register value or a value in " + unit);
    const std::string num = s.substr(0, s.size() - unit.size());
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(num, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != num.size() || !std::isfinite(v)) throw bad("not a number");
    return v;
  };
  if (feature == "shutter") {
    f.abs_value = parse_duration(s, "s");
    if (!(f.abs_value > 0)) throw bad("the shutter time must be positive");
  } else if (feature == "gain") {
    f.abs_value = number_with("dB");
  } else {
    f.abs_value = number_with("EV");
  }
  return f;
}

// ---- the source -----------------------------------------------------------------------------

Dc1394Source::Dc1394Source(Dc1394Options o, SensorKind sensor) : o_(std::move(o)), sensor_(sensor) {
  // Validate everything that can be checked without a camera, so that usage errors come first.
  mode_ = parse_dc1394_mode(o_.mode);
  if (!mode_.format7) dc1394_framerate_for(o_.fps);
  dc1394_iso_speed_for(o_.iso_speed);
  parse_feature_setting("shutter", o_.shutter);
  parse_feature_setting("gain", o_.gain);
  parse_feature_setting("exposure", o_.exposure);
  if (o_.dma_buffers < 2 || o_.dma_buffers > 64) throw UsageError("--dma-buffers: expected 2..64");
  if (o_.camera_index < 0) throw UsageError("--camera-index must be 0 or more");
  if (!(o_.timeout > 0)) throw UsageError("--timeout must be positive");
}

Dc1394Source::~Dc1394Source() { close(); }

std::string Dc1394Source::describe() const { return desc_; }

void Dc1394Source::apply_feature(int feature_id, const std::string& name, const FeatureSetting& s) {
  if (s.kind == FeatureSetting::keep) return;
  const auto feat = dc1394feature_t(feature_id);
  dc1394bool_t present = DC1394_FALSE;
  if (dc1394_feature_is_present(cam_, feat, &present) != DC1394_SUCCESS || !present) {
    if (s.kind != FeatureSetting::automatic) throw UnavailableError(desc_ + " has no " + name + " control");
    return;
  }
  dc1394error_t e = DC1394_SUCCESS;
  dc1394_feature_set_power(cam_, feat, DC1394_ON);
  switch (s.kind) {
    case FeatureSetting::automatic:
      e = dc1394_feature_set_mode(cam_, feat, DC1394_FEATURE_MODE_AUTO);
      if (e != DC1394_SUCCESS) {
        log_verbose(name + ": camera has no automatic mode; left as it is");
        e = DC1394_SUCCESS;
      }
      break;
    case FeatureSetting::raw: {
      uint32_t lo = 0, hi = 0;
      dc1394_feature_set_mode(cam_, feat, DC1394_FEATURE_MODE_MANUAL);
      dc1394_feature_set_absolute_control(cam_, feat, DC1394_OFF);
      if (dc1394_feature_get_boundaries(cam_, feat, &lo, &hi) == DC1394_SUCCESS &&
          (s.raw_value < lo || s.raw_value > hi))
        throw UsageError("--" + name + " " + std::to_string(s.raw_value) + ": this camera accepts " +
                         std::to_string(lo) + ".." + std::to_string(hi));
      e = dc1394_feature_set_value(cam_, feat, s.raw_value);
      break;
    }
    case FeatureSetting::absolute: {
      dc1394bool_t has_abs = DC1394_FALSE;
      dc1394_feature_has_absolute_control(cam_, feat, &has_abs);
      if (!has_abs) throw UnavailableError(desc_ + ": " + name + " takes only register values (no absolute control)");
      dc1394_feature_set_mode(cam_, feat, DC1394_FEATURE_MODE_MANUAL);
      dc1394_feature_set_absolute_control(cam_, feat, DC1394_ON);
      float lo = 0, hi = 0;
      if (dc1394_feature_get_absolute_boundaries(cam_, feat, &lo, &hi) == DC1394_SUCCESS &&
          (s.abs_value < lo || s.abs_value > hi)) {
        std::ostringstream m;
        m << "--" << name << ": " << s.abs_value << " is outside this camera's range " << lo << ".." << hi;
        throw UsageError(m.str());
      }
      e = dc1394_feature_set_absolute_value(cam_, feat, float(s.abs_value));
      break;
    }
    default: break;
  }
  if (e != DC1394_SUCCESS) throw UnavailableError(desc_ + ": cannot set " + name + ": " + err_str(e));
}

void Dc1394Source::open() {
  close();
  d_ = new_context();
  {
    ListGuard list;
    const dc1394error_t e = dc1394_camera_enumerate(d_, &list.l);
    if (e != DC1394_SUCCESS)
      throw UnavailableError("cannot enumerate IEEE-1394 cameras (" + err_str(e) + "); " + firewire_diagnosis());
    const uint32_t n = list.l ? list.l->num : 0;
    if (n == 0) throw UnavailableError("no IEEE-1394 camera found: " + firewire_diagnosis());
    uint64_t guid = 0;
    int unit = 0;
    if (o_.guid) {
      bool found = false;
      std::string seen;
      for (uint32_t i = 0; i < n; ++i) {
        seen += (seen.empty() ? "" : ", ") + hex_guid(list.l->ids[i].guid);
        if (list.l->ids[i].guid == *o_.guid) {
          guid = list.l->ids[i].guid;
          unit = list.l->ids[i].unit;
          found = true;
        }
      }
      if (!found) throw UnavailableError("no IEEE-1394 camera with GUID " + hex_guid(*o_.guid) + " (found: " + seen + ")");
    } else {
      if (o_.camera_index < 0 || uint32_t(o_.camera_index) >= n)
        throw UnavailableError("--camera-index " + std::to_string(o_.camera_index) + ": only " + std::to_string(n) +
                               " IEEE-1394 camera(s) found (tilecap --list)");
      guid = list.l->ids[o_.camera_index].guid;
      unit = list.l->ids[o_.camera_index].unit;
    }
    cam_ = dc1394_camera_new_unit(d_, guid, unit);
    if (!cam_) throw UnavailableError("cannot open IEEE-1394 camera " + hex_guid(guid) + ": " + firewire_diagnosis());
    desc_ = "dc1394 camera " + hex_guid(guid) + " (" + (cam_->vendor ? cam_->vendor : "?") + " " +
            (cam_->model ? cam_->model : "?") + ")";
  }
  // A previous run that was killed may have left the camera transmitting.
  dc1394_video_set_transmission(cam_, DC1394_OFF);
  if (o_.reset) {
    uint32_t ch = 0, bw = 0;
    if (dc1394_video_get_iso_channel(cam_, &ch) == DC1394_SUCCESS) dc1394_iso_release_channel(cam_, int(ch));
    if (dc1394_video_get_bandwidth_usage(cam_, &bw) == DC1394_SUCCESS) dc1394_iso_release_bandwidth(cam_, int(bw));
    dc1394_camera_reset(cam_);
    log_verbose("reset " + desc_ + " and released its ISO channel " + std::to_string(ch) + " and " +
                std::to_string(bw) + " bandwidth units");
  }
  dc1394error_t e;
  if (o_.iso_speed >= 800) {
    e = dc1394_video_set_operation_mode(cam_, DC1394_OPERATION_MODE_1394B);
    if (e != DC1394_SUCCESS)
      throw UnavailableError(desc_ + ": --iso-speed " + std::to_string(o_.iso_speed) +
                             " needs 1394b, which the camera or the bus does not support");
  } else {
    dc1394_video_set_operation_mode(cam_, DC1394_OPERATION_MODE_LEGACY);
  }
  e = dc1394_video_set_iso_speed(cam_, dc1394speed_t(dc1394_iso_speed_for(o_.iso_speed)));
  if (e != DC1394_SUCCESS)
    throw UnavailableError(desc_ + ": cannot set ISO speed " + std::to_string(o_.iso_speed) + ": " + err_str(e));

  dc1394video_modes_t modes{};
  if (dc1394_video_get_supported_modes(cam_, &modes) == DC1394_SUCCESS) {
    bool ok = false;
    for (uint32_t i = 0; i < modes.num; ++i) ok = ok || int(modes.modes[i]) == mode_.video_mode;
    if (!ok) {
      std::string have;
      for (uint32_t i = 0; i < modes.num; ++i) {
        const int m = int(modes.modes[i]);
        for (const auto& nm : kModes)
          if (int(nm.mode) == m) have += std::string(have.empty() ? "" : ", ") + nm.name;
        if (m >= int(DC1394_VIDEO_MODE_FORMAT7_0) && m <= int(DC1394_VIDEO_MODE_FORMAT7_7))
          have += std::string(have.empty() ? "" : ", ") + "format7_" + std::to_string(m - int(DC1394_VIDEO_MODE_FORMAT7_0));
      }
      throw UnavailableError(desc_ + " does not support --mode " + o_.mode + " (8-bit modes it has: " +
                             (have.empty() ? "none" : have) + ")");
    }
  }
  e = dc1394_video_set_mode(cam_, dc1394video_mode_t(mode_.video_mode));
  if (e != DC1394_SUCCESS) throw UnavailableError(desc_ + ": cannot set --mode " + o_.mode + ": " + err_str(e));
  if (mode_.format7) {
    uint32_t w = 0, h = 0;
    e = dc1394_format7_get_max_image_size(cam_, dc1394video_mode_t(mode_.video_mode), &w, &h);
    if (e == DC1394_SUCCESS)
      e = dc1394_format7_set_roi(cam_, dc1394video_mode_t(mode_.video_mode), dc1394color_coding_t(mode_.coding),
                                 DC1394_USE_MAX_AVAIL, 0, 0, int(w), int(h));
    if (e != DC1394_SUCCESS) throw UnavailableError(desc_ + ": cannot set up --mode " + o_.mode + ": " + err_str(e));
    mode_.width = int(w);
    mode_.height = int(h);
    dc1394bool_t has_rate = DC1394_FALSE;
    if (dc1394_feature_is_present(cam_, DC1394_FEATURE_FRAME_RATE, &has_rate) == DC1394_SUCCESS && has_rate) {
      dc1394_feature_set_mode(cam_, DC1394_FEATURE_FRAME_RATE, DC1394_FEATURE_MODE_MANUAL);
      dc1394_feature_set_absolute_control(cam_, DC1394_FEATURE_FRAME_RATE, DC1394_ON);
      if (dc1394_feature_set_absolute_value(cam_, DC1394_FEATURE_FRAME_RATE, float(o_.fps)) != DC1394_SUCCESS)
        log_warn(desc_ + ": cannot set the format7 frame rate to " + fmt_num(o_.fps) + " fps");
    }
  } else {
    const int rate = dc1394_framerate_for(o_.fps);
    dc1394framerates_t rates{};
    if (dc1394_video_get_supported_framerates(cam_, dc1394video_mode_t(mode_.video_mode), &rates) == DC1394_SUCCESS) {
      bool ok = false;
      std::ostringstream have;
      for (uint32_t i = 0; i < rates.num; ++i) {
        ok = ok || int(rates.framerates[i]) == rate;
        have << (i ? ", " : "") << dc1394_framerate_value(int(rates.framerates[i]));
      }
      if (!ok)
        throw UnavailableError(desc_ + " cannot run --mode " + o_.mode + " at " +
                               fmt_num(dc1394_framerate_value(rate)) + " fps (it offers " + have.str() + ")");
    }
    e = dc1394_video_set_framerate(cam_, dc1394framerate_t(rate));
    if (e != DC1394_SUCCESS) throw UnavailableError(desc_ + ": cannot set the frame rate: " + err_str(e));
  }
  apply_feature(DC1394_FEATURE_SHUTTER, "shutter", parse_feature_setting("shutter", o_.shutter));
  apply_feature(DC1394_FEATURE_GAIN, "gain", parse_feature_setting("gain", o_.gain));
  apply_feature(DC1394_FEATURE_EXPOSURE, "exposure", parse_feature_setting("exposure", o_.exposure));

  // Pixel format: RAW8 is the mosaic; MONO8 from a Point Grey colour camera is too (its
  // BAYER_TILE_MAPPING register 0x1040 holds the pattern as four ASCII letters, "YYYY" = mono).
  PixelFormat detected = mode_.coding == int(DC1394_COLOR_CODING_RAW8) ? PixelFormat::bayer_rggb8 : PixelFormat::gray8;
  if (sensor_ == SensorKind::automatic) {
    uint32_t tile = 0;
    if (dc1394_get_control_register(cam_, 0x1040, &tile) == DC1394_SUCCESS) {
      const std::string pat{char(tile >> 24), char(tile >> 16), char(tile >> 8), char(tile)};
      if (pat == "RGGB") {
        detected = PixelFormat::bayer_rggb8;
      } else if (pat == "GRBG" || pat == "GBRG" || pat == "BGGR") {
        throw UnavailableError(desc_ + ": the sensor's Bayer pattern is " + pat +
                               "; tileloc handles RGGB only (--sensor gray takes the mosaic as gray)");
      }
    }
  }
  pixel_ = sensor_pixel(sensor_, detected);

  e = dc1394_capture_setup(cam_, uint32_t(o_.dma_buffers), DC1394_CAPTURE_FLAGS_DEFAULT);
  if (e == DC1394_NO_BANDWIDTH || e == DC1394_NO_ISO_CHANNEL)
    throw UnavailableError(desc_ + ": ISO " + std::string(e == DC1394_NO_BANDWIDTH ? "bandwidth" : "channel") +
                           " not available for --mode " + o_.mode + " at " + fmt_num(o_.fps) +
                           " fps: another program or camera holds the bus, or a killed run left it allocated "
                           "(retry with --reset-camera), or lower --fps");
  if (e != DC1394_SUCCESS)
    throw UnavailableError(desc_ + ": cannot start capture (" + err_str(e) + "); " + firewire_diagnosis());
  capturing_ = true;
  e = dc1394_video_set_transmission(cam_, DC1394_ON);
  if (e != DC1394_SUCCESS) throw UnavailableError(desc_ + ": cannot start transmission: " + err_str(e));
  transmitting_ = true;
  log_verbose("capturing from " + desc_ + ", " + o_.mode + ", " + pixel_format_name(pixel_) + ", " +
              std::to_string(o_.dma_buffers) + " DMA buffers");
}

bool Dc1394Source::next(Frame& f) {
  if (!cam_ || !capturing_) throw Error(ExitCode::internal, "dc1394: next() before open()");
  const int fd = dc1394_capture_get_fileno(cam_);
  if (fd < 0) throw UnavailableError(desc_ + ": no capture file descriptor (capture not running)");
  while (true) {
    const double deadline = monotonic_now() + o_.timeout;
    while (true) {
      if (stop_requested()) return false;
      const double left = deadline - monotonic_now();
      if (left <= 0)
        throw UnavailableError(desc_ + ": no frame for " + fmt_num(o_.timeout) +
                               " s (camera unplugged, bus reset, or an external trigger that never came)");
      pollfd p{fd, POLLIN, 0};
      const int r = ::poll(&p, 1, int(std::ceil(std::min(left, 0.1) * 1000)));
      if (r < 0) {
        if (errno == EINTR) continue;
        throw UnavailableError(desc_ + ": poll failed: " + std::strerror(errno));
      }
      if (r == 0) continue;
      if (p.revents & (POLLERR | POLLHUP | POLLNVAL))
        throw UnavailableError(desc_ + ": the device went away (camera unplugged?)");
      break;
    }
    dc1394video_frame_t* fr = nullptr;
    const dc1394error_t e = dc1394_capture_dequeue(cam_, DC1394_CAPTURE_POLICY_POLL, &fr);
    if (e != DC1394_SUCCESS) throw UnavailableError(desc_ + ": cannot dequeue a frame: " + err_str(e));
    if (!fr) continue;
    const double t_host = realtime_now();
    struct Requeue {
      dc1394camera_t* c;
      dc1394video_frame_t* fr;
      ~Requeue() { dc1394_capture_enqueue(c, fr); }
    } requeue{cam_, fr};
    if (dc1394_capture_is_frame_corrupt(cam_, fr)) {
      ++dropped_;
      log_verbose(desc_ + ": dropped a corrupt frame (" + std::to_string(dropped_) + " so far)");
      continue;
    }
    if (fr->data_depth != 8 && fr->data_depth != 0)
      throw UnavailableError(desc_ + ": frames are " + std::to_string(fr->data_depth) + "-bit; tilecap takes 8-bit");
    const int w = int(fr->size[0]), h = int(fr->size[1]);
    const size_t stride = fr->stride ? fr->stride : size_t(w);
    f = Frame{};
    cv::Mat(h, w, CV_8UC1, fr->image, stride).copyTo(f.image);
    f.pixel = pixel_;
    f.t_host = t_host;
    f.t = fr->timestamp ? double(fr->timestamp) * 1e-6 : t_host;
    if (fr->frames_behind > 0)
      log_verbose(desc_ + ": " + std::to_string(fr->frames_behind) + " frame(s) waiting in the DMA ring");
    return true;
  }
}

void Dc1394Source::close() {
  if (cam_) {
    if (transmitting_) dc1394_video_set_transmission(cam_, DC1394_OFF);
    if (capturing_) dc1394_capture_stop(cam_);
    dc1394_iso_release_all(cam_);
    dc1394_camera_free(cam_);
    if (capturing_) log_verbose("released " + desc_ + " (transmission off, capture stopped, ISO resources freed)");
    cam_ = nullptr;
  }
  transmitting_ = capturing_ = false;
  if (d_) {
    dc1394_free(d_);
    d_ = nullptr;
  }
}

}  // namespace tileloc
