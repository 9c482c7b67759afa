#pragma once
// Recorded runs as frame sources, so that a recording drives the pipe as a live camera would.
//
//  - frame records (a .jsonl file, or "-" for stdin): each record is re-emitted with all its
//    fields unchanged and in order; the image is referenced or copied (tilecap --out-dir).
//    With --loop, pass k >= 1 adds k * (frame span) to "frame" and k * (time span + one
//    interval) to "t" so that both keep increasing.
//  - a directory of images (sorted by name) or a glob pattern ("run/*.pgm", * ? [..]):
//    frame i has t = i / fps.
//  - a video file (anything OpenCV's FFmpeg backend reads): t = the frame's position in the
//    stream (CAP_PROP_POS_MSEC), or i / fps when the container has none.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "tileloc/capture/capture.hpp"

namespace cv {
class VideoCapture;
}

namespace tileloc {


enum class ReplayKind { records, images, video };
// Decides from the path: "-" or *.jsonl/*.json -> records, a directory or a pattern with glob
// characters -> images, a file with an image extension -> images (one frame), else video.
ReplayKind replay_kind_of(const std::string& path);

// Expands a directory or a glob pattern (wildcards in the last component only, or in any
// component via glob(3)) into a sorted list of image files. Throws InputError when empty.
std::vector<std::filesystem::path> expand_image_list(const std::string& path);

class RecordReplaySource : public FrameSource {
 public:
  explicit RecordReplaySource(ReplayOptions o);
  ~RecordReplaySource() override;
  void open() override;
  bool next(Frame& f) override;
  void close() override;
  std::string describe() const override;
  bool frames_are_files() const override { return true; }

 private:
  ReplayOptions o_;
  std::unique_ptr<RecordReader> reader_;
  std::vector<Json> seen_;  // kept only with --loop (records of the first pass)
  FrameNumbers frames_;  // --out-dir names the copies by frame: no number twice
  size_t pos_ = 0;
  long pass_ = 0;
  bool first_pass_done_ = false;
  long long frame_span_ = 0;
  double t_span_ = 0;
  long skipped_ = 0;
  bool emit(const Json& rec, const Where& w, Frame& f);
};

class ImageListSource : public FrameSource {
 public:
  ImageListSource(ReplayOptions o, SensorKind sensor);
  void open() override;
  bool next(Frame& f) override;
  void close() override {}
  std::string describe() const override;
  bool frames_are_files() const override { return true; }

 private:
  ReplayOptions o_;
  SensorKind sensor_;
  std::vector<std::filesystem::path> files_;
  size_t pos_ = 0;
  long long n_ = 0;
};

class VideoFileSource : public FrameSource {
 public:
  VideoFileSource(ReplayOptions o, SensorKind sensor);
  ~VideoFileSource() override;
  void open() override;
  bool next(Frame& f) override;
  void close() override;
  std::string describe() const override;

 private:
  ReplayOptions o_;
  SensorKind sensor_;
  std::unique_ptr<cv::VideoCapture> cap_;
  long long n_ = 0, in_pass_ = 0;
  double t_offset_ = 0, last_t_ = 0, dt_ = 0;
};

std::unique_ptr<FrameSource> make_replay_source(const ReplayOptions& o, SensorKind sensor);

}  // namespace tileloc
