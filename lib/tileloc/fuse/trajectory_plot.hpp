#pragma once
// Trajectory comparisons and pictures for tilefuse: error statistics of a trajectory against
// tilesim's truth.jsonl, and an SVG plot of odometry alone, raw vision, fused and truth with
// zoomed insets of the start and the end (like the thesis's figures 37-39 and 48).
#include <optional>
#include <string>
#include <vector>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/error_stats.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

struct TimedPose {
  double t = 0;
  Pose2 pose;
};


// Errors of the poses compared with the truth (those inside its time span), in time order: `last`
// is the final pose's error.
struct TrajectoryErrors {
  ErrorStats position;  // m
  ErrorStats heading;   // rad, absolute
};
TrajectoryErrors trajectory_errors(const std::vector<TimedPose>& traj, const OdometryTrack& truth);
// {n, rms, max, final, theta_rms, theta_max, final_theta}: the tilefuse report's form.
Json error_stats_json(const TrajectoryErrors& s);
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
