#pragma once
// The Kalman measurement step for a direct measurement z of some axes of a world pose
// (x, y, theta), shared by tilefuse's filter (Fusion::update), tilematch's tracker (anchoring on
// the prior updated with a trusted match) and the credibility test's prior gate (the distance
// alone). On the axes in `use`: innovation y = z - x (heading wrapped), S = P + R, squared
// Mahalanobis distance y^T S^-1 y.
#include <array>

#include <Eigen/Core>

#include "tileloc/core/geometry.hpp"

namespace tileloc {

// The squared Mahalanobis distance of z from (x, P) on the axes in `use`, with measurement
// covariance R (only those axes' entries are read); NaN when no axis is used or S is not
// positive definite.
double pose_innovation_distance2(const Eigen::Vector3d& x, const Eigen::Matrix3d& P, const Pose2& z,
                                 const std::array<bool, 3>& use, const Eigen::Matrix3d& R);

// The update of (x, P) with z on the axes in `use` (Joseph form). Returns false and changes
// nothing when no axis is used, or when gate > 0 and the distance exceeds it; *d2 gets the
// squared distance (0 when no axis is used).
bool pose_measurement_update(Eigen::Vector3d& x, Eigen::Matrix3d& P, const Pose2& z, const std::array<bool, 3>& use,
                             const Eigen::Matrix3d& R, double gate, double* d2 = nullptr);

}  // namespace tileloc
