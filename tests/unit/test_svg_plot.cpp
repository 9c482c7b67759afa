#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tileloc/plot/svg_plot.hpp"

using namespace tileloc;

namespace {
size_t count(const std::string& s, const std::string& sub) {
  size_t n = 0;
  for (size_t p = s.find(sub); p != std::string::npos; p = s.find(sub, p + 1)) ++n;
  return n;
}
}  // namespace

TEST_CASE("svg_plot: nice ticks cover the range with 1-2-5 steps") {
  auto t = nice_ticks(0.0, 1.0, 5);
  REQUIRE(t.size() >= 5);
  CHECK(t.front() == doctest::Approx(0.0));
  CHECK(t.back() == doctest::Approx(1.0));
  CHECK(t[1] - t[0] == doctest::Approx(0.2));
  t = nice_ticks(-0.0031, 0.0047, 6);
  for (double v : t) CHECK((v >= -0.0031 - 1e-12 && v <= 0.0047 + 1e-12));
  CHECK(t[1] - t[0] == doctest::Approx(0.002));
  CHECK(format_tick(0.2, 0.2) == "0.2");
  CHECK(format_tick(1.25, 0.25) == "1.25");
  CHECK(format_tick(150, 50) == "150");
  CHECK(format_tick(0, 0.1) == "0");
  CHECK(format_tick(2e-5, 1e-5) == "2e-05");
  CHECK(nice_ticks(3, 3).size() == 1);
  CHECK(svg_escape("a<b & \"c\">") == "a&lt;b &amp; &quot;c&quot;&gt;");
}

TEST_CASE("svg_plot: chart renders every element and is deterministic") {
  SvgChart c(500, 400);
  c.title("Credibility <rms>").x_label("rms").y_label("count");
  c.bars({0, 0.1, 0.2, 0.3}, {5, 0, 2}, bar_style(kPlotColors[2]), "good");
  c.bars({0, 0.1, 0.2, 0.3}, {0, 1, 4}, bar_style(kPlotColors[3]), "bad");
  c.vline(0.15, line_style("#ff0000", 1.5, "4 2"), "threshold");
  c.polyline({0, 0.1, NAN, 0.2, 0.3}, {1, 2, 3, 2, 1}, {}, "");
  c.scatter({0.05, 0.25}, {1, 1}, point_style("#000000", 3, "square"));
  c.text(0.1, 4, "note");
  SvgChart in(100, 80);
  in.scatter({0, 1}, {0, 1});
  c.inset(in, 0.05, 0.05, 0.3, 0.3);
  const std::string s = c.render();
  CHECK(s.rfind("<?xml", 0) == 0);
  CHECK(s.find("</svg>") != std::string::npos);
  CHECK(s.find("Credibility &lt;rms&gt;") != std::string::npos);
  // 5 + 2 + 1 + 4 non-zero bars minus zeros: 2 + 2 = 4 bars
  CHECK(count(s, "<rect") >= 4 + 2);
  CHECK(count(s, "<polyline") == 2);  // broken at NaN
  CHECK(count(s, "stroke-dasharray=\"4 2\"") == 2);  // line + legend swatch
  CHECK(s.find(">threshold</text>") != std::string::npos);
  CHECK(s.find(">good</text>") != std::string::npos);
  CHECK(s.find("c0i0clip") != std::string::npos);
  CHECK(s.find("nan") == std::string::npos);
  CHECK(c.render() == s);
  SvgChart copy = c;
  CHECK(copy.render() == s);
}

TEST_CASE("svg_plot: equal aspect, log axis, grid and atomic save") {
  SvgChart c(400, 200);
  c.equal_aspect().polyline({0, 1}, {0, 1});
  const std::string s = c.render();
  CHECK(s.find("<polyline") != std::string::npos);
  SvgChart l(300, 300);
  l.log_y().bars({0, 1, 2}, {1000, 3});
  const std::string ls = l.render();
  CHECK(ls.find(">1000</text>") != std::string::npos);
  CHECK(ls.find(">1</text>") != std::string::npos);
  const auto dir = std::filesystem::temp_directory_path() / "tileloc_test_svg";
  std::filesystem::create_directories(dir);
  save_svg_grid(dir / "g.svg", {c, l, c}, 2);
  std::ifstream in(dir / "g.svg");
  std::stringstream ss;
  ss << in.rdbuf();
  CHECK(ss.str().find("width=\"700.00\" height=\"500.00\"") != std::string::npos);
  CHECK(count(ss.str(), "clipPath id=") == 3);
  c.save(dir / "c.svg");
  CHECK(std::filesystem::exists(dir / "c.svg"));
  std::filesystem::remove_all(dir);
}
