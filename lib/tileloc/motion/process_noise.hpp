#pragma once
// The odometry error model shared by tilefuse's filter and tilematch's tracking mode, its
// parameter file, and its estimation from a run with ground truth (`tilefuse --learn-noise`).
//
// Model: one odometry increment u = (dx, dy, dtheta), in the robot frame of its start, with
// d = |(dx, dy)|, has the covariance diag(forward * d, lateral * d, turn * |dtheta| +
// heading_drift * d) in that frame (a random walk in distance travelled and angle turned). No
// motion adds no noise. A pose and its covariance are carried through a sequence of increments
// by propagate_pose(), the prediction step of an extended Kalman filter.
//
// File (JSON document, SI units; tileloc-records(5)):
//   {"version":1, "forward":m^2/m, "lateral":m^2/m, "turn":rad^2/rad, "heading_drift":rad^2/m,
//    optional "learned":{...} (provenance written by tilefuse --learn-noise, ignored on load)}
#include <array>
#include <string>

#include <Eigen/Core>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

struct ProcessNoise {
  double forward = 1e-4;        // m^2 per m travelled (1 cm per sqrt(m))
  double lateral = 2.5e-5;      // m^2 per m travelled (5 mm per sqrt(m))
  double turn = 1e-4;           // rad^2 per rad turned (0.57 deg per sqrt(rad))
  double heading_drift = 1e-5;  // rad^2 per m travelled (0.18 deg per sqrt(m))

  // Missing fields keep their defaults; every value must be finite and >= 0. Throws InputError
  // naming the file and field.
  static ProcessNoise from_json(const Json& doc, const std::string& name = "<noise>");
  // The four variances in file order (forward, lateral, turn, heading_drift), for code that
  // treats them alike.
  std::array<double*, 4> fields() { return {&forward, &lateral, &turn, &heading_drift}; }
  static ProcessNoise load(const std::string& path);
  Json to_json() const;
};

// The EKF prediction through one increment u: x <- x (+) u, P <- F P F^T + G Q(u) G^T.
void propagate_pose(Eigen::Vector3d& x, Eigen::Matrix3d& P, const Pose2& u, const ProcessNoise& q);

// Propagates P (not the pose) along the odometry between times t0 < t1, one increment per
// odometry sample in between (so a path that turns and comes back accrues its whole turn), the
// pose starting at `start` (world). t0/t1 must lie in the track's span.
Eigen::Matrix3d propagate_along(const OdometryTrack& odom, double t0, double t1, const Pose2& start,
                                const Eigen::Matrix3d& P0, const ProcessNoise& q);

// ---- estimation ------------------------------------------------------------------------------

struct NoiseLearnOptions {
  double segment = 1.0;  // s: length of the compared stretches (about the interval between the
                         // vision measurements the model will bridge)
};

struct NoiseLearnResult {
  ProcessNoise noise;
  double segment = 0;        // s, the stretch length used
  long segments = 0;         // stretches compared
  double distance = 0;       // m travelled over them
  double turned = 0;         // rad turned over them
  // RMS of the increment errors over the stretches (robot frame of each stretch's start)
  double rms_forward = 0, rms_lateral = 0, rms_theta = 0;
  Json report() const;       // the "learned" object of the file
};

// Compares the odometry increments with the true ones over consecutive stretches of
// opt.segment seconds (times where both tracks are defined) and fits the model's variances to the
// squared errors by least squares with non-negative coefficients (forward and lateral against
// the distance; the heading against the angle turned and the distance). The errors include the
// odometry's systematic part (wheel radius and wheelbase errors), which over one stretch acts
// as noise. Throws InputError when the tracks overlap in fewer than 3 stretches.
NoiseLearnResult learn_process_noise(const OdometryTrack& odom, const OdometryTrack& truth,
                                     const NoiseLearnOptions& opt = {});

}  // namespace tileloc
