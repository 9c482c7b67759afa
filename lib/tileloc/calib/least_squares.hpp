#pragma once
// Levenberg-Marquardt on a residual function with a forward-difference Jacobian over a subset of
// the parameters: the calibration's model fits (the planar model, the mounted camera).
#include <functional>
#include <vector>

#include <Eigen/Dense>

namespace tileloc {

using ResidualFn = std::function<void(const Eigen::VectorXd& p, Eigen::VectorXd& r)>;

struct LmResult {
  Eigen::VectorXd p;
  double cost = 0;  // sum of squared residuals at p (inf when never finite)
  bool converged = false;
};
// Minimizes |r(p)|^2 over the entries `free` of p (the others stay fixed), at most `iterations`
// steps; steps that give non-finite residuals are refused.
LmResult levenberg_marquardt(const ResidualFn& residuals, Eigen::VectorXd p, const std::vector<int>& free,
                             int iterations = 200);

}  // namespace tileloc
