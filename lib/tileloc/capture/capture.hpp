#pragma once
// Frame sources (tilecap(1)): one interface over live cameras (libdc1394, V4L2) and recorded runs
// (image directories, video files, frame-record streams), and the capture loop that turns any
// source into frame records (tileloc-records(5)) plus image files.
//
// Clocks. Every time in a Frame is in seconds on the host's CLOCK_REALTIME (Unix time) unless the
// source says otherwise:
//   t       capture time: libdc1394's frame->timestamp (Unix time, from the bus cycle timer, at
//           which the camera started sending the frame); the V4L2 driver's buffer
//           timestamp (moved from CLOCK_MONOTONIC onto CLOCK_REALTIME); for replays the recorded
//           time (frame records: their "t"; video files: the stream position; image lists:
//           frame / fps). When a live source has no timestamp, t = t_host.
//   t_host  host receive time: CLOCK_REALTIME read right after the frame was dequeued (live
//           sources only; replays keep whatever the recording had).
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "tileloc/io/bayer.hpp"
#include "tileloc/io/pixel_format.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

class RecordWriter;

// What a source's 8-bit frames are when the source itself cannot tell (a colour camera in a
// MONO8 mode sends its raw mosaic; an image directory may hold raw frames).
enum class SensorKind { automatic, gray, bayer_rggb };
// "auto", "gray", "bayer-rggb"; throws UsageError otherwise.
SensorKind parse_sensor_kind(const std::string& s);

// One frame as a source delivers it.
struct Frame {
  cv::Mat image;  // CV_8UC1; may stay empty when `file` holds the frame and it need not be decoded
  PixelFormat pixel = PixelFormat::gray8;
  double t = 0;                  // capture time, s (see Clocks above)
  std::optional<double> t_host;  // host receive time, s
  std::optional<long long> number;  // the source's own frame number (replays); else sequential
  std::filesystem::path file;       // an existing image file holding exactly this frame (replays)
  std::optional<Json> record;       // replay of frame records: the record as read, kept as is
};

// The interface every source implements. Not thread-safe; one consumer.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Acquires the device or opens the recording. Throws UnavailableError (no camera, busy bus,
  // no access), IoError or InputError.
  virtual void open() = 0;
  // Waits for the next frame. Returns false at the end of a recording or when stop_requested()
  // (signals.hpp) became true while waiting. Throws UnavailableError when a live camera stops
  // delivering (unplugged) within its timeout.
  virtual bool next(Frame& f) = 0;
  // Releases the device (idempotent; destructors call it too).
  virtual void close() = 0;
  // One line for logs: "dc1394 camera 0x00b09d01006fb1c6 (Point Grey Firefly MV)".
  virtual std::string describe() const = 0;
  // Frames the source dropped because they were corrupt.
  virtual long dropped() const { return 0; }
  // Live sources deliver at the camera's own rate; replays can be paced with --realtime.
  virtual bool live() const { return false; }
  // True when every frame comes from an existing image file (Frame::file), so that records can
  // reference those files and no --out-dir is needed.
  virtual bool frames_are_files() const { return false; }
};

// A synthetic source for tests and for trying a pipe without hardware: frames of a moving ramp
// pattern, frame i has t = t0 + i / fps. paced = deliver in real time (like a camera, with
// t_host set); fail_at >= 0 = throw UnavailableError at that frame (an "unplugged" camera);
// corrupt_every > 0 = drop every n-th frame as corrupt.
struct FakeSourceOptions {
  int width = 64, height = 48;
  long frames = 10;  // < 0: endless
  double fps = 30;
  double t0 = 0;
  bool paced = false;
  PixelFormat pixel = PixelFormat::gray8;
  long fail_at = -1;
  long corrupt_every = 0;
};

class FakeSource : public FrameSource {
 public:
  explicit FakeSource(FakeSourceOptions o) : o_(o) {}
  void open() override;
  bool next(Frame& f) override;
  void close() override { open_ = false; }
  std::string describe() const override;
  long dropped() const override { return dropped_; }
  bool live() const override { return o_.paced; }
  bool is_open() const { return open_; }
  long opened_count() const { return opens_; }
  // The pixel value of frame i at (row, col): (row + col + 3 i) mod 256.
  static unsigned char pattern(long i, int row, int col);

 private:
  FakeSourceOptions o_;
  bool open_ = false;
  long i_ = 0, dropped_ = 0, opens_ = 0;
  double start_ = 0;
};

// ---- Source selection -------------------------------------------------------------------

// libdc1394 (IIDC over IEEE 1394) camera settings; see capture_dc1394.hpp.
struct Dc1394Options {
  std::optional<unsigned long long> guid;  // pick by GUID; else by index
  int camera_index = 0;                    // index in bus enumeration order
  std::string mode = "640x480_mono8";      // WxH_mono8, or format7_N[_raw8|_mono8]
  double fps = 30;                         // IIDC rates 1.875 ... 240 (nearest supported)
  int iso_speed = 400;                     // Mb/s: 100, 200, 400, 800 (1394b), ...
  int dma_buffers = 8;                     // DMA ring size
  std::string shutter = "auto", gain = "auto", exposure = "auto";  // auto | keep | N | value+unit
  double timeout = 1.0;                    // s without a frame = camera lost (error)
  bool reset = false;                      // reset the camera and free stale ISO resources first
};

// V4L2/UVC camera through OpenCV's VideoCapture (CAP_V4L2).
struct V4l2Options {
  std::string device = "0";  // index ("0") or path ("/dev/video0")
  int width = 640, height = 480;
  double fps = 30;
};

// Recorded runs: a directory or glob of images, a video file, a frame-record file or a ROS bag.
struct ReplayOptions {
  std::string path;
  double fps = 30;    // frame rate for image lists (t = i / fps) and videos without timestamps
  bool loop = false;  // start again at the end (frame numbers and t keep increasing)
  std::string root;   // frame records: resolve their image paths against this (--root)
  bool skip_invalid = false;  // frame records: drop bad records with a counted warning
  std::string image_topic;    // ROS bags: the image topic (empty: the bag's only one)
};

enum class SourceKind { automatic, dc1394, v4l2, replay, test };
// "auto", "dc1394", "v4l2", "replay", "test"; throws UsageError otherwise.
SourceKind parse_source_kind(const std::string& s);

struct SourceOptions {
  SourceKind kind = SourceKind::automatic;  // auto: replay if replay.path, else dc1394
  SensorKind sensor = SensorKind::automatic;
  Dc1394Options dc1394;
  V4l2Options v4l2;
  ReplayOptions replay;
  FakeSourceOptions test;
};

// Builds the source (not yet opened). Throws UsageError for inconsistent options.
std::unique_ptr<FrameSource> make_frame_source(const SourceOptions& o);

// For sources whose frames are raw when the sensor is a colour one: applies the --sensor choice.
PixelFormat sensor_pixel(SensorKind s, PixelFormat detected);

// Host clocks, seconds.
double realtime_now();
double monotonic_now();
// Sleeps until monotonic_now() >= target, waking every few milliseconds to check
// stop_requested(). Returns false when a stop was requested.
bool sleep_until_monotonic(double target);

// The capture loop: frames -> images + records.
struct CaptureOptions {
  std::string output = "-";  // records: "-" = stdout (flushed per record) or a file (atomic)
  std::string out_dir;       // images go here as NNNNNN.pgm; empty = reference the source's files
  std::string root;          // base for relative image paths in records when output is stdout
  long frames = -1;          // stop after this many frames (< 0: no limit)
  double duration = 0;       // stop when t - t(first frame) >= duration (s); 0 = no limit
  bool raw = false;          // keep raw Bayer frames ("pixel":"bayer_rggb8")
  BayerMethod bayer_method = BayerMethod::direct;
  bool realtime = false;     // pace non-live sources by their "t"
  double speed = 1.0;        // realtime pacing factor (2 = twice as fast)
  bool progress = true;      // frame counter and rate on stderr
};

struct CaptureStats {
  long frames = 0;       // records written
  long dropped = 0;      // corrupt frames dropped by the source
  double elapsed = 0;    // wall time, s
  bool stopped = false;  // ended by SIGINT/SIGTERM
  bool broken_pipe = false;  // the reader of stdout went away
};

// Runs src until it ends, opt.frames/opt.duration are reached or a stop is requested, writing
// each frame's image (atomically) before its record, so that an interrupted run leaves only
// complete records that point at complete images. Opens and closes src.
CaptureStats run_capture(FrameSource& src, const CaptureOptions& opt);
// Same, writing records to out; relative image paths are made relative to record_base.
CaptureStats run_capture(FrameSource& src, const CaptureOptions& opt, RecordWriter& out,
                         const std::filesystem::path& record_base);

// The file name of frame n inside an out dir: "000042.pgm".
std::string frame_file_name(long long n);

}  // namespace tileloc
