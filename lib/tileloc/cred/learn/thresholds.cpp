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

// ---- threshold search --------------------------------------------------------------------

ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<bool>& good, double margin) {
  struct P {
    double r, m;
  };
  std::vector<P> G, B;
  for (size_t i = 0; i < rms.size(); ++i) {
    if (!std::isfinite(rms[i]) || !std::isfinite(mse[i])) continue;
    (good[i] ? G : B).push_back({rms[i], mse[i]});
  }
  ThresholdChoice c;
  if (G.empty()) return c;  // nothing to trust: 0, 0
  auto by_r = [](const P& a, const P& b) { return a.r < b.r || (a.r == b.r && a.m < b.m); };
  std::sort(G.begin(), G.end(), by_r);
  std::sort(B.begin(), B.end(), by_r);
  // sweep R over the goods' rms values; M = the smallest mse among bads with rms <= R
  size_t best = 0;
  double bestR = -1, bestM = kInf;
  size_t bi = 0;
  double mbad = kInf;
  for (size_t gi = 0; gi < G.size(); ++gi) {
    const double R = G[gi].r;
    if (gi + 1 < G.size() && G[gi + 1].r == R) continue;  // evaluate each distinct R once
    while (bi < B.size() && B[bi].r <= R) mbad = std::min(mbad, B[bi++].m);
    size_t count = 0;
    for (size_t k = 0; k <= gi; ++k)
      if (G[k].m < mbad) ++count;
    if (count > best) {
      best = count;
      bestR = R;
      bestM = mbad;
    }
  }
  if (best == 0) return c;
  // the trusted set's extent
  double Rg = 0, Mg = 0;
  for (const P& g : G)
    if (g.r <= bestR && g.m < bestM) Rg = std::max(Rg, g.r), Mg = std::max(Mg, g.m);
  // Each threshold moves from the trusted goods' extreme into the gap towards the next bad value
  // above it (any bad). Safe: a bad with rms <= R' < Rb has rms <= Rg, so its mse >= bestM > Mg,
  // and every bad mse above Mg is >= Mb > M'.
  double Rb = kInf, Mb = kInf;
  for (const P& b : B) {
    if (b.r > Rg) Rb = std::min(Rb, b.r);
    if (b.m > Mg) Mb = std::min(Mb, b.m);
  }
  // no bad above: the RMS gap ends halfway to a flat function (1), the MSE gap at 4 x Mg
  double R = std::isfinite(Rb) ? Rg + margin * (Rb - Rg) : Rg + margin * 0.5 * std::max(0.0, 1.0 - Rg);
  if (std::isfinite(Rb) && !(R < Rb)) R = Rg;
  double M;
  if (std::isfinite(Mb))
    M = Mg > 0 ? Mg * std::pow(Mb / Mg, margin) : margin * Mb;
  else
    M = Mg > 0 ? Mg * std::pow(4.0, margin) : 0.0;
  if (std::isfinite(Mb) && !(M < Mb)) M = Mg;
  c.rms_max = R;
  c.mse_max = M;
  for (const P& g : G)
    if (g.r <= R && g.m <= M) ++c.trusted_good;
  c.lost_good = G.size() - c.trusted_good;
  return c;
}

ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<double>& contrast, const std::vector<double>& rival,
                                  const std::vector<bool>& good, double margin) {
  return choose_thresholds(rms, mse, contrast, rival, {}, good, margin);
}

ThresholdChoice choose_thresholds(const std::vector<double>& rms, const std::vector<double>& mse,
                                  const std::vector<double>& contrast, const std::vector<double>& rival,
                                  const std::vector<double>& polarity, const std::vector<bool>& good, double margin,
                                  double polarity_quantile) {
  const size_t n = rms.size();
  auto con = [&](size_t i) { return i < contrast.size() && std::isfinite(contrast[i]) ? contrast[i] : 0.0; };
  auto riv = [&](size_t i) { return i < rival.size() && std::isfinite(rival[i]) ? rival[i] : 1.0; };
  // a NaN polarity passes every bound, as when the thresholds are applied
  auto pol = [&](size_t i) { return i < polarity.size() && std::isfinite(polarity[i]) ? polarity[i] : 1.0; };
  auto within = [&](size_t i, double cmin, double qmax, double pmin) {
    return con(i) >= cmin && riv(i) <= qmax && pol(i) >= pmin;
  };
  auto subset = [&](double cmin, double qmax, double pmin, std::vector<double>& r, std::vector<double>& m,
                    std::vector<bool>& g) {
    r.clear(), m.clear(), g.clear();
    for (size_t i = 0; i < n; ++i)
      if (within(i, cmin, qmax, pmin)) r.push_back(rms[i]), m.push_back(mse[i]), g.push_back(good[i]);
  };
  // candidate bounds: the goods' values, thinned to quantiles (the search is quadratic per
  // triple); the polarity, whose goods crowd near its top, gets fewer
  auto candidates = [&](auto value, double none, bool use, size_t max_count) {
    std::vector<double> v;
    if (use)
      for (size_t i = 0; i < n; ++i)
        if (good[i]) v.push_back(value(i));
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    std::vector<double> out{none};
    for (size_t k = 0; k < std::min(max_count, v.size()); ++k)
      out.push_back(v.size() <= max_count ? v[k] : v[k * (v.size() - 1) / (max_count - 1)]);
    return out;
  };
  const bool use_c = std::any_of(contrast.begin(), contrast.end(), [](double v) { return std::isfinite(v) && v > 0; });
  const bool use_q = std::any_of(rival.begin(), rival.end(), [](double v) { return std::isfinite(v); });
  const bool use_p = std::any_of(polarity.begin(), polarity.end(), [](double v) { return std::isfinite(v); });
  const std::vector<double> cs = candidates(con, 0.0, use_c, 32), qs = candidates(riv, 1.0, use_q, 32);
  const std::vector<double> ps = candidates(pol, -1.0, use_p, 12);
  std::vector<double> r, m;
  std::vector<bool> g;
  size_t best = 0;
  double best_c = 0, best_q = 1, best_p = -1;
  ThresholdChoice c;  // the (rms, mse) thresholds within the best bounds
  for (double pb : ps)
    for (double cb : cs)
      for (double qb : qs) {
        subset(cb, qb, pb, r, m, g);
        const ThresholdChoice t = choose_thresholds(r, m, g, margin);
        if (t.trusted_good == 0) continue;
        // ties: the tighter bounds (contrast, then rival, then polarity)
        const bool tighter = cb > best_c || (cb == best_c && (qb < best_q || (qb == best_q && pb > best_p)));
        if (t.trusted_good > best || (t.trusted_good == best && tighter))
          best = t.trusted_good, best_c = cb, best_q = qb, best_p = pb, c = t;
      }
  double cmin = 0, qmax = 1, pmin = -1;
  if (best > 0 && (best_c > 0 || best_q < 1 || best_p > -1)) {
    // the trusted goods' extremes, and the nearest bad values beyond them
    double Cg = kInf, Qg = 0, Pg = kInf;
    for (size_t i = 0; i < n; ++i)
      if (good[i] && within(i, best_c, best_q, best_p) && rms[i] <= c.rms_max && mse[i] <= c.mse_max)
        Cg = std::min(Cg, con(i)), Qg = std::max(Qg, riv(i)), Pg = std::min(Pg, pol(i));
    double Cb = 0, Qb = kInf, Pb = -kInf;
    for (size_t i = 0; i < n; ++i) {
      if (good[i]) continue;
      if (con(i) < Cg) Cb = std::max(Cb, con(i));
      if (riv(i) > Qg) Qb = std::min(Qb, riv(i));
      if (pol(i) < Pg) Pb = std::max(Pb, pol(i));
    }
    // Safe: no bad lies in (Cb, Cg), (Qg, Qb) or (Pb, Pg), so the bounds may move there; the
    // (rms, mse) search below runs again on the samples within the moved bounds.
    if (best_c > 0) {
      const double floor = Cb > 0 ? Cb : 1.0;  // no bad below: towards a contrast of 1
      cmin = Cg > floor ? Cg * std::pow(floor / Cg, margin) : Cg;
      if (Cb > 0 && !(cmin > Cb)) cmin = Cg;
    }
    if (best_q < 1) {
      const double ceil = std::isfinite(Qb) ? Qb : 1.0;  // no bad above: towards an equal rival
      qmax = Qg < ceil ? Qg + margin * (ceil - Qg) : Qg;
      if (std::isfinite(Qb) && !(qmax < Qb)) qmax = Qg;
    }
    if (best_p > -1) {
      // no bad below: towards 0, the polarity of edges that are clutter rather than lines
      const double floor = std::isfinite(Pb) ? Pb : std::min(0.0, Pg);
      pmin = Pg > floor ? Pg - margin * (Pg - floor) : Pg;
      if (std::isfinite(Pb) && !(pmin > Pb)) pmin = Pg;
    }
  }
  if (use_p && polarity_quantile > 0) {  // the floor: the goods' polarity quantile
    std::vector<double> gp;
    for (size_t i = 0; i < n; ++i)
      if (good[i] && i < polarity.size() && std::isfinite(polarity[i])) gp.push_back(polarity[i]);
    if (!gp.empty()) {
      std::sort(gp.begin(), gp.end());
      const double q = std::min(polarity_quantile, 1.0) * static_cast<double>(gp.size() - 1);
      pmin = std::max(pmin, gp[static_cast<size_t>(q)]);
    }
  }
  subset(cmin, qmax, pmin, r, m, g);
  c = choose_thresholds(r, m, g, margin);
  c.contrast_min = cmin;
  c.rival_max = qmax;
  c.polarity_min = pmin;
  c.trusted_good = 0;
  size_t goods = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!good[i] || !std::isfinite(rms[i]) || !std::isfinite(mse[i])) continue;
    ++goods;
    if (within(i, cmin, qmax, pmin) && rms[i] <= c.rms_max && mse[i] <= c.mse_max) ++c.trusted_good;
  }
  c.lost_good = goods - c.trusted_good;
  return c;
}

}  // namespace tileloc
