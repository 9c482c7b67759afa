#include "tileloc/fuse/trajectory_plot.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tileloc/core/errors.hpp"
#include "tileloc/plot/svg_plot.hpp"

namespace tileloc {

TrajectoryErrors trajectory_errors(const std::vector<TimedPose>& traj, const OdometryTrack& truth) {
  std::vector<double> e, et;
  for (const auto& p : traj) {
    const auto q = truth.interpolate(p.t);
    if (!q) continue;
    e.push_back(std::hypot(p.pose.x - q->x, p.pose.y - q->y));
    et.push_back(std::abs(angle_diff(p.pose.theta, q->theta)));
  }
  return {error_stats(std::move(e)), error_stats(std::move(et))};
}

Json error_stats_json(const TrajectoryErrors& s) {
  Json j;
  j["n"] = s.position.n;
  j["rms"] = s.position.rms;
  j["max"] = s.position.max;
  j["final"] = s.position.last;
  j["theta_rms"] = s.heading.rms;
  j["theta_max"] = s.heading.max;
  j["final_theta"] = s.heading.last;
  return j;
}

double max_step(const std::vector<TimedPose>& traj) {
  double m = 0;
  for (std::size_t i = 1; i < traj.size(); ++i)
    m = std::max(m, std::hypot(traj[i].pose.x - traj[i - 1].pose.x, traj[i].pose.y - traj[i - 1].pose.y));
  return m;
}

double max_jump(const std::vector<TimedPose>& traj, const OdometryTrack& odom) {
  double m = 0;
  for (std::size_t i = 1; i < traj.size(); ++i) {
    const auto a = odom.interpolate(traj[i - 1].t), b = odom.interpolate(traj[i].t);
    if (!a || !b) continue;
    const Pose2 pred = traj[i - 1].pose.compose(a->between(*b));
    m = std::max(m, std::hypot(traj[i].pose.x - pred.x, traj[i].pose.y - pred.y));
  }
  return m;
}

namespace {
void xy(const std::vector<TimedPose>& v, std::vector<double>& x, std::vector<double>& y) {
  x.clear();
  y.clear();
  for (const auto& p : v) {
    x.push_back(p.pose.x);
    y.push_back(p.pose.y);
  }
}

void add_series(SvgChart& c, const TrajectoryPlotData& d, bool labels) {
  std::vector<double> x, y;
  if (!d.truth.empty()) {
    xy(d.truth, x, y);
    c.polyline(x, y, line_style("#000000", 3.0), labels ? "truth" : "");
  }
  xy(d.odometry, x, y);
  c.polyline(x, y, line_style(kPlotColors[1], 1.5, "5 3"), labels ? "odometry alone" : "");
  xy(d.vision, x, y);
  c.scatter(x, y, point_style(kPlotColors[3], 1.8, "cross", 0.8), labels ? "vision (trusted)" : "");
  xy(d.fused, x, y);
  c.polyline(x, y, line_style(kPlotColors[0], 1.5), labels ? "fused" : "");
}

SvgChart zoom(const TrajectoryPlotData& d, const Pose2& centre, const std::string& name) {
  SvgChart c(300, 300);
  const double h = d.inset_half_width;
  c.title(name).x_range(centre.x - h, centre.x + h).y_range(centre.y - h, centre.y + h).equal_aspect(true).legend(false);
  add_series(c, d, false);
  return c;
}
}  // namespace

void write_trajectory_plot(const std::string& path, const TrajectoryPlotData& d) {
  SvgChart main(900, 700);
  main.title(d.title).x_label("world x (m)").y_label("world y (m)").equal_aspect(true);
  if (!d.subtitle.empty()) main.subtitle(d.subtitle);
  add_series(main, d, true);
  // Zooms centred on the fused trajectory's ends (or the truth's / odometry's without one).
  const auto& ref = !d.fused.empty() ? d.fused : !d.truth.empty() ? d.truth : d.odometry;
  std::vector<SvgChart> charts{main};
  if (!ref.empty()) {
    std::ostringstream hs;
    hs << " (+-" << std::lround(d.inset_half_width * 1000) << " mm)";
    charts.push_back(zoom(d, ref.front().pose, "start" + hs.str()));
    charts.push_back(zoom(d, ref.back().pose, "end" + hs.str()));
  }
  if (charts.size() == 1) {
    main.save(path);
    return;
  }
  // The whole trajectory on the left, the zooms of the start and the end beside it.
  save_svg_grid(path, charts, 3);
}

}  // namespace tileloc
