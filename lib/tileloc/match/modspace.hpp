#pragma once
// Mod space (thesis section 4.6): the windowed Hough space folded modulo the tile period,
//   M(r, phi) = sum_n w_n H(r + n P, phi),  r in [0, P),
// partition n = the rho band [n P, (n+1) P) over the whole angle window, with the normalization
//   w_n = alpha / L_n + (1 - alpha) / G   (L_n = max of H in band n, G = the global max),
// so that with alpha = 0.5 the strongest line scores 1 and every band's strongest line >= 0.5:
// two true grid lines outweigh one strong distracter. Empty bands are skipped.
// Also: the cyclic smoothing and sub-cell peak helpers used on the confidence functions.
#include <vector>

#include "tileloc/match/hough.hpp"

namespace tileloc {

struct ModSpace {
  double period = 0;   // P (m)
  int nr = 0;          // r bins: r_j = j * (P / nr), bin j covers [j, j+1) * P / nr
  int nphi = 0;        // angle bins (as in the Hough window)
  std::vector<float> m;  // nphi x nr
  double r_step() const { return period / nr; }
  const float* row(int k) const { return m.data() + static_cast<size_t>(k) * nr; }
  float at(int k, int j) const { return m[static_cast<size_t>(k) * nr + j]; }
};

// The number of rho bins per period for a wanted bin size: round(P / cell), at least 1.
int bins_per_period(double period, double cell);

// Folds H (whose rho_step must be period / nr) into mod space. alpha in [0, 1].
// Throws std::invalid_argument when the Hough binning does not divide the period.
void fold_modspace(const HoughWindow& h, double period, int nr, double alpha, ModSpace& out);
ModSpace fold_modspace(const HoughWindow& h, double period, int nr, double alpha);

// C(phi_k) = max over r of M(r, phi_k), for every angle bin; with smooth_bins > 1 each row is
// first smoothed cyclically (smooth_cyclic), so that the two edges of one grout line count together
// (they are not quite parallel to the line: their offset grows with distance as the image blur
// covers more floor, and unsmoothed the best heading aligns one edge instead of the line).
std::vector<double> heading_confidence(const ModSpace& ms, double smooth_bins = 0);

// Cyclic smoothing with a normalized triangular kernel of half-width `half_bins` (fractional
// allowed; <= 1 leaves the function unchanged).
std::vector<double> smooth_cyclic(const std::vector<double>& f, double half_bins);

// Index of the maximum (first one on ties).
size_t argmax(const std::vector<double>& f);
// Sub-sample peak position by a parabola through the maximum and its neighbours; cyclic
// wraps the neighbours (result in [0, n)); non-cyclic keeps an edge maximum at the edge.
double parabolic_peak(const std::vector<double>& f, size_t i, bool cyclic);

}  // namespace tileloc
