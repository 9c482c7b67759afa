// tilecap: the first stage of every pipe. Frames from an IEEE-1394 camera (libdc1394), a V4L2
// camera, a test pattern or a recorded run -> frame records (tileloc-records(5)) + image files.

#include "tileloc/capture/bag_replay.hpp"
#include "tileloc/capture/capture.hpp"
#include "tileloc/capture/dc1394.hpp"
#include "tileloc/capture/v4l2.hpp"
#include "tileloc/tool/cli.hpp"
#include "tileloc/core/errors.hpp"
#include "tileloc/io/records.hpp"
#include "tileloc/core/signals.hpp"

namespace {

// Prints the cameras found (stdout, one per line); exit 5 when there is none at all.
void list_cameras() {
  long n = 0;
  std::string dc_why;
  try {
    const auto cams = tileloc::list_dc1394_cameras();
    for (size_t i = 0; i < cams.size(); ++i) {
      char guid[32];
      std::snprintf(guid, sizeof guid, "0x%016llx", cams[i].guid);
      tileloc::write_stdout(std::string("dc1394\t") + std::to_string(i) + '\t' + guid + '\t' + cams[i].vendor + '\t' +
                            cams[i].model + '\n');
      ++n;
    }
    if (cams.empty()) dc_why = "no IEEE-1394 camera found: " + tileloc::firewire_diagnosis();
  } catch (const tileloc::UnavailableError& e) {
    dc_why = e.what();
  }
  const auto vids = tileloc::list_v4l2_devices();
  for (const auto& v : vids) {
    tileloc::write_stdout("v4l2\t" + v.path + '\t' + v.name + '\n');
    ++n;
  }
  if (n == 0)
    throw tileloc::UnavailableError("no camera found. IEEE-1394: " + dc_why + ". V4L2: no /dev/video* devices");
  if (!dc_why.empty()) tileloc::log_verbose(dc_why);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Capture frames from an IEEE-1394 (libdc1394) or V4L2 camera, or replay a recorded run, "
               "as frame records plus images",
               "tilecap"};
  tileloc::CommonOptions common;
  tileloc::add_common_options(app, common);

  tileloc::SourceOptions so;
  tileloc::CaptureOptions co;
  std::string source = "auto", sensor = "auto", bayer = "direct", guid;
  bool list = false;
  int width = -1, height = -1;
  double fps = -1;

  app.add_flag("--list", list, "List the IEEE-1394 and V4L2 cameras (with --replay RUN.bag: its topics) and exit");
  app.add_option("--source", source, "Frame source: auto (default), dc1394, v4l2, replay or test")
      ->type_name("KIND");
  // libdc1394
  app.add_option("--guid", guid, "dc1394: the camera's GUID (hex, from --list)")->type_name("HEX");
  app.add_option("--camera-index", so.dc1394.camera_index, "dc1394: camera number in --list order (default 0)")
      ->type_name("N");
  app.add_option("--mode", so.dc1394.mode, "dc1394: video mode (default 640x480_mono8; format7_0 = raw8)")
      ->type_name("MODE");
  app.add_option("--iso-speed", so.dc1394.iso_speed, "dc1394: ISO speed in Mb/s (default 400)")->type_name("MBPS");
  app.add_option("--dma-buffers", so.dc1394.dma_buffers, "dc1394: frames in the DMA ring (default 8)")->type_name("N");
  app.add_option("--shutter", so.dc1394.shutter, "dc1394: auto (default), keep, a register value or a time (10ms)")
      ->type_name("VALUE");
  app.add_option("--gain", so.dc1394.gain, "dc1394: auto (default), keep, a register value or dB (6dB)")
      ->type_name("VALUE");
  app.add_option("--exposure", so.dc1394.exposure, "dc1394: auto (default), keep, a register value or EV (0.5EV)")
      ->type_name("VALUE");
  tileloc::add_duration_option(app, "--timeout", so.dc1394.timeout,
                               "dc1394: time without a frame that means the camera is lost (default 1s)");
  app.add_flag("--reset-camera", so.dc1394.reset,
               "dc1394: reset the camera and free ISO resources a killed run left allocated");
  // V4L2
  app.add_option("--device", so.v4l2.device, "v4l2: device index or path (implies --source v4l2)")
      ->type_name("DEV");
  app.add_option("--width", width, "v4l2 and test: frame width (default 640)")->type_name("N");
  app.add_option("--height", height, "v4l2 and test: frame height (default 480)")->type_name("N");
  // shared
  app.add_option("--fps", fps, "Frame rate: camera rate, or t step for image lists (default 30)")->type_name("HZ");
  app.add_option("--sensor", sensor, "What 8-bit frames are: auto (default), gray or bayer-rggb")->type_name("KIND");
  // replay
  app.add_option("--replay", so.replay.path,
                 "Replay a directory or glob of images, a video file, or frame records (.jsonl, - = stdin)")
      ->type_name("PATH");
  std::string odom_topic, odom_out;
  app.add_option("--image-topic", so.replay.image_topic, "ROS bag: the image topic (default: the bag's only one)")
      ->type_name("TOPIC");
  app.add_option("--odom-out", odom_out, "ROS bag: write its odometry as odometry records to FILE (- = stdout)")
      ->type_name("FILE");
  app.add_option("--odom-topic", odom_topic,
                 "ROS bag with --odom-out: the nav_msgs/Odometry topic (default: the only one)")
      ->type_name("TOPIC");
  app.add_flag("--loop", so.replay.loop, "replay: start again at the end (frame and t keep increasing)");
  app.add_flag("--realtime", co.realtime, "replay: deliver frames at the recorded rate (by t)");
  app.add_option("--speed", co.speed, "replay with --realtime: speed factor (default 1)")->type_name("X");
  // output
  app.add_option("-o,--output", co.output, "Frame records to FILE (default - = stdout)")->type_name("FILE");
  app.add_option("--out-dir", co.out_dir, "Write the images into DIR as NNNNNN.pgm")->type_name("DIR");
  app.add_option("--frames", co.frames, "Stop after N frames")->type_name("N");
  tileloc::add_duration_option(app, "--duration", co.duration, "Stop after this much capture time (e.g. 10s)");
  app.add_flag("--raw", co.raw, "Keep raw Bayer frames (\"pixel\":\"bayer_rggb8\") instead of converting to gray");
  app.add_option("--bayer-method", bayer, "Bayer to gray: direct (default) or demosaic")->type_name("METHOD");

  return tileloc::run_tool(app, argc, argv, common, [&] {
    tileloc::StopSignals signals;
    tileloc::ignore_sigpipe();
    const bool bag = tileloc::is_bag_path(so.replay.path);
    if (!bag && (!odom_out.empty() || !odom_topic.empty() || !so.replay.image_topic.empty()))
      throw tileloc::UsageError("--image-topic, --odom-topic and --odom-out need --replay RUN.bag");
    if (list && bag) return tileloc::write_stdout(tileloc::bag_listing(so.replay.path));
    if (!odom_topic.empty() && odom_out.empty()) throw tileloc::UsageError("--odom-topic needs --odom-out FILE");
    if (odom_out == "-" && co.output == "-" && co.frames != 0)
      throw tileloc::UsageError(
          "--odom-out - and the frame records would both go to standard output: give -o FILE or --frames 0");
    if (!odom_out.empty()) {
      tileloc::extract_bag_odometry(so.replay.path, odom_topic, odom_out);
      if (co.frames == 0) return;  // --frames 0: the odometry only
    }
    if (list) {
      list_cameras();
      return;
    }
    so.kind = tileloc::parse_source_kind(source);
    if (so.kind == tileloc::SourceKind::automatic) {
      if (!so.replay.path.empty())
        so.kind = tileloc::SourceKind::replay;
      else if (app.count("--device") > 0)
        so.kind = tileloc::SourceKind::v4l2;
      else
        so.kind = tileloc::SourceKind::dc1394;
    }
    so.sensor = tileloc::parse_sensor_kind(sensor);
    co.bayer_method = tileloc::parse_bayer_method(bayer);
    if (!guid.empty()) {
      try {
        size_t used = 0;
        so.dc1394.guid = std::stoull(guid, &used, 16);
        if (used != guid.size()) throw std::invalid_argument(guid);
      } catch (const std::exception&) {
        throw tileloc::UsageError("--guid '" + guid + "': expected a hexadecimal GUID such as 0x00b09d01006fb1c6");
      }
    }
    if (fps > 0) so.dc1394.fps = so.v4l2.fps = so.replay.fps = so.test.fps = fps;
    else if (app.count("--fps") > 0) throw tileloc::UsageError("--fps must be positive");
    so.v4l2.width = so.test.width = width > 0 ? width : 640;
    so.v4l2.height = so.test.height = height > 0 ? height : 480;
    if ((app.count("--width") && width <= 0) || (app.count("--height") && height <= 0))
      throw tileloc::UsageError("--width and --height must be positive");
    so.test.frames = -1;  // endless, like a camera: --frames/--duration/SIGINT stop it
    so.test.paced = true;
    so.replay.root = common.root;
    so.replay.skip_invalid = common.skip_invalid;
    co.root = common.root;
    co.progress = !common.quiet;

    auto src = tileloc::make_frame_source(so);
    const auto st = tileloc::run_capture(*src, co);
    std::string msg = std::to_string(st.frames) + " frame(s)";
    if (st.elapsed > 0 && src->live()) {
      char buf[64];
      std::snprintf(buf, sizeof buf, " in %.1f s (%.1f fps)", st.elapsed, double(st.frames) / st.elapsed);
      msg += buf;
    }
    if (st.dropped > 0) msg += ", " + std::to_string(st.dropped) + " corrupt frame(s) dropped";
    if (st.stopped)
      msg += tileloc::stop_signal() == SIGTERM  ? " (stopped by SIGTERM)"
             : tileloc::stop_signal() == SIGHUP ? " (stopped by SIGHUP)"
                                                : " (stopped by SIGINT)";
    if (st.broken_pipe) msg += " (the reader closed the pipe)";
    tileloc::log_info(msg);
  });
}
