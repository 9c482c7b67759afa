#include "tileloc/match/modspace.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tileloc {

int bins_per_period(double period, double cell) {
  if (!(period > 0) || !(cell > 0)) throw std::invalid_argument("bins_per_period: period and cell must be positive");
  return std::max(1, static_cast<int>(std::lround(period / cell)));
}

namespace {
inline long floor_div(long a, long b) {
  long q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}
}  // namespace

ModSpace fold_modspace(const HoughWindow& h, double period, int nr, double alpha) {
  ModSpace ms;
  fold_modspace(h, period, nr, alpha, ms);
  return ms;
}

void fold_modspace(const HoughWindow& h, double period, int nr, double alpha, ModSpace& ms) {
  if (nr < 1 || std::abs(h.spec.rho_step * nr - period) > 1e-9 * period)
    throw std::invalid_argument("fold_modspace: Hough rho step does not divide the period");
  ms.period = period;
  ms.nr = nr;
  ms.nphi = h.spec.nphi;
  ms.m.assign(static_cast<size_t>(ms.nphi) * nr, 0.0f);
  if (h.nrho <= 0) return;
  const long n0 = floor_div(h.rho_first, nr);
  const long n1 = floor_div(h.rho_first + h.nrho - 1, nr);
  const size_t nbands = static_cast<size_t>(n1 - n0 + 1);
  // Band maxima over the whole angle window.
  std::vector<uint32_t> L(nbands, 0u);
  const long r0 = h.rho_first - n0 * nr;  // r of column 0 (in [0, nr))
  for (int k = 0; k < h.spec.nphi; ++k) {
    const uint32_t* row = h.row(k);
    int j = 0;
    for (size_t band = 0; band < nbands; ++band) {
      const int jend = std::min<long>(h.nrho, static_cast<long>(band + 1) * nr - r0);
      uint32_t m = L[band];
      for (; j < jend; ++j) m = std::max(m, row[j]);
      L[band] = m;
    }
  }
  const uint32_t G = *std::max_element(L.begin(), L.end());
  if (G == 0) return;
  std::vector<float> wn(nbands, 0.0f);
  for (size_t b = 0; b < nbands; ++b)
    if (L[b] > 0) wn[b] = static_cast<float>(alpha / L[b] + (1.0 - alpha) / G);
  // Fold: bin j has absolute bin a = rho_first + j, r = a mod nr, band = floor(a / nr).
  for (int k = 0; k < h.spec.nphi; ++k) {
    const uint32_t* row = h.row(k);
    float* dst = ms.m.data() + static_cast<size_t>(k) * nr;
    int j = 0;
    for (size_t band = 0; band < nbands; ++band) {
      const int jend = std::min<long>(h.nrho, static_cast<long>(band + 1) * nr - r0);
      const float w = wn[band];
      const long shift = static_cast<long>(band) * nr - r0;  // r of column j = j - shift
      if (w != 0.0f)
        for (; j < jend; ++j) dst[j - shift] += w * static_cast<float>(row[j]);
      j = jend;
    }
  }
}

namespace {
// The normalized taps of smooth_cyclic's triangle, d = -h..h.
std::vector<double> triangle_taps(double half) {
  const int h = static_cast<int>(std::ceil(half)) - 1;  // taps with positive weight: |d| < half
  std::vector<double> k(2 * h + 1);
  double sum = 0;
  for (int d = -h; d <= h; ++d) sum += (k[d + h] = 1.0 - std::abs(d) / half);
  for (double& v : k) v /= sum;
  return k;
}

// out[i] = sum_d k[d + h] f[(i + d) mod n], n >= 1; pad: scratch (n + 2h values).
template <class T>
void smooth_cyclic_into(const T* f, int n, const std::vector<double>& k, std::vector<double>& pad, double* out) {
  const int h = static_cast<int>(k.size() / 2);
  // Pad cyclically once, then a plain convolution.
  pad.resize(static_cast<size_t>(n + 2 * h));
  if (h <= n) {  // the row, with h samples of wrap-around on either side (no division per sample)
    for (int i = 0; i < h; ++i) pad[static_cast<size_t>(i)] = f[n - h + i];
    for (int i = 0; i < n; ++i) pad[static_cast<size_t>(h + i)] = f[i];
    for (int i = 0; i < h; ++i) pad[static_cast<size_t>(h + n + i)] = f[i];
  } else {
    for (int i = -h; i < n + h; ++i) pad[static_cast<size_t>(i + h)] = f[((i % n) + n) % n];
  }
  // Tap by tap over the whole row (a loop the compiler vectorizes); each out[i] still sums its
  // terms in the order d = 0..2h, as a per-sample loop would.
  std::fill(out, out + n, 0.0);
  for (int d = 0; d <= 2 * h; ++d) {
    const double kd = k[static_cast<size_t>(d)];
    const double* p = pad.data() + d;
    for (int i = 0; i < n; ++i) out[i] += kd * p[i];
  }
}
}  // namespace

std::vector<double> heading_confidence(const ModSpace& ms, double smooth_bins) {
  std::vector<double> c(ms.nphi, 0.0);
  if (ms.nr == 0) return c;
  if (!(smooth_bins > 1)) {
    for (int k = 0; k < ms.nphi; ++k) c[k] = *std::max_element(ms.row(k), ms.row(k) + ms.nr);
    return c;
  }
  // one kernel and one pair of buffers for all rows (they are the same size)
  const std::vector<double> taps = triangle_taps(smooth_bins);
  std::vector<double> pad, f(static_cast<size_t>(ms.nr));
  for (int k = 0; k < ms.nphi; ++k) {
    smooth_cyclic_into(ms.row(k), ms.nr, taps, pad, f.data());
    c[k] = *std::max_element(f.begin(), f.end());
  }
  return c;
}

std::vector<double> smooth_cyclic(const std::vector<double>& f, double half) {
  const int n = static_cast<int>(f.size());
  if (half <= 1.0 || n == 0) return f;
  std::vector<double> pad, out(f.size());
  smooth_cyclic_into(f.data(), n, triangle_taps(half), pad, out.data());
  return out;
}

size_t argmax(const std::vector<double>& f) {
  return static_cast<size_t>(std::max_element(f.begin(), f.end()) - f.begin());
}

double parabolic_peak(const std::vector<double>& f, size_t i, bool cyclic) {
  const size_t n = f.size();
  if (n < 3) return static_cast<double>(i);
  double a, b = f[i], c;
  if (cyclic) {
    a = f[(i + n - 1) % n];
    c = f[(i + 1) % n];
  } else {
    if (i == 0 || i + 1 >= n) return static_cast<double>(i);
    a = f[i - 1];
    c = f[i + 1];
  }
  const double den = a - 2 * b + c;
  double d = 0;
  if (den < 0) d = std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
  double p = static_cast<double>(i) + d;
  if (cyclic) {
    if (p < 0) p += static_cast<double>(n);
    if (p >= static_cast<double>(n)) p -= static_cast<double>(n);
  }
  return p;
}

}  // namespace tileloc
