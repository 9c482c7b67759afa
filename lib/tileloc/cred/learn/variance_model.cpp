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

namespace tileloc::learn_detail {

// The variance model var = scale * sigma^p * contrast^q (times f where sigma is the photometric
// refinement's), fitted to the errors e of the good trusted measurements by maximum likelihood
// (e ~ N(0, var)): log var is linear in (1, log sigma, log contrast, photometric), the Gaussian
// log-likelihood is concave in those coefficients, and Newton's method (step H^-1 g with
// H = S (e^2 / var) x x^T, g = S x (e^2 / var - 1), the logs taken about their means) converges
// in a few steps. (Fisher scoring, H's expectation S x x^T in its place, zigzagged for 100 steps
// on the heavy-tailed heading errors of a benchmark fold and the fit was discarded.) Why exponents and not only a
// scale of sigma^2: on the tilesim presets the errors grow faster than the fit's sigma between
// floors (noise: squared errors 7-23 times sigma^2, blur 2-4 times), and a low grid-line contrast
// (faint or hidden grout) means larger errors for the same sigma. Learned on seeds 2 and 3 and
// scored on seeds 1, 4 and 5, the log-likelihood per frame (x, y, theta summed) rose by 0.21
// nats over the scale alone, and 42 instead of 31 of the 63 per-run ratios of assigned variance
// to squared error came within 2x. Why a factor for the photometric sigma: it comes from another
// estimator (a least-squares fit of the grout lines' brightness profiles, not of edge points),
// and relates to the errors by another scale. With fit_exponents off, or when sigma (the
// contrast) does not vary over the measurements, its exponent is held at 2 (0); with both held
// the scale is sum e^2 / sum sigma^2 (over the edge fits' measurements when there are both
// kinds, the factor the same ratio's over the photometric ones), the assigned variances adding
// up to the squared errors. The factor is fitted only when both kinds are present. A fit that
// does not converge or leaves +-kMaxVarianceExponent holds both exponents.
VarianceModel fit_variance_model(const std::vector<double>& e, const std::vector<double>& sigma,
                                 const std::vector<double>& contrast, const std::vector<char>& photometric,
                                 bool fit_exponents) {
  VarianceModel m;
  const size_t n = e.size();
  double se[2] = {0, 0}, ss[2] = {0, 0};
  size_t count[2] = {0, 0};
  for (size_t i = 0; i < n; ++i) {
    const int k = photometric[i] ? 1 : 0;
    se[k] += e[i] * e[i], ss[k] += sigma[i] * sigma[i], ++count[k];
  }
  const bool both = count[0] > 0 && count[1] > 0;
  m.scale = both ? se[0] / ss[0] : (se[0] + se[1]) / (ss[0] + ss[1]);
  if (both) m.photometric_factor = (se[1] / ss[1]) / m.scale;
  m.sigma_rms = n ? std::sqrt((ss[0] + ss[1]) / static_cast<double>(n)) : 0.0;
  if (!fit_exponents || n < 3) return m;
  std::vector<double> ls(n), lc(n), lp(n);
  bool contrasts = true;
  for (size_t i = 0; i < n; ++i) {
    ls[i] = std::log(sigma[i]);
    contrasts &= std::isfinite(contrast[i]) && contrast[i] > 0;
    lc[i] = contrasts ? std::log(contrast[i]) : 0.0;
    lp[i] = photometric[i] ? 1.0 : 0.0;
  }
  if (!contrasts) std::fill(lc.begin(), lc.end(), 0.0);
  // The logs about their means, so that the scale's coefficient does not move with the
  // exponents (log sigma is about -7 for a heading in radians: uncentred, the intercept and the
  // exponent are correlated to 1 - 1e-4 and the steps along that direction are long and slow).
  const double ls_mean = std::accumulate(ls.begin(), ls.end(), 0.0) / static_cast<double>(n);
  const double lc_mean = std::accumulate(lc.begin(), lc.end(), 0.0) / static_cast<double>(n);
  for (size_t i = 0; i < n; ++i) ls[i] -= ls_mean, lc[i] -= lc_mean;
  auto spread = [n](const std::vector<double>& v) {
    const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(n);
    double s2 = 0;
    for (double x : v) s2 += (x - mean) * (x - mean);
    return std::sqrt(s2 / static_cast<double>(n));
  };
  const bool free_p = spread(ls) > 1e-3, free_q = contrasts && spread(lc) > 1e-3;  // 0.1% relative
  if (!free_p && !free_q && !both) return m;
  // coefficients b = (log scale at the mean logs, p, q, log f); a held one keeps its value
  using Vec4 = Eigen::Vector4d;
  Vec4 b(std::log(m.scale) + 2.0 * ls_mean, 2.0, 0.0, std::log(m.photometric_factor));
  const std::array<bool, 4> free{true, free_p, free_q, both};
  auto nll = [&](const Vec4& c) {
    double s = 0;
    for (size_t i = 0; i < n; ++i) {
      const double lv = c[0] + c[1] * ls[i] + c[2] * lc[i] + c[3] * lp[i];
      s += lv + e[i] * e[i] * std::exp(-lv);
    }
    return s;
  };
  // a held coefficient's row and column of a matrix: the identity's
  auto hold = [&](Eigen::Matrix4d& M) {
    for (int k = 0; k < 4; ++k)
      if (!free[k]) M.row(k).setZero(), M.col(k).setZero(), M(k, k) = 1;
  };
  // F: the Hessian's expectation S x x^T (Fisher scoring), for when the Hessian is singular; it
  // does not depend on the coefficients
  Eigen::Matrix4d F = Eigen::Matrix4d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Vec4 x(1.0, ls[i], lc[i], lp[i]);
    F += x * x.transpose();
  }
  hold(F);
  const Eigen::LDLT<Eigen::Matrix4d> fisher(F);
  double f = nll(b);
  bool converged = false;
  for (int it = 0; it < 100 && !converged; ++it) {
    // H: the Hessian of the negative log-likelihood (times 2), S (e^2 / var) x x^T
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    Vec4 g = Vec4::Zero();
    for (size_t i = 0; i < n; ++i) {
      const Vec4 x(1.0, ls[i], lc[i], lp[i]);
      const double r = e[i] * e[i] * std::exp(-b.dot(x));
      g += x * (r - 1);
      H += r * x * x.transpose();
    }
    hold(H);
    for (int k = 0; k < 4; ++k)
      if (!free[k]) g[k] = 0;
    const Eigen::LDLT<Eigen::Matrix4d> newton(H);
    const bool use_newton = newton.info() == Eigen::Success && newton.isPositive() && newton.vectorD().minCoeff() > 1e-12 * H.trace();
    const Vec4 step = use_newton ? Vec4(newton.solve(g)) : Vec4(fisher.solve(g));
    if (!step.allFinite()) break;
    // the Newton decrement: about twice the log-likelihood a full step would still gain
    const double decrement = g.dot(step);
    if (decrement < 1e-10) {
      converged = true;
      break;
    }
    double t = 1;  // halve the step until the likelihood rises
    bool moved = false;
    while (t > 1e-6) {
      const double ft = nll(b + t * step);
      if (ft <= f) {
        b += t * step;
        f = ft;
        moved = true;
        break;
      }
      t *= 0.5;
    }
    if (!moved) {  // no step helps: at the optimum to rounding, or a fit that went wrong
      converged = decrement < 1e-6;
      break;
    }
  }
  if (!converged || !b.allFinite() || std::abs(b[1]) > kMaxVarianceExponent || std::abs(b[2]) > kMaxVarianceExponent) {
    m.note = "the variance model's exponents did not fit (sigma " + fmt(b[1]) + ", contrast " + fmt(b[2]) +
             "): kept the scale of sigma^2";
    return m;
  }
  m.scale = std::exp(b[0] - b[1] * ls_mean - b[2] * lc_mean);
  m.sigma_exponent = b[1];
  m.contrast_exponent = b[2];
  m.photometric_factor = std::exp(b[3]);
  return m;
}

}  // namespace tileloc::learn_detail
