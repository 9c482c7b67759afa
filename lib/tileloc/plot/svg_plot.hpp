#pragma once
// A small, dependency-free SVG chart writer shared by the tools' pictures (credibility
// histograms and scatter plots, trajectories, latency plots).
//
//   tileloc::SvgChart c(640, 480);
//   c.title("Trajectory").x_label("x (m)").y_label("y (m)").equal_aspect(true);
//   c.polyline(xs, ys, tileloc::line_style(tileloc::kPlotColors[0]), "fused");
//   c.scatter(xv, yv, tileloc::point_style("#d62728", 2), "vision");
//   c.save("traj.svg");                       // atomic
//
// Several charts side by side: tileloc::save_svg_grid(path, {c1, c2, c3}, 3).
// Output is deterministic (same calls -> byte-identical file). Non-finite data points are
// skipped (a polyline is broken at them).
#include <array>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace tileloc {

// A qualitative palette (blue, orange, green, red, purple, brown, pink, grey, olive, cyan).
inline constexpr std::array<const char*, 10> kPlotColors = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                                            "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

struct PlotStyle {
  std::string color = "#1f77b4";
  double width = 1.5;       // stroke width (px) of lines and bar outlines
  double radius = 2.0;      // scatter marker radius (px)
  double opacity = 1.0;     // fill/stroke opacity
  std::string dash;         // SVG stroke-dasharray, e.g. "4 2" ("" = solid)
  std::string marker = "circle";  // scatter: "circle", "square", "cross"
};

// Shorthands (avoid designated initializers, which -Wextra warns about when fields are left out).
PlotStyle line_style(const std::string& color, double width = 1.5, const std::string& dash = "");
PlotStyle point_style(const std::string& color, double radius = 2.0, const std::string& marker = "circle",
                      double opacity = 1.0);
PlotStyle bar_style(const std::string& color, double opacity = 0.6);

class SvgChart {
 public:
  explicit SvgChart(double width_px = 640, double height_px = 480);
  SvgChart(const SvgChart&);
  SvgChart& operator=(const SvgChart&);
  SvgChart(SvgChart&&) noexcept;
  SvgChart& operator=(SvgChart&&) noexcept;
  ~SvgChart();

  SvgChart& title(std::string t);
  SvgChart& x_label(std::string t);
  SvgChart& y_label(std::string t);
  // Fixed axis ranges; otherwise they fit the data (with a small margin; bars start at 0).
  SvgChart& x_range(double lo, double hi);
  SvgChart& y_range(double lo, double hi);
  // One data unit is the same length on both axes (maps, trajectories).
  SvgChart& equal_aspect(bool on = true);
  // Logarithmic y axis (values <= 0 are dropped; bars start at the lowest decade).
  SvgChart& log_y(bool on = true);
  SvgChart& grid_lines(bool on = true);  // light grid at the ticks (default on)
  SvgChart& legend(bool on = true);      // legend box, top right (default on when labels exist)

  // Data. `label` non-empty adds a legend entry.
  SvgChart& polyline(const std::vector<double>& x, const std::vector<double>& y, const PlotStyle& s = {},
                     const std::string& label = "");
  SvgChart& scatter(const std::vector<double>& x, const std::vector<double>& y, const PlotStyle& s = {},
                    const std::string& label = "");
  // Histogram bars: edges.size() == counts.size() + 1, bar i spans [edges[i], edges[i+1]).
  // Drawn semi-transparent when s.opacity < 1 so that two histograms can overlap.
  SvgChart& bars(const std::vector<double>& edges, const std::vector<double>& counts, const PlotStyle& s = {},
                 const std::string& label = "");
  // Full-height vertical / full-width horizontal lines (thresholds, references).
  SvgChart& vline(double x, const PlotStyle& s = {}, const std::string& label = "");
  SvgChart& hline(double y, const PlotStyle& s = {}, const std::string& label = "");
  // Text at a data position (anchor "start", "middle", "end").
  SvgChart& text(double x, double y, const std::string& t, const std::string& anchor = "start",
                 const std::string& color = "#000000", double size_px = 11);
  // A note line under the title (smaller type), e.g. counts or a warning.
  SvgChart& subtitle(std::string t);
  // An inset panel drawn inside the plot area; fx, fy, fw, fh are fractions of the plot area
  // (fx, fy = top-left corner, measured from the plot area's left/top). The inset's own size is
  // replaced by the panel size.
  SvgChart& inset(const SvgChart& chart, double fx, double fy, double fw, double fh);

  double width() const;
  double height() const;
  // The whole SVG document.
  std::string render() const;
  // Writes the document atomically; throws IoError.
  void save(const std::filesystem::path& path) const;

  struct Impl;

 private:
  friend std::string render_svg_grid(const std::vector<SvgChart>&, int);
  std::unique_ptr<Impl> impl_;
};

// Several charts in one document, `cols` per row (each keeps its own size; rows are as tall as
// their tallest chart).
std::string render_svg_grid(const std::vector<SvgChart>& charts, int cols);
void save_svg_grid(const std::filesystem::path& path, const std::vector<SvgChart>& charts, int cols);

// "Nice" tick positions (1, 2, 5 x 10^k) covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);
// Formats a tick value compactly (no trailing zeros; exponent for tiny/huge values).
std::string format_tick(double v, double step);
// Escapes &, <, >, " for SVG text and attributes.
std::string svg_escape(const std::string& s);

}  // namespace tileloc
