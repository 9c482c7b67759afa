#pragma once
// Trajectory comparisons and pictures for tilefuse: error statistics of a trajectory against
// tilesim's truth.jsonl, and an SVG plot of odometry alone, raw vision, fused and truth with
// zoomed insets of the start and the end (like the thesis's figures 37-39 and 48).
#include <optional>
#include <string>
#include <vector>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

struct TimedPose {
  double t = 0;
  Pose2 pose;
};


struct ErrorStats {
  long n = 0;              // poses compared (inside the truth's time span)
  double rms = 0;          // position error, m
  double max = 0;
  double final = 0;        // at the last compared pose
  double theta_rms = 0;    // heading error, rad
  double theta_max = 0;
  double final_theta = 0;
};
ErrorStats trajectory_errors(const std::vector<TimedPose>& traj, const OdometryTrack& truth);
Json error_stats_json(const ErrorStats& s);
// The largest position step between consecutive poses (m).
double max_step(const std::vector<TimedPose>& traj);
// The largest jump of a trajectory against its odometry: for consecutive poses p_i, p_i+1 the
// distance between p_i+1 and p_i moved by the odometry increment between their times (m), i.e.
// the correction the filter applied in one step. Pairs outside the odometry's span are skipped.
double max_jump(const std::vector<TimedPose>& traj, const OdometryTrack& odom);

struct TrajectoryPlotData {
  std::vector<TimedPose> odometry;  // odometry alone, in the world frame
  std::vector<TimedPose> vision;    // raw trusted vision poses (x and y trusted)
  std::vector<TimedPose> fused;
  std::vector<TimedPose> truth;     // empty: no truth
  std::string title = "tilefuse trajectory";
  std::string subtitle;
  double inset_half_width = 0.05;   // m: the zoomed views show +-this around start and end
};
// Writes the SVG picture atomically (throws IoError).
void write_trajectory_plot(const std::string& path, const TrajectoryPlotData& d);

}  // namespace tileloc
