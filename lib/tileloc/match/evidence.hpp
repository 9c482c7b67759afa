#pragma once
// What the matcher measures about a match beyond its confidence functions: the evidence of its
// two line families and the uncertainty of its refined pose. tilematch writes them into the match
// record; tilecred (cred/credibility.hpp) reads them to decide whether to trust the pose.
#include <array>
#include <limits>
#include <string>

#include "tileloc/core/geometry.hpp"

namespace tileloc {

// What tilematch measured on the edge points of a match's two line families, beyond the
// confidence functions (NaN when absent):
// - the grid-line contrast (match.refine.contrast_x/y); the heading rests on both families, so
//   its contrast is the smaller one;
// - the edge polarity (match.refine.polarity_x/y, in [-1, 1]): +1 when the gradients at every
//   fitted edge point away from the line's centre (lines darker than the tiles), -1 when towards
//   it. A fit that sits on the wrong pair of edges (one edge of the grout line and clutter, or
//   both edges of a light strip) shows the wrong sign.
struct LineEvidence {
  double contrast_x = std::numeric_limits<double>::quiet_NaN();
  double contrast_y = std::numeric_limits<double>::quiet_NaN();
  double polarity_x = std::numeric_limits<double>::quiet_NaN();
  double polarity_y = std::numeric_limits<double>::quiet_NaN();
  // The photometric refinement's median grout-dip depth per family (match.photometric.depth_x/y,
  // gray levels times mm); NaN when it did not succeed.
  double depth_x = std::numeric_limits<double>::quiet_NaN();
  double depth_y = std::numeric_limits<double>::quiet_NaN();
  double contrast_theta() const;  // min(x, y); NaN when either is NaN
  // The grout-depth balance of x and y: {depth_x / depth_y, depth_y / depth_x}; NaN unless both
  // depths are positive and finite.
  std::array<double, 2> depth_balance() const;
  // The depth each axis's depth_min test uses: x, y their family's, theta the deeper of the two
  // (NaN when that is not a positive finite number).
  std::array<double, 3> axis_depths() const;
};

// The uncertainty of a match's refined pose from its least-squares fit, each edge of a grout
// line taken as one independent sample (match.cpp, fit_sigmas): standard errors (tilematch's
// match.refine.sigma_x/y in m, sigma_theta in rad) and error correlations; NaN when absent.
struct FitUncertainty {
  // standard errors
  double x = std::numeric_limits<double>::quiet_NaN();
  double y = std::numeric_limits<double>::quiet_NaN();
  double theta = std::numeric_limits<double>::quiet_NaN();
  // correlation coefficients of the x, y, theta errors (match.refine.corr_xy/xtheta/ytheta)
  double xy = std::numeric_limits<double>::quiet_NaN();
  double xtheta = std::numeric_limits<double>::quiet_NaN();
  double ytheta = std::numeric_limits<double>::quiet_NaN();
  // from the photometric refinement (photometric.hpp) rather than the edge fit: the variance
  // model scales it by its own factor
  bool photometric = false;
  // A fit whose errors are perfectly correlated (|r| >= 1, e.g. one line family with a single
  // line: its offset and the heading are one unknown) has no usable correlations: all three
  // become NaN, as for a fit that has none (rounding otherwise leaves 1 + 2e-16, which no
  // reader accepts as a correlation).
  void drop_degenerate_correlations();
};

// Which way the floor's grout lines differ from the tiles in brightness, for the edge polarity:
// darker (the usual joint), lighter, or found per match (auto: the sign of the two families'
// polarities' sum, so that one family whose fit sits on the wrong edges still shows).
enum class GroutPolarity { automatic, dark, light };
std::string to_string(GroutPolarity g);
// "auto", "dark", "light"; throws std::invalid_argument otherwise.
GroutPolarity parse_grout_polarity(const std::string& s);

// The polarities oriented to the floor's grout, per axis (x, y, theta): positive = edges as the
// grout's. Theta takes the larger of x and y: one family of true grout lines fixes the heading,
// and a family fitted to the wrong edges of its lines still lies parallel to them. NaN when either
// family has none.
std::array<double, 3> oriented_polarity(const LineEvidence& e, GroutPolarity grout);
// The sign that orients a match's two polarities to the floor's grout: +1 for dark grout, -1 for
// light, and for automatic the sign of their sum (+1 at 0).
double grout_sign(double polarity_x, double polarity_y, GroutPolarity grout);

// The prior a match was made against with the covariance of its error (row-major x, y, theta;
// m^2, m rad, rad^2), as tilematch's tracking mode carries it along the odometry.
struct PriorWithCovariance {
  Pose2 pose;
  std::array<double, 9> cov{};
};

}  // namespace tileloc
