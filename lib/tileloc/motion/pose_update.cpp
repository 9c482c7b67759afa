#include "tileloc/motion/pose_update.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace tileloc {

namespace {
using MatX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, 3, 3>;
using VecX = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1>;
using MatXX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;

// The used axes' selection H, innovation y and measurement covariance R.
struct Innovation {
  int k = 0;
  MatX3 H;
  VecX y;
  MatXX R;
};

Innovation innovation(const Eigen::Vector3d& x, const Pose2& zp, const std::array<bool, 3>& use,
                      const Eigen::Matrix3d& Rfull) {
  Innovation v;
  int axes[3];
  for (int a = 0; a < 3; ++a)
    if (use[static_cast<size_t>(a)]) axes[v.k++] = a;
  if (v.k == 0) return v;
  const double z[3] = {zp.x, zp.y, zp.theta};
  v.H = MatX3::Zero(v.k, 3);
  v.y.resize(v.k);
  v.R.resize(v.k, v.k);
  for (int i = 0; i < v.k; ++i) {
    const int a = axes[i];
    v.H(i, a) = 1;
    v.y(i) = a == 2 /* theta */ ? angle_diff(z[a], x(a)) : z[a] - x(a);
    for (int j = 0; j < v.k; ++j) v.R(i, j) = Rfull(a, axes[j]);
  }
  return v;
}
}  // namespace

double pose_innovation_distance2(const Eigen::Vector3d& x, const Eigen::Matrix3d& P, const Pose2& z,
                                 const std::array<bool, 3>& use, const Eigen::Matrix3d& R) {
  const Innovation v = innovation(x, z, use, R);
  if (v.k == 0) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::LDLT<MatXX> ldlt(v.H * P * v.H.transpose() + v.R);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) return std::numeric_limits<double>::quiet_NaN();
  return v.y.dot(ldlt.solve(v.y));
}

bool pose_measurement_update(Eigen::Vector3d& x, Eigen::Matrix3d& P, const Pose2& z, const std::array<bool, 3>& use,
                             const Eigen::Matrix3d& R, double gate, double* d2) {
  const Innovation v = innovation(x, z, use, R);
  if (d2) *d2 = 0;
  if (v.k == 0) return false;
  const Eigen::LDLT<MatXX> ldlt(v.H * P * v.H.transpose() + v.R);
  const double dist2 = v.y.dot(ldlt.solve(v.y));
  if (d2) *d2 = dist2;
  if (gate > 0 && !(dist2 <= gate * gate)) return false;
  const Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3> K = ldlt.solve(v.H * P).transpose();
  x += K * v.y;
  x(2) = wrap_angle(x(2));
  const Eigen::Matrix3d IKH = Eigen::Matrix3d::Identity() - K * v.H;
  P = IKH * P * IKH.transpose() + K * v.R * K.transpose();
  P = 0.5 * (P + P.transpose()).eval();
  return true;
}

}  // namespace tileloc
