#include "tileloc/cred/learn/internal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Dense>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/order_stats.hpp"
#include "tileloc/plot/svg_plot.hpp"

namespace tileloc {

using namespace learn_detail;

// ---- samples -----------------------------------------------------------------------------

CredSample make_sample(const Json& rec, const Where& w, const Pose2& truth, const LabelOptions& opt,
                       const CredibilityParams& scoring) {
  const MatchView m = read_match(rec, w);
  CredSample s;
  s.where = w;
  if (const Json* f = find_field(rec, "frame"); f && f->is_number_integer()) s.frame = f->get<long long>();
  s.ok = m.ok && m.has_conf;
  s.truth = {truth.x, truth.y, truth.theta};
  s.rms.fill(kNaN);
  s.mse.fill(kNaN);
  s.contrast = {m.evidence.contrast_x, m.evidence.contrast_y, m.evidence.contrast_theta()};
  s.polarity = oriented_polarity(m.evidence, scoring.grout);
  s.rival.fill(kNaN);
  s.rival_full.fill(kNaN);
  s.sigma = {m.uncertainty.x, m.uncertainty.y, m.uncertainty.theta};
  s.photometric = m.uncertainty.photometric;
  s.depth = {m.evidence.depth_x, m.evidence.depth_y};
  if (std::isfinite(m.uncertainty.xy) && std::isfinite(m.uncertainty.xtheta) && std::isfinite(m.uncertainty.ytheta))
    s.correlation = std::array<double, 3>{m.uncertainty.xy, m.uncertainty.xtheta, m.uncertainty.ytheta};
  s.prior = m.prior;
  s.est.fill(kNaN);
  s.err.fill(kNaN);
  s.world_err.fill(kNaN);
  s.good.fill(false);
  s.bad.fill(false);
  if (m.has_conf) {
    const ConfidenceFunction* fs[3] = {&m.x, &m.y, &m.theta};
    const AxisCredibilityParams* ps[3] = {&scoring.x, &scoring.y, &scoring.theta};
    // the rivals as assess_match() looks for them (within the prior's reach when it has a covariance)
    const std::array<double, 3> window = rival_windows(m.prior ? &m.prior->cov : nullptr, m.uncertainty, scoring.prior_gate);
    for (int a = 0; a < 3; ++a) {
      const AxisCredibility ac = assess_axis(*fs[a], s.contrast[a], *ps[a], window[a]);
      s.rms[a] = ac.rms;
      s.mse[a] = ac.mse;
      s.rival[a] = ac.rival;
      s.rival_full[a] = std::isinf(window[a]) ? ac.rival : assess_axis(*fs[a], s.contrast[a], *ps[a]).rival;
    }
  }
  if (!s.ok) return s;
  s.est = {m.pose.x, m.pose.y, m.pose.theta};
  s.world_err = {m.pose.x - truth.x, m.pose.y - truth.y, angle_diff(m.pose.theta, truth.theta)};
  if (opt.world_error) {
    s.err = s.world_err;
  } else {
    const double sym = opt.grid.square() ? 0.5 * kPi : kPi;
    s.err = {cyclic_diff(m.pose.x, truth.x, opt.grid.period_x), cyclic_diff(m.pose.y, truth.y, opt.grid.period_y),
             cyclic_diff(m.pose.theta, truth.theta, sym)};
  }
  const double tol[3] = {opt.good_x, opt.good_y, opt.good_theta};
  const double bad[3] = {opt.bad_x, opt.bad_y, opt.bad_theta};
  for (int a = 0; a < 3; ++a) {
    s.good[a] = std::abs(s.err[a]) <= tol[a];
    s.bad[a] = std::abs(s.err[a]) > (std::isfinite(bad[a]) ? std::max(bad[a], tol[a]) : tol[a]);
  }
  return s;
}

}  // namespace tileloc
