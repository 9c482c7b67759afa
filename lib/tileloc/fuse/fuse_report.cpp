#include "tileloc/fuse/fuse_report.hpp"

#include <algorithm>
#include <sstream>
#include <vector>

#include "tileloc/core/log.hpp"
#include "tileloc/core/units.hpp"
#include "tileloc/fuse/trajectory_plot.hpp"

namespace tileloc {

namespace {
std::string mm(double m) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(1);
  o << m * 1000 << " mm";
  return o.str();
}
std::string deg(double r) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  o << rad2deg(r) << " deg";
  return o.str();
}
std::string stats_line(const std::string& what, const TrajectoryErrors& s) {
  return what + ": RMS " + mm(s.position.rms) + ", max " + mm(s.position.max) + ", final " + mm(s.position.last) +
         "; heading RMS " + deg(s.heading.rms) + ", final " + deg(s.heading.last) + " (" +
         std::to_string(s.position.n) + " poses)";
}
std::vector<TimedPose> timed(const std::vector<FusedState>& v) {
  std::vector<TimedPose> o;
  for (const auto& s : v) o.push_back({s.t, s.pose});
  return o;
}
}  // namespace

Json fuse_report(const FuseRun& run, const std::optional<OdometryTrack>& truth, const std::string& plot_path) {
  const auto& c = run.counts;
  log_info(std::to_string(c.odometry) + " odometry samples, " + std::to_string(c.measurements) +
           " measurements: " + std::to_string(c.applied) + " applied, " + std::to_string(c.gated) + " gated, " +
           std::to_string(c.untrusted) + " untrusted, " + std::to_string(c.too_old) + " too old, " +
           std::to_string(c.outside_odometry) + " outside the odometry, " + std::to_string(c.before_init) +
           " before the start; " + std::to_string(c.rewinds) + " rewinds, " +
           std::to_string(c.gate_resets) + " gate resets; " + std::to_string(run.written) +
           " poses written");

  std::vector<TimedPose> odo_world;
  if (run.world_from_odom)
    for (const auto& s : run.odometry) odo_world.push_back({s.t, run.world_from_odom->compose(s.pose)});
  const auto fused = timed(run.fused);
  Json rep;
  rep["version"] = kRecordVersion;
  rep["counts"] = counts_json(c);
  rep["skipped"] = run.skipped;
  rep["written"] = run.written;
  OdometryTrack odo_track;
  for (const auto& s : run.odometry) odo_track.push(s);
  const double jump = max_jump(fused, odo_track);
  rep["max_step"] = max_step(fused);
  rep["max_jump"] = jump;
  if (truth) {
    const auto eo = trajectory_errors(odo_world, *truth);
    const auto ef = trajectory_errors(fused, *truth);
    rep["odometry"] = error_stats_json(eo);
    rep["fused"] = error_stats_json(ef);
    log_info(stats_line("odometry alone", eo));
    log_info(stats_line("fused", ef));
    log_info("largest correction between consecutive fused poses: " + mm(jump));
  }
  if (!plot_path.empty()) {
    TrajectoryPlotData d;
    d.odometry = odo_world;
    d.fused = fused;
    for (const auto& m : run.measurements)
      if (m.ok && m.trusted[0] && m.trusted[1]) d.vision.push_back({m.t, m.pose});
    if (truth)
      for (std::size_t i = 0; i < truth->size(); ++i)
        d.truth.push_back({(*truth)[i].t, (*truth)[i].pose});
    if (truth) {
      const auto eo = trajectory_errors(odo_world, *truth);
      const auto ef = trajectory_errors(fused, *truth);
      d.inset_half_width = std::clamp(4 * std::max(ef.position.last, ef.position.rms), 0.02, 0.15);
      d.subtitle = "final error: odometry alone " + mm(eo.position.last) + ", fused " + mm(ef.position.last) + "; fused RMS " +
                   mm(ef.position.rms);
    }
    write_trajectory_plot(plot_path, d);
  }
  return rep;
}

}  // namespace tileloc
