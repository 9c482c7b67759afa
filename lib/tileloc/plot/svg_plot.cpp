#include "tileloc/plot/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "tileloc/io/records.hpp"

namespace tileloc {

namespace {

enum class Kind { polyline, scatter, bars, vline, hline, text };

struct Series {
  Kind kind;
  std::vector<double> x, y;  // bars: x = edges, y = counts; vline/hline: x[0]/y[0]; text: x[0], y[0]
  PlotStyle style;
  std::string label;
  std::string text, anchor;
  double size = 11;
};

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  std::string s = buf;
  if (s == "-0.00") s = "0.00";
  return s;
}

std::string fmt_g(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}

bool finite(double v) { return std::isfinite(v); }

}  // namespace

PlotStyle line_style(const std::string& color, double width, const std::string& dash) {
  PlotStyle s;
  s.color = color;
  s.width = width;
  s.dash = dash;
  return s;
}
PlotStyle point_style(const std::string& color, double radius, const std::string& marker, double opacity) {
  PlotStyle s;
  s.color = color;
  s.radius = radius;
  s.marker = marker;
  s.opacity = opacity;
  return s;
}
PlotStyle bar_style(const std::string& color, double opacity) {
  PlotStyle s;
  s.color = color;
  s.opacity = opacity;
  s.width = 1.0;
  return s;
}

struct SvgChart::Impl {
  double w = 640, h = 480;
  std::string title, subtitle, xlabel, ylabel;
  std::optional<std::pair<double, double>> xr, yr;
  bool equal = false, logy = false, grid = true, legend = true;
  std::vector<Series> series;
  struct Inset {
    std::shared_ptr<const SvgChart> chart;
    double fx, fy, fw, fh;
  };
  std::vector<Inset> insets;

  void render_into(std::ostringstream& o, double ox, double oy, double W, double H, const std::string& id) const;
};

SvgChart::SvgChart(double width_px, double height_px) : impl_(std::make_unique<Impl>()) {
  impl_->w = width_px;
  impl_->h = height_px;
}
SvgChart::SvgChart(const SvgChart& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
SvgChart& SvgChart::operator=(const SvgChart& o) {
  if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}
SvgChart::SvgChart(SvgChart&&) noexcept = default;
SvgChart& SvgChart::operator=(SvgChart&&) noexcept = default;
SvgChart::~SvgChart() = default;

SvgChart& SvgChart::title(std::string t) {
  impl_->title = std::move(t);
  return *this;
}
SvgChart& SvgChart::subtitle(std::string t) {
  impl_->subtitle = std::move(t);
  return *this;
}
SvgChart& SvgChart::x_label(std::string t) {
  impl_->xlabel = std::move(t);
  return *this;
}
SvgChart& SvgChart::y_label(std::string t) {
  impl_->ylabel = std::move(t);
  return *this;
}
SvgChart& SvgChart::x_range(double lo, double hi) {
  impl_->xr = std::make_pair(lo, hi);
  return *this;
}
SvgChart& SvgChart::y_range(double lo, double hi) {
  impl_->yr = std::make_pair(lo, hi);
  return *this;
}
SvgChart& SvgChart::equal_aspect(bool on) {
  impl_->equal = on;
  return *this;
}
SvgChart& SvgChart::log_y(bool on) {
  impl_->logy = on;
  return *this;
}
SvgChart& SvgChart::grid_lines(bool on) {
  impl_->grid = on;
  return *this;
}
SvgChart& SvgChart::legend(bool on) {
  impl_->legend = on;
  return *this;
}
SvgChart& SvgChart::polyline(const std::vector<double>& x, const std::vector<double>& y, const PlotStyle& s,
                             const std::string& label) {
  const size_t n = std::min(x.size(), y.size());
  impl_->series.push_back({Kind::polyline, {x.begin(), x.begin() + n}, {y.begin(), y.begin() + n}, s, label, "", "", 11});
  return *this;
}
SvgChart& SvgChart::scatter(const std::vector<double>& x, const std::vector<double>& y, const PlotStyle& s,
                            const std::string& label) {
  const size_t n = std::min(x.size(), y.size());
  impl_->series.push_back({Kind::scatter, {x.begin(), x.begin() + n}, {y.begin(), y.begin() + n}, s, label, "", "", 11});
  return *this;
}
SvgChart& SvgChart::bars(const std::vector<double>& edges, const std::vector<double>& counts, const PlotStyle& s,
                         const std::string& label) {
  std::vector<double> e = edges, c = counts;
  if (e.size() != c.size() + 1) {
    const size_t n = e.empty() ? 0 : std::min(c.size(), e.size() - 1);
    c.resize(n);
    e.resize(n ? n + 1 : 0);
  }
  impl_->series.push_back({Kind::bars, e, c, s, label, "", "", 11});
  return *this;
}
SvgChart& SvgChart::vline(double x, const PlotStyle& s, const std::string& label) {
  impl_->series.push_back({Kind::vline, {x}, {}, s, label, "", "", 11});
  return *this;
}
SvgChart& SvgChart::hline(double y, const PlotStyle& s, const std::string& label) {
  impl_->series.push_back({Kind::hline, {}, {y}, s, label, "", "", 11});
  return *this;
}
SvgChart& SvgChart::text(double x, double y, const std::string& t, const std::string& anchor, const std::string& color,
                         double size_px) {
  PlotStyle s;
  s.color = color;
  impl_->series.push_back({Kind::text, {x}, {y}, s, "", t, anchor, size_px});
  return *this;
}
SvgChart& SvgChart::inset(const SvgChart& chart, double fx, double fy, double fw, double fh) {
  impl_->insets.push_back({std::make_shared<const SvgChart>(chart), fx, fy, fw, fh});
  return *this;
}
double SvgChart::width() const { return impl_->w; }
double SvgChart::height() const { return impl_->h; }

std::string svg_escape(const std::string& s) {
  std::string r;
  r.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': r += "&amp;"; break;
      case '<': r += "&lt;"; break;
      case '>': r += "&gt;"; break;
      case '"': r += "&quot;"; break;
      default: r += c;
    }
  }
  return r;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> t;
  if (!finite(lo) || !finite(hi)) return t;
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) return {lo};
  target = std::max(target, 2);
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int i = 0; i < 1000; ++i) {
    double v = first + i * step;
    if (v > hi + step * 1e-9) break;
    if (std::abs(v) < step * 1e-9) v = 0;
    t.push_back(v);
  }
  return t;
}

std::string format_tick(double v, double step) {
  if (v == 0) return "0";
  const double a = std::abs(v);
  if (a >= 1e5 || a < 1e-3) {
    // exponent form with enough digits for the step
    int digits = 1;
    if (step > 0) digits = std::clamp(static_cast<int>(std::ceil(std::log10(a / step) - 1e-9)) + 1, 1, 6);
    return fmt_g(v, digits);
  }
  int decimals = 0;
  if (step > 0 && step < 1) decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(step) - 1e-9)), 0, 8);
  // 2.5 x 10^k steps need one more decimal
  if (step > 0 && std::abs(std::round(step * std::pow(10.0, decimals)) - step * std::pow(10.0, decimals)) > 1e-6)
    ++decimals;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void SvgChart::Impl::render_into(std::ostringstream& o, double ox, double oy, double W, double H,
                                 const std::string& id) const {
  const bool small = W < 360;
  const double fs = small ? 9 : 11;  // tick font
  double top = 10;
  if (!title.empty()) top += fs + 8;
  if (!subtitle.empty()) top += fs + 2;
  const double left = (ylabel.empty() ? 12 : 28) + fs * 4.2;
  const double right = 14;
  const double bottom = (xlabel.empty() ? 10 : 26) + fs + 6;
  double pw = std::max(10.0, W - left - right), ph = std::max(10.0, H - top - bottom);
  double px0 = left, py0 = top;

  // data ranges
  const double inf = std::numeric_limits<double>::infinity();
  double xlo = inf, xhi = -inf, ylo = inf, yhi = -inf;
  bool has_bars = false;
  auto take_y = [&](double v) {
    if (!finite(v) || (logy && v <= 0)) return;
    ylo = std::min(ylo, v);
    yhi = std::max(yhi, v);
  };
  auto take_x = [&](double v) {
    if (!finite(v)) return;
    xlo = std::min(xlo, v);
    xhi = std::max(xhi, v);
  };
  for (const auto& s : series) {
    switch (s.kind) {
      case Kind::polyline:
      case Kind::scatter:
        for (size_t i = 0; i < s.x.size(); ++i)
          if (finite(s.x[i]) && finite(s.y[i])) {
            take_x(s.x[i]);
            take_y(s.y[i]);
          }
        break;
      case Kind::bars:
        has_bars = true;
        for (double e : s.x) take_x(e);
        for (double c : s.y) take_y(c);
        break;
      case Kind::vline: take_x(s.x[0]); break;
      case Kind::hline: take_y(s.y[0]); break;
      case Kind::text: break;
    }
  }
  if (!(xlo <= xhi)) xlo = 0, xhi = 1;
  if (!(ylo <= yhi)) ylo = logy ? 1 : 0, yhi = logy ? 10 : 1;
  if (logy) {
    ylo = std::log10(ylo);
    yhi = std::log10(yhi);
    if (has_bars) ylo = std::min(ylo, 0.0) - 0.3;  // counts: a bar of 1 stays visible
    ylo = std::floor(ylo);
    yhi = std::max(std::ceil(yhi + 1e-9), ylo + 1);
  } else {
    if (has_bars) ylo = std::min(ylo, 0.0);
    if (xhi == xlo) xlo -= 0.5, xhi += 0.5;
    if (yhi == ylo) ylo -= 0.5, yhi += 0.5;
    const double my = 0.05 * (yhi - ylo);
    if (!(has_bars && ylo == 0)) ylo -= my;
    yhi += my;
  }
  if (xhi == xlo) xlo -= 0.5, xhi += 0.5;
  if (!has_bars) {
    const double mx = 0.04 * (xhi - xlo);
    xlo -= mx;
    xhi += mx;
  }
  if (xr) xlo = xr->first, xhi = xr->second;
  if (yr) {
    ylo = logy ? std::log10(std::max(yr->first, 1e-300)) : yr->first;
    yhi = logy ? std::log10(std::max(yr->second, 1e-300)) : yr->second;
  }
  if (xhi <= xlo) xhi = xlo + 1;
  if (yhi <= ylo) yhi = ylo + 1;
  if (equal && !logy) {
    const double sx = pw / (xhi - xlo), sy = ph / (yhi - ylo);
    if (sx > sy) {  // shrink horizontally: widen the x range
      const double need = pw / sy, c = 0.5 * (xlo + xhi);
      xlo = c - need / 2, xhi = c + need / 2;
    } else {
      const double need = ph / sx, c = 0.5 * (ylo + yhi);
      ylo = c - need / 2, yhi = c + need / 2;
    }
  }
  auto X = [&](double v) { return px0 + (v - xlo) / (xhi - xlo) * pw; };
  auto Yt = [&](double v) { return logy ? std::log10(v) : v; };  // data -> axis value
  auto Y = [&](double v) { return py0 + ph - (Yt(v) - ylo) / (yhi - ylo) * ph; };
  auto Ya = [&](double a) { return py0 + ph - (a - ylo) / (yhi - ylo) * ph; };  // axis value -> px

  o << "<g transform=\"translate(" << num(ox) << "," << num(oy) << ")\">\n";
  o << "<rect x=\"0\" y=\"0\" width=\"" << num(W) << "\" height=\"" << num(H)
    << "\" fill=\"#ffffff\" stroke=\"none\"/>\n";
  o << "<defs><clipPath id=\"" << id << "clip\"><rect x=\"" << num(px0) << "\" y=\"" << num(py0) << "\" width=\""
    << num(pw) << "\" height=\"" << num(ph) << "\"/></clipPath></defs>\n";
  // title
  double ty = 10;
  if (!title.empty()) {
    ty += fs + 3;
    o << "<text x=\"" << num(W / 2) << "\" y=\"" << num(ty) << "\" text-anchor=\"middle\" font-size=\""
      << num(fs + 3) << "\" font-weight=\"bold\">" << svg_escape(title) << "</text>\n";
    ty += 5;
  }
  if (!subtitle.empty()) {
    ty += fs;
    o << "<text x=\"" << num(W / 2) << "\" y=\"" << num(ty) << "\" text-anchor=\"middle\" font-size=\"" << num(fs)
      << "\" fill=\"#444444\">" << svg_escape(subtitle) << "</text>\n";
  }
  // ticks and grid
  std::vector<double> xt = nice_ticks(xlo, xhi, small ? 4 : 7);
  std::vector<double> yt;
  if (logy) {
    for (double d = std::ceil(ylo); d <= yhi + 1e-9; d += 1) yt.push_back(d);
  } else {
    yt = nice_ticks(ylo, yhi, small ? 4 : 6);
  }
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 0, ystep = yt.size() > 1 ? yt[1] - yt[0] : 0;
  o << "<g font-size=\"" << num(fs) << "\" fill=\"#000000\">\n";
  for (double v : xt) {
    const double p = X(v);
    if (grid)
      o << "<line x1=\"" << num(p) << "\" y1=\"" << num(py0) << "\" x2=\"" << num(p) << "\" y2=\"" << num(py0 + ph)
        << "\" stroke=\"#e6e6e6\" stroke-width=\"1\"/>\n";
    o << "<line x1=\"" << num(p) << "\" y1=\"" << num(py0 + ph) << "\" x2=\"" << num(p) << "\" y2=\""
      << num(py0 + ph + 4) << "\" stroke=\"#000000\" stroke-width=\"1\"/>\n";
    o << "<text x=\"" << num(p) << "\" y=\"" << num(py0 + ph + 6 + fs) << "\" text-anchor=\"middle\">"
      << svg_escape(format_tick(v, xstep)) << "</text>\n";
  }
  for (double a : yt) {
    const double p = Ya(a);
    if (grid)
      o << "<line x1=\"" << num(px0) << "\" y1=\"" << num(p) << "\" x2=\"" << num(px0 + pw) << "\" y2=\"" << num(p)
        << "\" stroke=\"#e6e6e6\" stroke-width=\"1\"/>\n";
    o << "<line x1=\"" << num(px0 - 4) << "\" y1=\"" << num(p) << "\" x2=\"" << num(px0) << "\" y2=\"" << num(p)
      << "\" stroke=\"#000000\" stroke-width=\"1\"/>\n";
    const std::string lab = logy ? format_tick(std::pow(10.0, a), std::pow(10.0, a)) : format_tick(a, ystep);
    o << "<text x=\"" << num(px0 - 6) << "\" y=\"" << num(p + fs * 0.35) << "\" text-anchor=\"end\">"
      << svg_escape(lab) << "</text>\n";
  }
  if (!xlabel.empty())
    o << "<text x=\"" << num(px0 + pw / 2) << "\" y=\"" << num(H - 8) << "\" text-anchor=\"middle\">"
      << svg_escape(xlabel) << "</text>\n";
  if (!ylabel.empty()) {
    const double lx = 8 + fs, ly = py0 + ph / 2;
    o << "<text x=\"" << num(lx) << "\" y=\"" << num(ly) << "\" text-anchor=\"middle\" transform=\"rotate(-90 "
      << num(lx) << " " << num(ly) << ")\">" << svg_escape(ylabel) << "</text>\n";
  }
  o << "</g>\n";

  // data
  o << "<g clip-path=\"url(#" << id << "clip)\">\n";
  auto stroke_attrs = [&](const PlotStyle& s) {
    std::string a = " stroke=\"" + svg_escape(s.color) + "\" stroke-width=\"" + num(s.width) + "\"";
    if (s.opacity < 1) a += " stroke-opacity=\"" + num(s.opacity) + "\"";
    if (!s.dash.empty()) a += " stroke-dasharray=\"" + svg_escape(s.dash) + "\"";
    return a;
  };
  const double ybase = logy ? Ya(ylo) : Y(std::max(ylo, std::min(0.0, yhi)));
  for (const auto& s : series) {
    switch (s.kind) {
      case Kind::polyline: {
        std::string pts;
        auto flush = [&] {
          if (!pts.empty())
            o << "<polyline fill=\"none\"" << stroke_attrs(s.style) << " stroke-linejoin=\"round\" points=\"" << pts
              << "\"/>\n";
          pts.clear();
        };
        for (size_t i = 0; i < s.x.size(); ++i) {
          if (!finite(s.x[i]) || !finite(s.y[i]) || (logy && s.y[i] <= 0)) {
            flush();
            continue;
          }
          if (!pts.empty()) pts += ' ';
          pts += num(X(s.x[i])) + "," + num(Y(s.y[i]));
        }
        flush();
        break;
      }
      case Kind::scatter: {
        const std::string fill = svg_escape(s.style.color);
        const std::string op = s.style.opacity < 1 ? " fill-opacity=\"" + num(s.style.opacity) + "\"" : "";
        const double r = s.style.radius;
        o << "<g fill=\"" << fill << "\"" << op << " stroke=\"none\">\n";
        for (size_t i = 0; i < s.x.size(); ++i) {
          if (!finite(s.x[i]) || !finite(s.y[i]) || (logy && s.y[i] <= 0)) continue;
          const double cx = X(s.x[i]), cy = Y(s.y[i]);
          if (s.style.marker == "square") {
            o << "<rect x=\"" << num(cx - r) << "\" y=\"" << num(cy - r) << "\" width=\"" << num(2 * r)
              << "\" height=\"" << num(2 * r) << "\"/>\n";
          } else if (s.style.marker == "cross") {
            o << "<path d=\"M" << num(cx - r) << " " << num(cy - r) << "L" << num(cx + r) << " " << num(cy + r) << "M"
              << num(cx - r) << " " << num(cy + r) << "L" << num(cx + r) << " " << num(cy - r) << "\" stroke=\""
              << fill << "\" stroke-width=\"" << num(std::max(1.0, r / 2)) << "\"/>\n";
          } else {
            o << "<circle cx=\"" << num(cx) << "\" cy=\"" << num(cy) << "\" r=\"" << num(r) << "\"/>\n";
          }
        }
        o << "</g>\n";
        break;
      }
      case Kind::bars: {
        const std::string op = " fill-opacity=\"" + num(std::min(1.0, s.style.opacity)) + "\"";
        o << "<g fill=\"" << svg_escape(s.style.color) << "\"" << op << " stroke=\"" << svg_escape(s.style.color)
          << "\" stroke-width=\"" << num(std::min(s.style.width, 1.0)) << "\">\n";
        for (size_t i = 0; i < s.y.size(); ++i) {
          const double c = s.y[i];
          if (!finite(c) || c <= 0 || !finite(s.x[i]) || !finite(s.x[i + 1])) continue;
          const double x0 = X(s.x[i]), x1 = X(s.x[i + 1]), yt0 = Y(c);
          o << "<rect x=\"" << num(std::min(x0, x1)) << "\" y=\"" << num(std::min(yt0, ybase)) << "\" width=\""
            << num(std::abs(x1 - x0)) << "\" height=\"" << num(std::abs(ybase - yt0)) << "\"/>\n";
        }
        o << "</g>\n";
        break;
      }
      case Kind::vline: {
        if (!finite(s.x[0])) break;
        const double p = X(s.x[0]);
        o << "<line x1=\"" << num(p) << "\" y1=\"" << num(py0) << "\" x2=\"" << num(p) << "\" y2=\"" << num(py0 + ph)
          << "\"" << stroke_attrs(s.style) << "/>\n";
        break;
      }
      case Kind::hline: {
        if (!finite(s.y[0]) || (logy && s.y[0] <= 0)) break;
        const double p = Y(s.y[0]);
        o << "<line x1=\"" << num(px0) << "\" y1=\"" << num(p) << "\" x2=\"" << num(px0 + pw) << "\" y2=\"" << num(p)
          << "\"" << stroke_attrs(s.style) << "/>\n";
        break;
      }
      case Kind::text: {
        if (!finite(s.x[0]) || !finite(s.y[0])) break;
        o << "<text x=\"" << num(X(s.x[0])) << "\" y=\"" << num(Y(s.y[0])) << "\" text-anchor=\""
          << svg_escape(s.anchor) << "\" font-size=\"" << num(s.size) << "\" fill=\"" << svg_escape(s.style.color)
          << "\">" << svg_escape(s.text) << "</text>\n";
        break;
      }
    }
  }
  o << "</g>\n";
  o << "<rect x=\"" << num(px0) << "\" y=\"" << num(py0) << "\" width=\"" << num(pw) << "\" height=\"" << num(ph)
    << "\" fill=\"none\" stroke=\"#000000\" stroke-width=\"1\"/>\n";

  // insets
  for (size_t k = 0; k < insets.size(); ++k) {
    const auto& in = insets[k];
    const double iw = in.fw * pw, ih = in.fh * ph;
    in.chart->impl_->render_into(o, px0 + in.fx * pw, py0 + in.fy * ph, iw, ih, id + "i" + std::to_string(k));
    o << "<rect x=\"" << num(px0 + in.fx * pw) << "\" y=\"" << num(py0 + in.fy * ph) << "\" width=\"" << num(iw)
      << "\" height=\"" << num(ih) << "\" fill=\"none\" stroke=\"#888888\" stroke-width=\"1\"/>\n";
  }

  // legend
  std::vector<const Series*> entries;
  for (const auto& s : series)
    if (!s.label.empty()) entries.push_back(&s);
  if (legend && !entries.empty()) {
    size_t maxlen = 0;
    for (auto* e : entries) maxlen = std::max(maxlen, e->label.size());
    const double lh = fs + 5, lw = 30 + 0.6 * fs * static_cast<double>(maxlen);
    const double lx = px0 + pw - lw - 6, ly = py0 + 6;
    o << "<g font-size=\"" << num(fs) << "\">\n";
    o << "<rect x=\"" << num(lx) << "\" y=\"" << num(ly) << "\" width=\"" << num(lw) << "\" height=\""
      << num(lh * static_cast<double>(entries.size()) + 6) << "\" fill=\"#ffffff\" fill-opacity=\"0.85\" stroke=\"#999999\"/>\n";
    for (size_t i = 0; i < entries.size(); ++i) {
      const Series& s = *entries[i];
      const double cy = ly + 3 + lh * (static_cast<double>(i) + 0.5);
      const std::string col = svg_escape(s.style.color);
      switch (s.kind) {
        case Kind::scatter:
          o << "<circle cx=\"" << num(lx + 13) << "\" cy=\"" << num(cy) << "\" r=\""
            << num(std::clamp(s.style.radius, 2.0, 5.0)) << "\" fill=\"" << col << "\"/>\n";
          break;
        case Kind::bars:
          o << "<rect x=\"" << num(lx + 6) << "\" y=\"" << num(cy - 4) << "\" width=\"14\" height=\"8\" fill=\"" << col
            << "\" fill-opacity=\"" << num(std::min(1.0, s.style.opacity)) << "\"/>\n";
          break;
        default:
          o << "<line x1=\"" << num(lx + 5) << "\" y1=\"" << num(cy) << "\" x2=\"" << num(lx + 21) << "\" y2=\""
            << num(cy) << "\"" << stroke_attrs(s.style) << "/>\n";
      }
      o << "<text x=\"" << num(lx + 25) << "\" y=\"" << num(cy + fs * 0.35) << "\">" << svg_escape(s.label)
        << "</text>\n";
    }
    o << "</g>\n";
  }
  o << "</g>\n";
}

namespace {
void header(std::ostringstream& o, double W, double H) {
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(W) << "\" height=\"" << num(H) << "\" viewBox=\"0 0 "
    << num(W) << " " << num(H) << "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n";
}
}  // namespace

std::string SvgChart::render() const {
  std::ostringstream o;
  header(o, impl_->w, impl_->h);
  impl_->render_into(o, 0, 0, impl_->w, impl_->h, "c0");
  o << "</svg>\n";
  return o.str();
}

void SvgChart::save(const std::filesystem::path& path) const { write_text_file(path, render()); }

std::string render_svg_grid(const std::vector<SvgChart>& charts, int cols) {
  cols = std::max(cols, 1);
  double W = 0, H = 0;
  std::vector<double> row_h, col_w(static_cast<size_t>(cols), 0.0);
  for (size_t i = 0; i < charts.size(); ++i) {
    const size_t r = i / static_cast<size_t>(cols), c = i % static_cast<size_t>(cols);
    if (row_h.size() <= r) row_h.push_back(0);
    row_h[r] = std::max(row_h[r], charts[i].height());
    col_w[c] = std::max(col_w[c], charts[i].width());
  }
  for (double w : col_w) W += w;
  for (double h : row_h) H += h;
  std::ostringstream o;
  header(o, std::max(W, 1.0), std::max(H, 1.0));
  double y = 0;
  for (size_t r = 0; r < row_h.size(); ++r) {
    double x = 0;
    for (size_t c = 0; c < static_cast<size_t>(cols); ++c) {
      const size_t i = r * static_cast<size_t>(cols) + c;
      if (i >= charts.size()) break;
      charts[i].impl_->render_into(o, x, y, charts[i].width(), charts[i].height(), "c" + std::to_string(i));
      x += col_w[c];
    }
    y += row_h[r];
  }
  o << "</svg>\n";
  return o.str();
}

void save_svg_grid(const std::filesystem::path& path, const std::vector<SvgChart>& charts, int cols) {
  write_text_file(path, render_svg_grid(charts, cols));
}

}  // namespace tileloc
