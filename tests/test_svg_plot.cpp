// The CLI's SVG writer (apps/magcal/svg_plot.hpp): nice ticks, tick labels,
// escaping, streaming min/max and stride decimation, spans, and well-formed
// documents with wrapped lines, shaded spans, event lines and a scatter row.
#include "svg_plot.hpp"
#include "xml_check.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <sstream>
#include <vector>

using namespace magcal::cli;

namespace {

bool is_nice_step(double step) {
  const double mag = std::pow(10.0, std::floor(std::log10(step) + 1e-12));
  const double m = step / mag;
  for (double nice : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (std::abs(m - nice) < 1e-9) return true;
  return false;
}

}  // namespace

TEST_CASE("nice_ticks: 1-2-5 steps on known ranges", "[svg_plot]") {
  const Ticks a = nice_ticks(0.0, 1.0, 6);
  CHECK(a.step == Approx(0.2));
  REQUIRE(a.values.size() == 6);
  CHECK(a.values.front() == 0.0);
  CHECK(a.values.back() == Approx(1.0));
  CHECK(a.decimals == 1);

  const Ticks b = nice_ticks(-0.37, 2.1, 5);
  CHECK(b.step == Approx(0.5));
  REQUIRE(b.values.size() == 5);
  CHECK(b.values.front() == 0.0);
  CHECK(b.values.back() == Approx(2.0));

  const Ticks c = nice_ticks(0.0, 360.0, 6);
  CHECK(c.step == Approx(100.0));
  CHECK(c.decimals == 0);
  CHECK(c.values.size() == 4);

  const Ticks d = nice_ticks(48.21, 48.26, 6);  // a total intensity in µT
  CHECK(d.step == Approx(0.01));
  CHECK(d.decimals == 2);

  const Ticks e = nice_ticks(0.0, 1.0, 5);  // step 0.25: two decimals
  CHECK(e.step == Approx(0.25));
  CHECK(e.decimals == 2);
  const Ticks e2 = nice_ticks(0.0, 100.0, 5);  // step 25: none
  CHECK(e2.step == Approx(25.0));
  CHECK(e2.decimals == 0);

  const Ticks swapped = nice_ticks(10.0, -10.0, 5);
  CHECK(swapped.values.front() == Approx(-10.0));
  CHECK(swapped.values.back() == Approx(10.0));

  const Ticks flat = nice_ticks(3.0, 3.0, 5);
  REQUIRE(flat.values.size() == 1);
  CHECK(flat.values[0] == 3.0);
  CHECK(nice_ticks(std::nan(""), 1.0, 5).values.size() == 1);
}

TEST_CASE("nice_ticks: count, spacing and range on random ranges", "[svg_plot]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> expo(-6.0, 6.0), u(-1.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const double scale = std::pow(10.0, expo(rng));
    const double lo = u(rng) * scale, hi = lo + (u(rng) + 1.05) * scale;
    const int max_ticks = 3 + k % 8;
    const Ticks t = nice_ticks(lo, hi, max_ticks);
    INFO("lo " << lo << " hi " << hi << " max " << max_ticks << " step " << t.step);
    REQUIRE(t.values.size() >= 2);
    REQUIRE(t.values.size() <= static_cast<std::size_t>(max_ticks));
    CHECK(is_nice_step(t.step));
    for (std::size_t i = 0; i < t.values.size(); ++i) {
      CHECK(t.values[i] >= lo - 1e-9 * (hi - lo));
      CHECK(t.values[i] <= hi + 1e-9 * (hi - lo));
      if (i > 0) CHECK(t.values[i] - t.values[i - 1] == Approx(t.step).epsilon(1e-9));
    }
    // The labels at the chosen precision are all different.
    for (std::size_t i = 1; i < t.values.size(); ++i)
      CHECK(tick_label(t.values[i], t.decimals) != tick_label(t.values[i - 1], t.decimals));
  }
}

TEST_CASE("tick_label: fixed decimals, no negative zero", "[svg_plot]") {
  CHECK(tick_label(2.5, 1) == "2.5");
  CHECK(tick_label(120.0, 0) == "120");
  CHECK(tick_label(-0.0001, 2) == "0.00");
  CHECK(tick_label(-0.0, 0) == "0");
  CHECK(tick_label(-1.5, 1) == "-1.5");
}

TEST_CASE("svg_escape: markup characters, control bytes and bad UTF-8", "[svg_plot]") {
  CHECK(svg_escape("a<b & \"c\" 'd'>") == "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
  CHECK(svg_escape("µT, 45°, −3") == "µT, 45°, −3");  // valid UTF-8 is kept
  CHECK(svg_escape("a\x01" "b") == "a\xEF\xBF\xBD" "b");
  CHECK(svg_escape("tab\there\nnl") == "tab here nl");
  CHECK(svg_escape("bad \xFF byte") == "bad \xEF\xBF\xBD byte");
  CHECK(svg_escape("cut \xC3") == "cut \xEF\xBF\xBD");          // truncated sequence
  CHECK(svg_escape("\xED\xA0\x80") == "\xEF\xBF\xBD\xEF\xBF\xBD\xEF\xBF\xBD");  // a surrogate
  CHECK(svg_escape("") == "");
}

TEST_CASE("MinMaxDecimator: short series kept exactly", "[svg_plot]") {
  MinMaxDecimator d(100);
  for (int i = 0; i < 200; ++i) d.add(i * 0.1, std::sin(i * 0.1));  // up to 2 × max_buckets
  d.add(std::nan(""), 1.0);  // ignored
  const std::vector<PlotPoint> p = d.points();
  REQUIRE(p.size() == 200);
  CHECK(d.count() == 200);
  CHECK(p[123].x == Approx(12.3));
  CHECK(p[123].y == std::sin(123 * 0.1));
}

TEST_CASE("MinMaxDecimator: a million points, bounded output, extremes and spikes kept", "[svg_plot]") {
  const std::size_t buckets = 800;
  MinMaxDecimator d(buckets);
  const long n = 1000000;
  const long spike = 123457, dip = 876543;
  for (long i = 0; i < n; ++i) {
    const double x = static_cast<double>(i) * 0.02;  // 50 Hz
    double y = std::sin(x * 0.05) + 0.01 * std::sin(x * 37.0);
    if (i == spike) y = 100.0;
    if (i == dip) y = -50.0;
    d.add(x, y);
  }
  const std::vector<PlotPoint> p = d.points();
  CHECK(d.count() == static_cast<std::size_t>(n));
  CHECK(p.size() <= 4 * buckets);
  CHECK(p.size() >= buckets / 2);  // not over-decimated: at least one point per bucket
  CHECK(p.front().x == 0.0);
  CHECK(p.back().x == Approx(static_cast<double>(n - 1) * 0.02));
  double ymax = -1e300, ymin = 1e300, xmax = 0, xmin = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (i > 0) REQUIRE(p[i].x >= p[i - 1].x);
    if (p[i].y > ymax) { ymax = p[i].y; xmax = p[i].x; }
    if (p[i].y < ymin) { ymin = p[i].y; xmin = p[i].x; }
  }
  CHECK(ymax == 100.0);
  CHECK(xmax == Approx(static_cast<double>(spike) * 0.02));
  CHECK(ymin == -50.0);
  CHECK(xmin == Approx(static_cast<double>(dip) * 0.02));
  // The envelope elsewhere: the sine's own extremes (±1.01) survive too.
  int near_top = 0;
  for (const PlotPoint& q : p)
    if (q.y > 1.0 && q.y < 2.0) ++near_top;
  CHECK(near_top > 10);
}

TEST_CASE("MinMaxDecimator: every kept point is an input point", "[svg_plot]") {
  // All y in [10, 20], x in [5, 105): a merged empty bucket must not invent (0, 0).
  MinMaxDecimator d(50);
  for (int i = 0; i < 100000; ++i) d.add(5.0 + i * 0.001, 15.0 + 5.0 * std::sin(i * 0.01));
  const std::vector<PlotPoint> p = d.points();
  REQUIRE(!p.empty());
  CHECK(p.size() <= 200);
  for (const PlotPoint& q : p) {
    CHECK(q.x >= 5.0);
    CHECK(q.x < 105.0);
    CHECK(q.y >= 10.0);
    CHECK(q.y <= 20.0);
    // On the curve: x and y belong to the same input point.
    const double i = std::round((q.x - 5.0) / 0.001);
    CHECK(q.y == Approx(15.0 + 5.0 * std::sin(i * 0.01)).margin(1e-9));
  }
}

TEST_CASE("render_svg: well-formed, labels escaped, decimated series stay small", "[svg_plot]") {
  Figure f;
  f.title = "test <figure> & \"quotes\"";
  f.subtitle = "file \xFF name.csv";
  Panel a;
  a.title = "heading";
  a.y_label = "heading (deg)";
  a.fixed_y = true;
  a.y_min = 0;
  a.y_max = 360;
  a.y_tick_step = 90;
  MinMaxDecimator d(static_cast<std::size_t>(plot_area_width(f.width_px)));
  for (int i = 0; i < 200000; ++i) d.add(i * 0.01, std::fmod(i * 0.05, 360.0));
  Series s;
  s.label = "reference <ref>";
  s.style = SeriesStyle::dots;
  s.points = d.points();
  a.series.push_back(s);
  Series l;
  l.label = "error";
  l.break_jump = 180;
  l.points = {{0, 170}, {1, -170}, {2, -160}, {3, 10}};
  a.series.push_back(l);
  Band b;
  b.y_lo = 10;
  b.y_hi = 20;
  b.label = "range";
  a.bands.push_back(b);
  HLine h;
  h.y = 30;
  h.label = "limit";
  a.hlines.push_back(h);
  Panel empty;
  empty.title = "nothing";
  f.panels = {a, empty};
  const std::string svg = render_svg(f);
  INFO(svg.substr(0, 2000));
  CHECK(magcal::test::xml_problem(svg) == "");
  CHECK(svg.rfind("<?xml", 0) == 0);
  CHECK(svg.find("test &lt;figure&gt; &amp; &quot;quotes&quot;") != std::string::npos);
  CHECK(svg.find("reference &lt;ref&gt;") != std::string::npos);
  CHECK(svg.find("file \xEF\xBF\xBD name.csv") != std::string::npos);
  CHECK(svg.find("no data") != std::string::npos);  // the empty panel says so
  CHECK(svg.find(">range<") != std::string::npos);
  CHECK(svg.find(">limit<") != std::string::npos);
  CHECK(svg.find(">heading (deg)<") != std::string::npos);
  CHECK(svg.find(">time (s)<") != std::string::npos);
  CHECK(svg.find(">360<") != std::string::npos);  // y tick labels every 90°
  CHECK(svg.find(">270<") != std::string::npos);
  // Self-contained: no external references, scripts or web fonts.
  CHECK(svg.find("<script") == std::string::npos);
  CHECK(svg.find("href") == std::string::npos);
  CHECK(svg.find("@import") == std::string::npos);
  // The jump 170 -> -170 lifts the pen: the error series is two pieces (a
  // polyline of 1 point is drawn as a dot).
  const std::size_t g = svg.find("data-label=\"error\"");
  REQUIRE(g != std::string::npos);
  const std::string group = svg.substr(g, svg.find("</g>", g) - g);
  CHECK(group.find("<circle") != std::string::npos);
  CHECK(group.find("<polyline") != std::string::npos);
  CHECK(svg.size() < 200000);
}

namespace {

/// The polylines of the group `<g data-label="LABEL">` as lists of (x, y) pixels.
std::vector<std::vector<PlotPoint>> polylines_of(const std::string& svg, const std::string& label) {
  std::vector<std::vector<PlotPoint>> out;
  const std::size_t g = svg.find("<g data-label=\"" + label + "\">");
  if (g == std::string::npos) return out;
  const std::string group = svg.substr(g, svg.find("</g>", g) - g);
  for (std::size_t at = group.find("points=\""); at != std::string::npos; at = group.find("points=\"", at + 1)) {
    const std::size_t b = at + 8, e = group.find('"', b);
    std::istringstream in(group.substr(b, e - b));
    std::vector<PlotPoint> line;
    for (std::string xy; in >> xy;) {
      const std::size_t c = xy.find(',');
      line.push_back({std::stod(xy.substr(0, c)), std::stod(xy.substr(c + 1))});
    }
    out.push_back(line);
  }
  return out;
}

using magcal::test::count_of;

}  // namespace

TEST_CASE("StrideDecimator: bounded, deterministic, every kept point an input point", "[svg_plot]") {
  StrideDecimator d(100);
  for (int i = 0; i < 100; ++i) d.add(i, -i);
  CHECK(d.points().size() == 100);  // below the bound: all kept
  for (int i = 100; i < 1000000; ++i) d.add(i, -i);
  d.add(std::nan(""), 1.0);  // ignored
  CHECK(d.count() == 1000000u);
  const std::vector<PlotPoint>& p = d.points();
  CHECK(p.size() <= 100);
  CHECK(p.size() >= 50);  // halving keeps at least half the bound
  // Evenly spread over the whole input (a stride, not the first points).
  CHECK(p.front().x == 0.0);
  CHECK(p.back().x > 1000000 - 2.0 * 1000000 / 50);
  for (std::size_t i = 0; i < p.size(); ++i) {
    CHECK(p[i].y == -p[i].x);
    if (i > 0) CHECK(p[i].x - p[i - 1].x == p[1].x - p[0].x);
  }
  StrideDecimator e(100);
  for (int i = 0; i < 1000000; ++i) e.add(i, -i);
  CHECK(e.points().size() == p.size());
}

TEST_CASE("SpanCollector: consecutive rows make one span, the count stays bounded", "[svg_plot]") {
  SpanCollector c;
  for (int i = 0; i < 100; ++i) c.add(i * 0.1, (i >= 10 && i < 20) || i == 50 || i >= 90);
  REQUIRE(c.spans().size() == 3);
  CHECK(c.spans()[0].x == Approx(1.0));
  CHECK(c.spans()[0].y == Approx(1.9));
  CHECK(c.spans()[1].x == c.spans()[1].y);  // one row: zero width (drawn one pixel wide)
  CHECK(c.spans()[2].y == Approx(9.9));
  CHECK(c.rows_in() == 21u);

  // A condition flickering every other row for 1e6 rows: few spans, covering every row with it.
  SpanCollector f(50);
  for (int i = 0; i < 1000000; ++i) f.add(i, i % 2 == 0 || (i > 500000 && i < 600000));
  CHECK(f.spans().size() <= 50);
  CHECK(f.spans().front().x == 0.0);
  CHECK(f.spans().back().y == 999998.0);
  for (std::size_t i = 1; i < f.spans().size(); ++i) CHECK(f.spans()[i].x > f.spans()[i - 1].y);
}

TEST_CASE("render_svg: a wrapped quantity draws no line through the panel", "[svg_plot]") {
  Figure f;
  Panel p;
  p.fixed_y = true;
  p.y_min = -180;
  p.y_max = 180;
  Series roll;
  roll.label = "roll";
  roll.wrap_period = 360;
  roll.points = {{0, 170}, {1, -170}, {2, -160}, {3, 170}, {4, 175}};
  Series plain = roll;  // without the wrap: the vertical lines of the issue
  plain.label = "plain";
  plain.wrap_period = 0;
  p.series = {roll, plain};
  f.panels = {p};
  const std::string svg = render_svg(f);
  CHECK(magcal::test::xml_problem(svg) == "");
  // Pixel height of the plot area: the distance between the y ticks at −180 and 180.
  const auto lines = polylines_of(svg, "roll");
  REQUIRE(lines.size() == 3);  // broken at each of the two wraps
  double max_jump = 0;
  for (const auto& l : lines)
    for (std::size_t i = 1; i < l.size(); ++i) max_jump = std::max(max_jump, std::abs(l[i].y - l[i - 1].y));
  const auto plain_lines = polylines_of(svg, "plain");
  REQUIRE(plain_lines.size() == 1);
  double plain_jump = 0;
  for (std::size_t i = 1; i < plain_lines[0].size(); ++i)
    plain_jump = std::max(plain_jump, std::abs(plain_lines[0][i].y - plain_lines[0][i - 1].y));
  // 340° of a 360° panel vs the 20° that really separate 170° and −170°.
  CHECK(plain_jump > 0.9 * 340.0 / 360.0 * 100);
  CHECK(max_jump < plain_jump / 10);
  // Each piece leaves the panel at the wrap: its end point is outside ±180°, where the clip path cuts it.
  CHECK(lines[0].size() == 2);
  CHECK(lines[1].front().x == lines[0].front().x);
}

TEST_CASE("render_svg: dot sizes and opacity, shaded x spans and event lines with legend entries", "[svg_plot]") {
  Figure f;
  Panel p;
  p.title = "t";
  Series big, small;
  big.label = "reference";
  big.style = small.style = SeriesStyle::dots;
  big.dot_px = 6;
  big.opacity = 0.25;
  big.points = {{0, 1}, {10, 2}};
  small.label = "calibrated";
  small.dot_px = 2;
  small.points = {{0, 1}, {10, 2}};
  p.series = {big, small};
  XBands xb;
  xb.label = "excluded";
  xb.spans = {{2, 3}, {5, 5}};
  p.x_bands.push_back(xb);
  XBands none;  // no spans: neither drawn nor in the legend
  none.label = "never";
  p.x_bands.push_back(none);
  VLines ev;
  ev.label = "calibrated event";
  ev.x = {4, 7};
  p.vlines.push_back(ev);
  f.panels = {p};
  const std::string svg = render_svg(f);
  INFO(svg);
  CHECK(magcal::test::xml_problem(svg) == "");
  const std::size_t r = svg.find("<g data-label=\"reference\">"), c = svg.find("<g data-label=\"calibrated\">");
  REQUIRE(r < c);
  CHECK(svg.find("h6v6h-6z", r) < c);
  CHECK(svg.find("fill-opacity=\"0.25\"", r) < c);
  CHECK(svg.find("h2v2h-2z", c) != std::string::npos);
  const std::size_t xg = svg.find("<g data-xbands=\"excluded\"");
  REQUIRE(xg != std::string::npos);
  CHECK(count_of(svg.substr(xg, svg.find("</g>", xg) - xg), "<rect ") == 2);
  CHECK(svg.find(">excluded<") != std::string::npos);
  CHECK(svg.find("never") == std::string::npos);
  const std::size_t vg = svg.find("<g data-vlines=\"calibrated event\"");
  REQUIRE(vg != std::string::npos);
  CHECK(count_of(svg.substr(vg, svg.find("</g>", vg) - vg), "<line ") == 2);
  CHECK(svg.find(">calibrated event<") != std::string::npos);
  // The bands lie under the series, the event lines over them.
  CHECK(xg < r);
  CHECK(vg > c);
}

TEST_CASE("render_svg: the scatter row has equal scales and one range for all its panels", "[svg_plot]") {
  Figure f;
  Panel p;
  Series s;
  s.points = {{0, 0}, {1, 1}};
  p.series = {s};
  f.panels = {p};
  f.scatter_title = "Field view";
  for (int k = 0; k < 3; ++k) {
    ScatterPanel sp;
    sp.title = "view " + std::to_string(k);
    sp.x_label = "x (µT)";
    sp.y_label = "y (µT)";
    Series cloud;
    cloud.label = "raw";
    // A cloud 4 wide and 1 high, off centre; the circle of radius 2 at the origin.
    for (int i = 0; i <= 40; ++i) cloud.points.push_back({10 + i * 0.1, 5.0 + (i % 2)});
    sp.series.push_back(cloud);
    Circle c;
    c.r = 2;
    c.label = "model |h|";
    sp.circles.push_back(c);
    f.scatter.push_back(sp);
  }
  const std::string svg = render_svg(f);
  CHECK(magcal::test::xml_problem(svg) == "");
  CHECK(count_of(svg, "<g data-scatter=") == 3);
  CHECK(svg.find(">Field view<") != std::string::npos);
  CHECK(svg.find(">model |h|<") != std::string::npos);  // legend of the row
  // Equal scales: a square plot area; the circle's pixel radius is r over the shared span.
  const std::size_t g = svg.find("<g data-scatter=\"view 1\">");
  REQUIRE(g != std::string::npos);
  const std::size_t rect = svg.find("<rect ", g);
  auto attr = [&](std::size_t from, const std::string& name) {
    const std::size_t a = svg.find(" " + name + "=\"", from) + name.size() + 3;
    return std::stod(svg.substr(a, svg.find('"', a) - a));
  };
  const double w = attr(rect, "width"), h = attr(rect, "height");
  CHECK(w == h);
  CHECK(w >= 60);
  // Shared range: x from −2 (circle) to 14 (cloud) = 16, widened 6 %; the circle is 4 of it.
  const std::size_t circ = svg.find("<circle data-label=\"model |h|\"", g);
  REQUIRE(circ != std::string::npos);
  CHECK(attr(circ, "r") == Approx(2.0 / (1.06 * 16.0) * w).margin(0.1));
  CHECK(svg.size() < 100000);
}
