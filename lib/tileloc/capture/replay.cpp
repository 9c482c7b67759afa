#include "tileloc/capture/replay.hpp"

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <system_error>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "tileloc/capture/bag_replay.hpp"
#include "tileloc/core/log.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/core/signals.hpp"

namespace tileloc {
namespace fs = std::filesystem;

namespace {
std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}
bool is_image_ext(const fs::path& p) {
  static const std::set<std::string> exts = {".pgm", ".pnm", ".ppm", ".png", ".tif", ".tiff",
                                             ".bmp", ".jpg", ".jpeg"};
  return exts.count(lower_ext(p)) > 0;
}
bool has_glob_chars(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }
}  // namespace

ReplayKind replay_kind_of(const std::string& path) {
  if (path == "-") return ReplayKind::records;
  const std::string e = lower_ext(path);
  if (e == ".jsonl" || e == ".json" || e == ".ndjson") return ReplayKind::records;
  std::error_code ec;
  if (fs::is_directory(path, ec)) return ReplayKind::images;
  if (has_glob_chars(path) && !fs::exists(path, ec)) return ReplayKind::images;
  if (is_image_ext(path)) return ReplayKind::images;
  return ReplayKind::video;
}

std::vector<fs::path> expand_image_list(const std::string& path) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file() && is_image_ext(e.path())) out.push_back(e.path());
    if (ec) throw IoError(path + ": cannot list directory: " + ec.message());
    std::sort(out.begin(), out.end());
    if (out.empty()) throw InputError(path + ": no image files (.pgm .png .tif ...) in this directory");
    return out;
  }
  if (!has_glob_chars(path)) {
    if (!fs::is_regular_file(path, ec)) throw InputError(path + ": no such image file or directory");
    out.emplace_back(path);
    return out;
  }
  glob_t g{};
  const int rc = ::glob(path.c_str(), 0, nullptr, &g);
  if (rc == 0)
    for (size_t i = 0; i < g.gl_pathc; ++i)
      if (fs::is_regular_file(g.gl_pathv[i], ec)) out.emplace_back(g.gl_pathv[i]);
  globfree(&g);
  if (rc != 0 && rc != GLOB_NOMATCH) throw IoError(path + ": cannot expand the pattern");
  std::sort(out.begin(), out.end());
  if (out.empty()) throw InputError(path + ": the pattern matches no image file");
  return out;
}

// ---- frame records ------------------------------------------------------------------------

RecordReplaySource::RecordReplaySource(ReplayOptions o) : o_(std::move(o)) {}
RecordReplaySource::~RecordReplaySource() = default;

void RecordReplaySource::open() {
  reader_ = RecordReader::open(o_.path, o_.root);
  seen_.clear();
  frames_ = FrameNumbers{};
  pos_ = 0;
  pass_ = 0;
  first_pass_done_ = false;
  skipped_ = 0;
}

void RecordReplaySource::close() {
  if (reader_ && skipped_ > 0) log_warn("skipped " + std::to_string(skipped_) + " invalid frame record(s)");
  skipped_ = 0;
  reader_.reset();
}

std::string RecordReplaySource::describe() const { return "frame records " + o_.path; }

bool RecordReplaySource::emit(const Json& in, const Where& w, Frame& f) {
  Json rec = in;
  const FrameId id = require_frame_id(rec, w);
  long long frame = id.frame;
  double t = id.t;
  const std::string image = require_string(rec, "image", w);
  PixelFormat pix = PixelFormat::gray8;
  if (has_field(rec, "pixel")) {
    const auto p = parse_pixel_format(require_string(rec, "pixel", w));
    if (!p) throw_field_error(w, "pixel", "expected \"gray8\" or \"bayer_rggb8\"");
    pix = *p;
  }
  if (pass_ > 0) {
    frame += pass_ * frame_span_;
    t += double(pass_) * t_span_;
    rec["frame"] = frame;
    rec["t"] = t;
  }
  f = Frame{};
  f.pixel = pix;
  f.t = t;
  f.number = frame;
  f.file = reader_->resolve(image);
  // Only regular files are images: /dev/zero would be copied forever, a FIFO block the replay.
  std::error_code ec;
  const auto st = fs::status(f.file, ec);
  if (!ec && fs::exists(st) && !fs::is_regular_file(st))
    throw_field_error(w, "image", f.file.string() + ": not an image file (not a regular file)");
  if (pass_ == 0) frames_.check(frame, w);  // (later --loop passes are numbered past the first)
  f.record = std::move(rec);
  return true;
}

bool RecordReplaySource::next(Frame& f) {
  if (!reader_) throw Error(ExitCode::internal, "record replay: next() before open()");
  if (stop_requested()) return false;
  if (!first_pass_done_) {
    Json rec;
    while (true) {
      bool got;
      try {
        got = reader_->next(rec);
        if (got) {
          emit(rec, reader_->where(), f);
          if (o_.loop) seen_.push_back(rec);
          return true;
        }
      } catch (const InputError& e) {
        if (!o_.skip_invalid) throw;
        log_warn(e.what());
        ++skipped_;
        continue;
      }
      break;
    }
    first_pass_done_ = true;
    if (!o_.loop || seen_.empty()) return false;
    // Spans for looping: the next pass continues after the last frame and one mean interval.
    const Where w = reader_->where();
    const long long f0 = require_int(seen_.front(), "frame", w), f1 = require_int(seen_.back(), "frame", w);
    const double t0 = require_number(seen_.front(), "t", w), t1 = require_number(seen_.back(), "t", w);
    frame_span_ = f1 - f0 + 1;
    const double dt = seen_.size() > 1 ? (t1 - t0) / double(seen_.size() - 1) : 1.0 / o_.fps;
    t_span_ = (t1 - t0) + dt;
    pos_ = 0;
    pass_ = 1;
  }
  if (seen_.empty()) return false;
  if (pos_ >= seen_.size()) {
    pos_ = 0;
    ++pass_;
  }
  Where w{o_.path, long(pos_) + 1};
  return emit(seen_[pos_++], w, f);
}

// ---- image lists ----------------------------------------------------------------------------

ImageListSource::ImageListSource(ReplayOptions o, SensorKind sensor) : o_(std::move(o)), sensor_(sensor) {}

void ImageListSource::open() {
  if (!(o_.fps > 0)) throw UsageError("--fps must be positive");
  files_ = expand_image_list(o_.path);
  pos_ = 0;
  n_ = 0;
}

bool ImageListSource::next(Frame& f) {
  if (stop_requested()) return false;
  if (pos_ >= files_.size()) {
    if (!o_.loop || files_.empty()) return false;
    pos_ = 0;
  }
  f = Frame{};
  f.file = files_[pos_++];
  f.pixel = sensor_pixel(sensor_, PixelFormat::gray8);
  f.t = double(n_) / o_.fps;
  f.number = n_++;
  return true;
}

std::string ImageListSource::describe() const {
  return "image list " + o_.path + " (" + std::to_string(files_.size()) + " files)";
}

// ---- video files ----------------------------------------------------------------------------

VideoFileSource::VideoFileSource(ReplayOptions o, SensorKind sensor) : o_(std::move(o)), sensor_(sensor) {}
VideoFileSource::~VideoFileSource() { close(); }

void VideoFileSource::open() {
  std::error_code ec;
  if (!fs::is_regular_file(o_.path, ec)) throw IoError(o_.path + ": no such video file");
  cap_ = std::make_unique<cv::VideoCapture>(o_.path);
  if (!cap_->isOpened()) throw InputError(o_.path + ": not a video file OpenCV can read");
  const double fps = cap_->get(cv::CAP_PROP_FPS);
  dt_ = (fps > 0 && std::isfinite(fps)) ? 1.0 / fps : 1.0 / o_.fps;
  n_ = 0;
  in_pass_ = 0;
  t_offset_ = 0;
  last_t_ = 0;
}

void VideoFileSource::close() { cap_.reset(); }

bool VideoFileSource::next(Frame& f) {
  if (!cap_) throw Error(ExitCode::internal, "video replay: next() before open()");
  if (stop_requested()) return false;
  cv::Mat img;
  if (!cap_->read(img) || img.empty()) {
    if (!o_.loop || in_pass_ == 0) return false;
    cap_ = std::make_unique<cv::VideoCapture>(o_.path);
    t_offset_ = last_t_ + dt_;
    in_pass_ = 0;
    if (!cap_->isOpened() || !cap_->read(img) || img.empty()) return false;
  }
  f = Frame{};
  if (img.channels() == 3)
    cv::cvtColor(img, f.image, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4)
    cv::cvtColor(img, f.image, cv::COLOR_BGRA2GRAY);
  else
    f.image = img;
  if (f.image.depth() != CV_8U) throw InputError(o_.path + ": video frames are not 8-bit");
  // The stream position of the frame just read (its presentation time); a container without
  // usable positions (not increasing) falls back to frame / fps.
  const double ms = cap_->get(cv::CAP_PROP_POS_MSEC);
  double t = double(in_pass_) * dt_;
  if (std::isfinite(ms) && ms >= 0) {
    const double pos = ms * 1e-3;
    if (in_pass_ == 0 || t_offset_ + pos > last_t_) t = pos;
  }
  f.t = t_offset_ + t;
  last_t_ = f.t;
  f.pixel = sensor_pixel(sensor_, PixelFormat::gray8);
  f.number = n_++;
  ++in_pass_;
  return true;
}

std::string VideoFileSource::describe() const { return "video file " + o_.path; }

std::unique_ptr<FrameSource> make_replay_source(const ReplayOptions& o, SensorKind sensor) {
  if (is_bag_path(o.path)) return std::make_unique<BagReplaySource>(o, sensor);
  std::error_code ec;
  if (o.path != "-" && !has_glob_chars(o.path) && !fs::exists(o.path, ec))
    throw IoError(o.path + ": no such file or directory");
  switch (replay_kind_of(o.path)) {
    case ReplayKind::records: return std::make_unique<RecordReplaySource>(o);
    case ReplayKind::images: return std::make_unique<ImageListSource>(o, sensor);
    case ReplayKind::video: return std::make_unique<VideoFileSource>(o, sensor);
  }
  throw Error(ExitCode::internal, "unknown replay kind");
}

}  // namespace tileloc
