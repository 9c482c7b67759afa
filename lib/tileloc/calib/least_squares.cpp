#include "tileloc/calib/least_squares.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tileloc {

LmResult levenberg_marquardt(const ResidualFn& residuals, Eigen::VectorXd p, const std::vector<int>& idx,
                             int iterations) {
  const int nf = static_cast<int>(idx.size());
  Eigen::VectorXd r;
  residuals(p, r);
  const int nres = static_cast<int>(r.size());
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  bool conv = false;
  for (int it = 0; it < iterations; ++it) {
    Eigen::MatrixXd J(nres, nf);
    for (int k = 0; k < nf; ++k) {
      Eigen::VectorXd pp = p;
      const double h = 1e-7 * std::max(1.0, std::abs(p[idx[k]]));
      pp[idx[k]] += h;
      Eigen::VectorXd r2;
      residuals(pp, r2);
      J.col(k) = (r2 - r) / h;
    }
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 12; ++tries) {
      Eigen::MatrixXd A = JtJ;
      for (int k = 0; k < nf; ++k) A(k, k) += lambda * std::max(JtJ(k, k), 1e-12);
      const Eigen::VectorXd dp = A.ldlt().solve(-g);
      Eigen::VectorXd pn = p;
      for (int k = 0; k < nf; ++k) pn[idx[k]] += dp[k];
      Eigen::VectorXd rn;
      residuals(pn, rn);
      const double cn = rn.allFinite() ? rn.squaredNorm() : std::numeric_limits<double>::infinity();
      if (cn < cost) {
        const double rel = (cost - cn) / std::max(cost, 1e-30);
        p = pn;
        r = rn;
        cost = cn;
        lambda = std::max(lambda * 0.3, 1e-12);
        improved = true;
        if (rel < 1e-12 || dp.norm() < 1e-12) conv = true;
        break;
      }
      lambda *= 10;
    }
    if (!improved || conv) {
      conv = true;
      break;
    }
  }
  return {p, cost, conv};
}

}  // namespace tileloc
