// The CLI's SVG writer (apps/magcal/svg_plot.hpp): nice ticks, tick labels,
// escaping, streaming min/max decimation, and a well-formed document.
#include "svg_plot.hpp"
#include "xml_check.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>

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
