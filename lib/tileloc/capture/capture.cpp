#include "tileloc/capture/capture.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include "tileloc/capture/dc1394.hpp"
#include "tileloc/capture/replay.hpp"
#include "tileloc/capture/v4l2.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/image_io.hpp"
#include "tileloc/core/signals.hpp"

namespace tileloc {
namespace fs = std::filesystem;

SensorKind parse_sensor_kind(const std::string& s) {
  if (s == "auto") return SensorKind::automatic;
  if (s == "gray") return SensorKind::gray;
  if (s == "bayer-rggb") return SensorKind::bayer_rggb;
  throw UsageError("--sensor: '" + s + "' is not one of auto, gray, bayer-rggb");
}

PixelFormat sensor_pixel(SensorKind s, PixelFormat detected) {
  switch (s) {
    case SensorKind::gray: return PixelFormat::gray8;
    case SensorKind::bayer_rggb: return PixelFormat::bayer_rggb8;
    default: return detected;
  }
}

SourceKind parse_source_kind(const std::string& s) {
  if (s == "auto") return SourceKind::automatic;
  if (s == "dc1394") return SourceKind::dc1394;
  if (s == "v4l2") return SourceKind::v4l2;
  if (s == "replay") return SourceKind::replay;
  if (s == "test") return SourceKind::test;
  throw UsageError("--source: '" + s + "' is not one of auto, dc1394, v4l2, replay, test");
}

double realtime_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double monotonic_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

bool sleep_until_monotonic(double target) {
  while (true) {
    if (stop_requested()) return false;
    const double left = target - monotonic_now();
    if (left <= 0) return true;
    const double chunk = std::min(left, 0.02);
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(chunk);
    ts.tv_nsec = static_cast<long>((chunk - double(ts.tv_sec)) * 1e9);
    nanosleep(&ts, nullptr);  // EINTR (a signal) just ends this chunk early
  }
}

// ---- FakeSource -----------------------------------------------------------------------------

unsigned char FakeSource::pattern(long i, int row, int col) {
  return static_cast<unsigned char>((long(row) + long(col) + 3 * i) % 256);
}

void FakeSource::open() {
  if (o_.width <= 0 || o_.height <= 0) throw UsageError("test source: size must be positive");
  if (!(o_.fps > 0)) throw UsageError("test source: fps must be positive");
  open_ = true;
  ++opens_;
  i_ = 0;
  dropped_ = 0;
  start_ = monotonic_now();
}

bool FakeSource::next(Frame& f) {
  if (!open_) throw Error(ExitCode::internal, "test source: next() before open()");
  while (true) {
    if (o_.frames >= 0 && i_ >= o_.frames) return false;
    if (o_.fail_at >= 0 && i_ == o_.fail_at)
      throw UnavailableError("test source: no frame for 1 s at frame " + std::to_string(i_) +
                             " (camera unplugged?)");
    if (o_.paced && !sleep_until_monotonic(start_ + double(i_) / o_.fps)) return false;
    const long i = i_++;
    if (o_.corrupt_every > 0 && (i + 1) % o_.corrupt_every == 0) {
      ++dropped_;
      continue;
    }
    f = Frame{};
    f.image.create(o_.height, o_.width, CV_8UC1);
    for (int r = 0; r < o_.height; ++r) {
      auto* p = f.image.ptr<unsigned char>(r);
      for (int c = 0; c < o_.width; ++c) p[c] = pattern(i, r, c);
    }
    f.pixel = o_.pixel;
    if (o_.paced) {
      f.t_host = realtime_now();
      f.t = *f.t_host;
    } else {
      f.t = o_.t0 + double(i) / o_.fps;
    }
    return true;
  }
}

std::string FakeSource::describe() const {
  std::ostringstream s;
  s << "test pattern " << o_.width << "x" << o_.height << " at " << o_.fps << " fps"
    << (o_.paced ? " (paced)" : "");
  return s.str();
}

// ---- factory --------------------------------------------------------------------------------

std::unique_ptr<FrameSource> make_frame_source(const SourceOptions& o) {
  SourceKind k = o.kind;
  if (k == SourceKind::automatic) k = o.replay.path.empty() ? SourceKind::dc1394 : SourceKind::replay;
  switch (k) {
    case SourceKind::dc1394: return std::make_unique<Dc1394Source>(o.dc1394, o.sensor);
    case SourceKind::v4l2: return std::make_unique<V4l2Source>(o.v4l2, o.sensor);
    case SourceKind::replay:
      if (o.replay.path.empty()) throw UsageError("--source replay needs --replay PATH");
      return make_replay_source(o.replay, o.sensor);
    case SourceKind::test: {
      FakeSourceOptions t = o.test;
      t.pixel = sensor_pixel(o.sensor, t.pixel);
      return std::make_unique<FakeSource>(t);
    }
    default: break;
  }
  throw Error(ExitCode::internal, "unknown source kind");
}

// ---- capture loop ---------------------------------------------------------------------------

std::string frame_file_name(long long n) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06lld.pgm", n);
  return buf;
}

namespace {

fs::path normal_abs(const fs::path& p) { return fs::absolute(p).lexically_normal(); }

// The path to put into a record for image file `img`, relative to record_base when possible.
std::string record_path(const fs::path& img, const fs::path& record_base) {
  const fs::path a = normal_abs(img);
  const fs::path rel = a.lexically_relative(normal_abs(record_base));
  if (rel.empty()) return a.string();
  return rel.string();
}

// Copies an image file chunk by chunk; false (and no file) when a stop signal arrives meanwhile.
bool copy_file_atomic(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  if (!fs::is_regular_file(from, ec)) throw InputError(from.string() + ": not a regular file");
  std::ifstream in(from, std::ios::binary);
  if (!in) throw IoError(from.string() + ": cannot open for reading");
  AtomicFile out(to, std::ios::binary);
  std::vector<char> chunk(1 << 20);
  while (in) {
    if (stop_requested()) return false;
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    out.stream().write(chunk.data(), in.gcount());
  }
  if (in.bad()) throw IoError(from.string() + ": read error");
  out.commit();
  return true;
}

class ProgressLine {
 public:
  explicit ProgressLine(bool on)
      : on_(on && log_level() >= LogLevel::normal), tty_(isatty(STDERR_FILENO) != 0) {
    last_ = monotonic_now();
  }
  void frame(long total, long dropped) {
    if (!on_) return;
    const double now = monotonic_now();
    const double period = tty_ ? 0.5 : 5.0;
    if (now - last_ < period) return;
    const double rate = double(total - last_n_) / (now - last_);
    last_ = now;
    last_n_ = total;
    if (tty_)
      std::fprintf(stderr, "\r%s: %ld frames, %.1f fps, %ld dropped   ", tool_name().c_str(), total, rate,
                   dropped);
    else
      std::fprintf(stderr, "%s: %ld frames, %.1f fps, %ld dropped\n", tool_name().c_str(), total, rate,
                   dropped);
    printed_ = true;
  }
  ~ProgressLine() {
    if (on_ && tty_ && printed_) std::fprintf(stderr, "\n");
  }

 private:
  bool on_, tty_, printed_ = false;
  double last_;
  long last_n_ = 0;
};

struct CloseGuard {
  FrameSource& s;
  ~CloseGuard() {
    try {
      s.close();
    } catch (...) {
    }
  }
};

}  // namespace

namespace {
// A DIR option's directory is made with its parents; an output FILE's directory must exist
// (tileloc(7), OUTPUT FILES).
void make_image_dir(const CaptureOptions& opt) {
  if (opt.out_dir.empty()) return;
  std::error_code ec;
  fs::create_directories(opt.out_dir, ec);
  if (ec || !fs::is_directory(opt.out_dir))
    throw IoError(opt.out_dir + ": cannot create the image directory" + (ec ? ": " + ec.message() : ""));
}

void capture_loop(FrameSource& src, const CaptureOptions& opt, RecordWriter& out, const fs::path& record_base,
                  CaptureStats& st) {
  if (opt.out_dir.empty() && !src.frames_are_files())
    throw UsageError("this source delivers frames in memory: give --out-dir DIR for the images");
  if (!(opt.speed > 0)) throw UsageError("--speed must be positive");
  const double wall0 = monotonic_now();
  std::optional<double> t_first;
  double pace0 = 0;
  ProgressLine progress(opt.progress);
  CloseGuard guard{src};
  src.open();
  log_verbose("source: " + src.describe());
  Frame f;
  cv::Mat gray;
  while (true) {
    if (opt.frames >= 0 && st.frames >= opt.frames) break;
    if (stop_requested()) {
      st.stopped = true;
      break;
    }
    if (!src.next(f)) {
      st.stopped = stop_requested();
      break;
    }
    if (!t_first) {
      t_first = f.t;
      pace0 = monotonic_now();
    }
    if (opt.duration > 0 && f.t - *t_first >= opt.duration) break;
    if (opt.realtime && !src.live()) sleep_until_monotonic(pace0 + (f.t - *t_first) / opt.speed);

    const long long n = f.number.value_or(st.frames);
    Json rec;
    if (f.record) {
      // Re-emitted frame record: every field kept; only "image" follows a copy.
      rec = *f.record;
      if (!f.file.empty()) {
        fs::path img = f.file;
        if (!opt.out_dir.empty()) {
          // Named by frame number (unique also across --loop passes), keeping the extension.
          fs::path dst = fs::path(opt.out_dir) / frame_file_name(n);
          dst.replace_extension(f.file.extension());
          if (!copy_file_atomic(f.file, dst)) {
            st.stopped = true;
            break;
          }
          img = dst;
        }
        const std::string orig = rec.value("image", std::string());
        // Keep the original string when it already names the same file from record_base.
        if (orig.empty() || normal_abs(record_base / orig) != normal_abs(img))
          rec["image"] = record_path(img, record_base);
      }
    } else {
      PixelFormat pix = f.pixel;
      const bool convert = pix == PixelFormat::bayer_rggb8 && !opt.raw;
      fs::path img;
      if (!f.file.empty() && !convert && (opt.out_dir.empty() || f.file.extension() == ".pgm")) {
        if (opt.out_dir.empty()) {
          img = f.file;
        } else {
          img = fs::path(opt.out_dir) / frame_file_name(n);
          if (!copy_file_atomic(f.file, img)) {
            st.stopped = true;
            break;
          }
        }
      } else {
        if (opt.out_dir.empty())
          throw UsageError("converting " + f.file.string() + " to gray needs --out-dir DIR (or --raw)");
        cv::Mat m = f.image.empty() ? load_mono8(f.file) : f.image;
        if (convert) {
          bayer_rggb_to_gray(m, gray, opt.bayer_method);
          m = gray;
          pix = PixelFormat::gray8;
        }
        img = fs::path(opt.out_dir) / frame_file_name(n);
        write_image(img, m);
      }
      rec["version"] = kRecordVersion;
      rec["frame"] = n;
      rec["t"] = f.t;
      if (f.t_host) rec["t_host"] = *f.t_host;
      rec["image"] = record_path(img, record_base);
      rec["pixel"] = pixel_format_name(pix);
    }
    try {
      out.write(rec);
    } catch (const IoError&) {
      if (!last_error_was_broken_pipe()) throw;
      st.broken_pipe = true;
      break;
    }
    ++st.frames;
    progress.frame(st.frames, src.dropped());
  }
  st.dropped = src.dropped();
  src.close();
  st.elapsed = monotonic_now() - wall0;
}
}  // namespace

CaptureStats run_capture(FrameSource& src, const CaptureOptions& opt, RecordWriter& out,
                         const fs::path& record_base) {
  CaptureStats st;
  make_image_dir(opt);
  capture_loop(src, opt, out, record_base, st);
  return st;
}

CaptureStats run_capture(FrameSource& src, const CaptureOptions& opt) {
  const bool to_stdout = opt.output.empty() || opt.output == "-";
  const fs::path base = to_stdout ? (opt.root.empty() ? fs::current_path() : fs::path(opt.root))
                                  : normal_abs(opt.output).parent_path();
  make_image_dir(opt);
  RecordOutput out(opt.output);
  CaptureStats st;
  try {
    capture_loop(src, opt, out.writer(), base, st);
  } catch (const UnavailableError&) {
    // A live camera that fails mid-run: keep the complete records written so far. (Bad input
    // keeps the old file, as in every tool.)
    if (st.frames > 0) {
      try {
        out.commit();
      } catch (...) {
      }
    }
    throw;
  }
  out.commit();
  return st;
}

}  // namespace tileloc
