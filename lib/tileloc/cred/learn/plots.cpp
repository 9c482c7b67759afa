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

// ---- pictures ------------------------------------------------------------------------------

namespace {

const char* kGood = "#2ca02c";
const char* kBad = "#d62728";

struct Hist {
  std::vector<double> edges, good, bad;
};

Hist histogram(const std::vector<double>& v, const std::vector<bool>& good, double lo, double hi, int bins) {
  Hist h;
  if (!(hi > lo)) hi = lo + 1;
  bins = std::max(bins, 1);
  h.edges.resize(static_cast<size_t>(bins) + 1);
  for (int i = 0; i <= bins; ++i) h.edges[static_cast<size_t>(i)] = lo + (hi - lo) * i / bins;
  h.good.assign(static_cast<size_t>(bins), 0);
  h.bad.assign(static_cast<size_t>(bins), 0);
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) continue;
    int b = static_cast<int>(std::floor((v[i] - lo) / (hi - lo) * bins));
    b = std::clamp(b, 0, bins - 1);
    (good[i] ? h.good : h.bad)[static_cast<size_t>(b)] += 1;
  }
  return h;
}

SvgChart hist_chart(const std::string& title, const std::string& xlabel, const std::vector<double>& v,
                    const std::vector<bool>& good, double threshold, const std::string& threshold_text, double lo,
                    double hi, int bins) {
  Hist h = histogram(v, good, lo, hi, bins);
  size_t ng = 0, nb = 0;
  for (bool g : good) (g ? ng : nb)++;
  SvgChart c(560, 360);
  c.title(title).x_label(xlabel).y_label("measurements").log_y();
  c.subtitle("good " + std::to_string(ng) + ", bad " + std::to_string(nb) + ", threshold " + threshold_text);
  c.bars(h.edges, h.good, bar_style(kGood, 0.6), "good");
  c.bars(h.edges, h.bad, bar_style(kBad, 0.6), "bad");
  c.vline(threshold, line_style("#000000", 1.5, "5 3"), "threshold");
  c.x_range(lo, hi);
  return c;
}

}  // namespace

void write_learn_plots(const std::filesystem::path& dir, const std::vector<CredSample>& samples,
                       const LearnResult& r, const LearnOptions& opt, int bins) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir.string() + ": cannot create directory: " + ec.message());
  std::vector<SvgChart> all;
  // theta's learn set first, as learned
  std::vector<bool> theta_trusted(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) theta_trusted[i] = r.assessed[i].theta.trusted;
  const char* unit2[3] = {"m^2", "m^2", "rad^2"};
  for (int a = 0; a < 3; ++a) {
    std::vector<double> rv, mv, kv, qv, pv;
    std::vector<bool> gv, kg, qg, pg;
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& s = samples[i];
      if (!s.ok || (a != kAxisTheta && !theta_trusted[i])) continue;
      if (!s.good[a] && !s.bad[a]) continue;  // marginal: not part of the search
      rv.push_back(s.rms[a]);
      mv.push_back(std::log10(std::max(s.mse[a], 1e-15)));
      gv.push_back(s.good[a]);
      if (std::isfinite(s.contrast[a])) kv.push_back(s.contrast[a]), kg.push_back(s.good[a]);
      if (std::isfinite(s.rival[a])) qv.push_back(s.rival[a]), qg.push_back(s.good[a]);
      if (std::isfinite(s.polarity[a])) pv.push_back(s.polarity[a]), pg.push_back(s.good[a]);
    }
    const AxisCredibilityParams& p = axis_params(r.params, a);
    const std::string name = kCredAxisNames[a];
    double rhi = p.rms_max;
    for (double v : rv) rhi = std::max(rhi, v);
    rhi = std::min(1.0, rhi * 1.05 + 1e-3);
    double mlo = kInf, mhi = -kInf;
    for (double v : mv) mlo = std::min(mlo, v), mhi = std::max(mhi, v);
    const double lt = std::log10(std::max(p.mse_max, 1e-15));
    mlo = std::min(mlo, lt), mhi = std::max(mhi, lt);
    if (!std::isfinite(mlo)) mlo = lt - 1, mhi = lt + 1;
    mlo = std::floor(mlo * 2) / 2, mhi = std::ceil(mhi * 2 + 1e-9) / 2;
    const std::string suffix = a == kAxisTheta ? "" : " (theta trusted)";
    SvgChart hr = hist_chart("RMS credibility, " + name + suffix, "rms", rv, gv, p.rms_max, fmt(p.rms_max), 0.0, rhi, bins);
    SvgChart hm = hist_chart("MSE credibility, " + name + suffix, std::string("log10 mse (") + unit2[a] + ")", mv, gv,
                             lt, fmt(p.mse_max) + " " + unit2[a], mlo, mhi, bins);
    hr.save(dir / ("hist_" + name + "_rms.svg"));
    hm.save(dir / ("hist_" + name + "_mse.svg"));
    all.push_back(hr);
    all.push_back(hm);
    if (!kv.empty()) {  // the grid-line contrast, when the records carry it
      double khi = std::max(2.0, p.contrast_min);
      for (double v : kv) khi = std::max(khi, v);
      SvgChart hk = hist_chart("Grid-line contrast, " + name + suffix, "contrast", kv, kg, p.contrast_min,
                               p.contrast_min > 0 ? fmt(p.contrast_min) : "not used", 0.0, khi * 1.05, bins);
      hk.save(dir / ("hist_" + name + "_contrast.svg"));
      all.push_back(hk);
    }
    if (!qv.empty()) {  // the rival peak of the offset functions
      SvgChart hq = hist_chart("Rival peak, " + name + suffix, "rival / peak", qv, qg, p.rival_max,
                               p.rival_max < 1 ? fmt(p.rival_max) : "not used", 0.0, 1.0, bins);
      hq.save(dir / ("hist_" + name + "_rival.svg"));
      all.push_back(hq);
    }
    if (!pv.empty()) {  // the edge polarity, when the records carry it
      SvgChart hp = hist_chart("Edge polarity, " + name + suffix, "polarity (oriented to the grout)", pv, pg,
                               p.polarity_min, p.polarity_min > -1 ? fmt(p.polarity_min) : "not used", -1.0, 1.0,
                               bins);
      hp.save(dir / ("hist_" + name + "_polarity.svg"));
      all.push_back(hp);
    }
  }
  {  // the grout depth each axis's depth test compares (theta: the deeper family), all measured samples
    std::vector<double> dv;
    std::vector<bool> dg;
    double dhi = std::max(1.0, r.params.depth_min);
    for (const CredSample& s : samples) {
      if (!s.ok) continue;
      const std::array<double, 3> d = s.depth_evidence().axis_depths();
      for (size_t a = 0; a < 3; ++a) {
        if (std::isnan(d[a]) || (!s.good[a] && !s.bad[a])) continue;
        dv.push_back(d[a]), dg.push_back(s.good[a]);
        dhi = std::max(dhi, d[a]);
      }
    }
    if (!dv.empty()) {
      SvgChart hd = hist_chart("Grout depth (x, y: the family's; theta: the deeper)", "depth (gray levels x mm)", dv, dg,
                               r.params.depth_min, r.params.depth_min > 0 ? fmt(r.params.depth_min) : "not used", 0.0,
                               dhi * 1.05, bins);
      hd.save(dir / "hist_depth.svg");
      all.push_back(hd);
    }
  }
  save_svg_grid(dir / "histograms.svg", all, all.size() > 6 ? 3 : 2);

  // scatter of the errors coloured by trusted/untrusted
  for (int a = 0; a < 3; ++a) {
    const std::string name = kCredAxisNames[a];
    std::vector<double> tx, ty, ux, uy;
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& s = samples[i];
      if (!s.ok) continue;
      const bool t = axis_result(r.assessed[i], a).trusted;
      double px, py;
      if (a == kAxisTheta) {
        px = static_cast<double>(s.frame >= 0 ? s.frame : static_cast<long long>(i));
        py = rad2deg(s.err[a]);
      } else {
        px = s.err[kAxisX] * 1000;
        py = s.err[kAxisY] * 1000;
      }
      (t ? tx : ux).push_back(px);
      (t ? ty : uy).push_back(py);
    }
    const std::string space = opt.label.world_error ? "world" : "modulo the tile";
    SvgChart c(640, 560);
    if (a == kAxisTheta) {
      c.title("Heading error, coloured by theta credibility").x_label("frame").y_label("heading error (deg, " + space + ")");
      const double g = rad2deg(opt.label.good_theta);
      c.hline(g, line_style("#888888", 1, "3 3"), "tolerance");
      c.hline(-g, line_style("#888888", 1, "3 3"));
    } else {
      c.title("Position error, coloured by " + name + " credibility")
          .x_label("x error (mm, " + space + ")")
          .y_label("y error (mm)")
          .equal_aspect();
    }
    c.subtitle("trusted " + std::to_string(tx.size()) + ", untrusted " + std::to_string(ux.size()) +
               " (no result: " + std::to_string(r.not_ok) + ")");
    c.scatter(ux, uy, point_style(kBad, 2.0, "circle", 0.7), "untrusted");
    c.scatter(tx, ty, point_style(kGood, 2.0, "circle", 0.7), "trusted");
    if (a != kAxisTheta) {
      // zoom on the tolerance box
      const double zx = 2000 * opt.label.good_x, zy = 2000 * opt.label.good_y;
      SvgChart z(200, 200);
      z.title("zoom").x_range(-zx, zx).y_range(-zy, zy).legend(false);
      z.scatter(ux, uy, point_style(kBad, 1.5, "circle", 0.7));
      z.scatter(tx, ty, point_style(kGood, 1.5, "circle", 0.7));
      const double bx = 1000 * opt.label.good_x, by = 1000 * opt.label.good_y;
      z.polyline({-bx, bx, bx, -bx, -bx}, {-by, -by, by, by, -by}, line_style("#888888", 1, "3 3"));
      c.inset(z, 0.02, 0.02, 0.36, 0.36);
    }
    c.save(dir / ("scatter_" + name + ".svg"));
  }
}

void write_estimate_plots(const std::filesystem::path& dir, const std::vector<EstimatePoint>& pts) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir.string() + ": cannot create directory: " + ec.message());
  for (int a = 0; a < 3; ++a) {
    const std::string name = kCredAxisNames[a];
    std::vector<double> tx, ty, ux, uy;
    for (size_t i = 0; i < pts.size(); ++i) {
      const auto& p = pts[i];
      const double px = a == kAxisTheta ? static_cast<double>(i) : p.x;
      const double py = a == kAxisTheta ? rad2deg(p.theta) : p.y;
      (p.trusted[a] ? tx : ux).push_back(px);
      (p.trusted[a] ? ty : uy).push_back(py);
    }
    SvgChart c(640, 560);
    if (a == kAxisTheta)
      c.title("Heading estimates, coloured by theta credibility").x_label("record").y_label("heading (deg)");
    else
      c.title("Position estimates, coloured by " + name + " credibility").x_label("x (m)").y_label("y (m)").equal_aspect();
    c.subtitle("trusted " + std::to_string(tx.size()) + ", untrusted " + std::to_string(ux.size()));
    c.scatter(ux, uy, point_style(kBad, 2.0, "circle", 0.7), "untrusted");
    c.scatter(tx, ty, point_style(kGood, 2.0, "circle", 0.7), "trusted");
    c.save(dir / ("estimates_" + name + ".svg"));
  }
}

}  // namespace tileloc
