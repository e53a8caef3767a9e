#include "svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace magcal::cli {

namespace {

// Layout (pixels).
constexpr int margin_left = 74;
constexpr int margin_right = 24;
constexpr int figure_header = 54;   // title + subtitle
constexpr int panel_header = 40;    // panel title, note
constexpr int panel_footer = 36;    // x tick labels + x label
constexpr int figure_footer = 8;
constexpr double char_width_px = 6.6;  // average width of a 12 px sans-serif character

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

struct Range {
  double lo{std::numeric_limits<double>::infinity()};
  double hi{-std::numeric_limits<double>::infinity()};
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
};

/// Widens a degenerate or empty range so that it can be mapped to pixels.
Range usable(Range r, double pad_fraction) {
  if (r.empty()) return Range{0.0, 1.0};
  if (r.hi == r.lo) {
    const double d = r.lo == 0.0 ? 1.0 : std::abs(r.lo) * 0.05;
    return Range{r.lo - d, r.hi + d};
  }
  const double pad = (r.hi - r.lo) * pad_fraction;
  return Range{r.lo - pad, r.hi + pad};
}

struct Mapper {
  double x0, x1, px0, px1;
  double operator()(double v) const { return px0 + (v - x0) / (x1 - x0) * (px1 - px0); }
};

void text(std::string& s, double x, double y, const std::string& content, int size, const char* anchor,
          const char* extra = "") {
  s += "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\" font-size=\"" + std::to_string(size) +
       "\" text-anchor=\"" + anchor + "\"" + extra + ">" + svg_escape(content) + "</text>\n";
}

void legend_swatch(std::string& s, double x, double y, const std::string& color, int kind) {
  // kind 0: line, 1: dots, 2: band, 3: dashed line
  const std::string c = svg_escape(color);
  if (kind == 2) {
    s += "<rect x=\"" + num(x) + "\" y=\"" + num(y - 8) + "\" width=\"18\" height=\"10\" fill=\"" + c +
         "\" fill-opacity=\"0.18\" stroke=\"" + c + "\" stroke-opacity=\"0.5\"/>\n";
  } else if (kind == 1) {
    s += "<rect x=\"" + num(x + 6) + "\" y=\"" + num(y - 6) + "\" width=\"6\" height=\"6\" fill=\"" + c + "\"/>\n";
  } else {
    s += "<line x1=\"" + num(x) + "\" y1=\"" + num(y - 3) + "\" x2=\"" + num(x + 18) + "\" y2=\"" + num(y - 3) +
         "\" stroke=\"" + c + "\" stroke-width=\"2\"" + (kind == 3 ? " stroke-dasharray=\"5,3\"" : "") + "/>\n";
  }
}

void render_series(std::string& s, const Series& se, const Mapper& mx, const Mapper& my) {
  const std::string c = svg_escape(se.color);
  s += "<g data-label=\"" + svg_escape(se.label) + "\">\n";
  if (se.style == SeriesStyle::dots) {
    std::string d;
    for (const PlotPoint& p : se.points) d += "M" + num(mx(p.x) - 1) + " " + num(my(p.y) - 1) + "h2v2h-2z";
    if (!d.empty()) s += "<path d=\"" + d + "\" fill=\"" + c + "\"/>\n";
  } else {
    std::string pts;
    int n = 0;
    auto flush = [&]() {
      if (n >= 2)
        s += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + c +
             "\" stroke-width=\"1.3\" stroke-linejoin=\"round\"" + (se.dashed ? " stroke-dasharray=\"5,3\"" : "") +
             "/>\n";
      else if (n == 1)  // a lone point between two breaks: a dot
        s += "<circle cx=\"" + pts.substr(0, pts.find(',')) + "\" cy=\"" + pts.substr(pts.find(',') + 1) +
             "\" r=\"1.2\" fill=\"" + c + "\"/>\n";
      pts.clear();
      n = 0;
    };
    for (std::size_t i = 0; i < se.points.size(); ++i) {
      const PlotPoint& p = se.points[i];
      if (i > 0 && se.break_jump > 0 && std::abs(p.y - se.points[i - 1].y) > se.break_jump) flush();
      if (n) pts += ' ';
      pts += num(mx(p.x)) + "," + num(my(p.y));
      ++n;
    }
    flush();
  }
  s += "</g>\n";
}

}  // namespace

Ticks nice_ticks(double lo, double hi, int max_ticks) {
  Ticks t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) {
    t.values.push_back(0.0);
    return t;
  }
  if (lo > hi) std::swap(lo, hi);
  if (lo == hi) {
    t.values.push_back(lo);
    return t;
  }
  max_ticks = std::max(max_ticks, 3);
  const double raw = (hi - lo) / (max_ticks - 1);
  const int k = static_cast<int>(std::floor(std::log10(raw)));
  const double mag = std::pow(10.0, k);
  static const double mult[] = {1.0, 2.0, 2.5, 5.0, 10.0};
  for (double m : mult) {
    const double step = m * mag;
    const double first = std::ceil(lo / step - 1e-9), last = std::floor(hi / step + 1e-9);
    if (last - first + 1 > max_ticks) continue;
    t.step = step;
    for (double i = first; i <= last; i += 1.0) t.values.push_back(i * step == 0.0 ? 0.0 : i * step);
    // 2.5 × 10^k needs one digit more than 10^k; 10 × 10^k one less.
    t.decimals = m == 2.5 ? std::max(0, 1 - k) : std::max(0, m == 10.0 ? -(k + 1) : -k);
    break;
  }
  return t;
}

std::string tick_label(double value, int decimals) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", std::clamp(decimals, 0, 12), value);
  std::string s = b;
  if (s[0] == '-' && s.find_first_not_of("0.", 1) == std::string::npos) s.erase(0, 1);
  return s;
}

std::string svg_escape(std::string_view in) {
  std::string out;
  out.reserve(in.size());
  const auto* p = reinterpret_cast<const unsigned char*>(in.data());
  const std::size_t n = in.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = p[i];
    if (c < 0x80) {
      switch (c) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        case '\'': out += "&#39;"; break;
        case '\t': case '\n': case '\r': out += ' '; break;
        default:
          if (c < 0x20) out += "\xEF\xBF\xBD";
          else out += static_cast<char>(c);
      }
      ++i;
      continue;
    }
    // A well-formed UTF-8 sequence is copied; anything else becomes U+FFFD.
    std::size_t len = c >= 0xC2 && c <= 0xDF ? 2 : c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
    bool ok = len > 0 && i + len <= n;
    for (std::size_t j = 1; ok && j < len; ++j) ok = (p[i + j] & 0xC0) == 0x80;
    if (ok && len == 3) {
      ok = !(c == 0xE0 && p[i + 1] < 0xA0) && !(c == 0xED && p[i + 1] >= 0xA0);  // overlong, surrogates
      // U+FFFE and U+FFFF are not XML characters.
      ok = ok && !(c == 0xEF && p[i + 1] == 0xBF && (p[i + 2] == 0xBE || p[i + 2] == 0xBF));
    }
    if (ok && len == 4) ok = !(c == 0xF0 && p[i + 1] < 0x90) && !(c == 0xF4 && p[i + 1] >= 0x90);
    if (ok) {
      out.append(in.substr(i, len));
      i += len;
    } else {
      out += "\xEF\xBF\xBD";
      ++i;
    }
  }
  return out;
}

MinMaxDecimator::MinMaxDecimator(std::size_t max_buckets) : max_buckets_(std::max<std::size_t>(max_buckets, 1)) {}

void MinMaxDecimator::add(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  ++count_;
  if (bucketed_) {
    add_to_buckets(PlotPoint{x, y});
    return;
  }
  raw_.push_back(PlotPoint{x, y});
  if (raw_.size() > 2 * max_buckets_) start_buckets();
}

void MinMaxDecimator::start_buckets() {
  x0_ = raw_.front().x;
  const double span = raw_.back().x - x0_;
  // Half the buckets for what is there, so the series can grow before coarsening.
  width_ = span > 0 ? span / static_cast<double>(std::max<std::size_t>(max_buckets_ / 2, 1))
                    : std::max(std::abs(x0_), 1.0) * 1e-9;
  bucketed_ = true;
  std::vector<PlotPoint> raw;
  raw.swap(raw_);
  for (const PlotPoint& p : raw) add_to_buckets(p);
}

namespace {
constexpr double nan_x = std::numeric_limits<double>::quiet_NaN();
constexpr PlotPoint no_point{nan_x, nan_x};
}  // namespace

void MinMaxDecimator::coarsen() {
  // Empty buckets have first.x NaN.
  std::vector<Bucket> merged((buckets_.size() + 1) / 2, Bucket{no_point, no_point, no_point, no_point});
  for (std::size_t i = 0; i < buckets_.size(); ++i) {
    Bucket& m = merged[i / 2];
    const Bucket& b = buckets_[i];
    if (std::isnan(b.first.x)) continue;
    if (std::isnan(m.first.x)) {
      m = b;
      continue;
    }
    m.last = b.last;
    if (b.min.y < m.min.y) m.min = b.min;
    if (b.max.y > m.max.y) m.max = b.max;
  }
  buckets_.swap(merged);
  width_ *= 2.0;
}

void MinMaxDecimator::add_to_buckets(const PlotPoint& p) {
  auto index = [&]() {
    const double k = std::floor((p.x - x0_) / width_);
    return k <= 0 ? std::size_t(0) : k >= 1e15 ? std::size_t(1e15) : static_cast<std::size_t>(k);
  };
  std::size_t k = index();
  while (k >= max_buckets_) {
    coarsen();
    k = index();
  }
  if (!buckets_.empty() && k + 1 < buckets_.size()) k = buckets_.size() - 1;  // x went back: current bucket
  if (k >= buckets_.size()) buckets_.resize(k + 1, Bucket{no_point, no_point, no_point, no_point});
  Bucket& b = buckets_[k];
  if (std::isnan(b.first.x)) {
    b = Bucket{p, p, p, p};
    return;
  }
  b.last = p;
  if (p.y < b.min.y) b.min = p;
  if (p.y > b.max.y) b.max = p;
}

std::vector<PlotPoint> MinMaxDecimator::points() const {
  if (!bucketed_) return raw_;
  std::vector<PlotPoint> out;
  out.reserve(buckets_.size() * 4);
  for (const Bucket& b : buckets_) {
    if (std::isnan(b.first.x)) continue;
    PlotPoint q[4] = {b.first, b.min, b.max, b.last};
    std::stable_sort(q, q + 4, [](const PlotPoint& a, const PlotPoint& c) { return a.x < c.x; });
    for (const PlotPoint& p : q)
      if (out.empty() || out.back().x != p.x || out.back().y != p.y) out.push_back(p);
  }
  return out;
}

int plot_area_width(int width_px) { return std::max(width_px - margin_left - margin_right, 50); }

std::string render_svg(const Figure& f) {
  const int width = std::max(f.width_px, margin_left + margin_right + 50);
  const int panel_h = std::max(f.panel_height_px, panel_header + panel_footer + 40);
  const int n_panels = static_cast<int>(f.panels.size());
  const int height = figure_header + n_panels * panel_h + figure_footer;
  const double left = margin_left, right = width - margin_right;

  // The shared x range.
  Range xr;
  for (const Panel& p : f.panels)
    for (const Series& se : p.series)
      if (!se.points.empty()) {
        xr.add(se.points.front().x);
        xr.add(se.points.back().x);
        for (const PlotPoint& q : se.points) xr.add(q.x);
      }
  const Range xu = usable(xr, 0.0);
  const Mapper mx{xu.lo, xu.hi, left, right};
  const Ticks xt = nice_ticks(xu.lo, xu.hi, std::max(3, static_cast<int>((right - left) / 90)));

  std::string s;
  s.reserve(1 << 16);
  s += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(width) + "\" height=\"" +
       std::to_string(height) + "\" viewBox=\"0 0 " + std::to_string(width) + " " + std::to_string(height) +
       "\" font-family=\"sans-serif\">\n";
  s += "<title>" + svg_escape(f.title) + "</title>\n";
  s += "<rect x=\"0\" y=\"0\" width=\"" + std::to_string(width) + "\" height=\"" + std::to_string(height) +
       "\" fill=\"#ffffff\"/>\n";
  text(s, left, 22, f.title, 16, "start", " font-weight=\"bold\"");
  if (!f.subtitle.empty()) text(s, left, 40, f.subtitle, 11, "start", " fill=\"#555555\"");

  for (int pi = 0; pi < n_panels; ++pi) {
    const Panel& p = f.panels[static_cast<std::size_t>(pi)];
    const double top = figure_header + pi * panel_h;
    const double y0 = top + panel_header, y1 = top + panel_h - panel_footer;

    Range yr;
    bool any = false;
    for (const Series& se : p.series)
      for (const PlotPoint& q : se.points) {
        yr.add(q.y);
        any = true;
      }
    for (const Band& b : p.bands) {
      yr.add(b.y_lo);
      yr.add(b.y_hi);
    }
    for (const HLine& h : p.hlines) yr.add(h.y);
    const Range yu = p.fixed_y ? Range{p.y_min, p.y_max} : usable(yr, 0.05);
    const Mapper my{yu.lo, yu.hi, y1, y0};
    Ticks yt = nice_ticks(yu.lo, yu.hi, std::max(3, static_cast<int>((y1 - y0) / 32)));
    if (p.y_tick_step > 0 && (yu.hi - yu.lo) / p.y_tick_step <= 20) {
      yt = Ticks{};
      yt.step = p.y_tick_step;
      for (double i = std::ceil(yu.lo / p.y_tick_step - 1e-9); i * p.y_tick_step <= yu.hi * (1 + 1e-12); i += 1.0)
        yt.values.push_back(i * p.y_tick_step);
      yt.decimals = p.y_tick_step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(p.y_tick_step) - 1e-9));
    }

    s += "<g data-panel=\"" + svg_escape(p.title) + "\">\n";
    text(s, left, top + 15, p.title, 13, "start", " font-weight=\"bold\"");
    if (!p.note.empty()) text(s, left, top + 30, p.note, 11, "start", " fill=\"#444444\"");

    // Legend, right-aligned on the title line: series, bands, lines.
    struct Entry {
      std::string label, color;
      int kind;
    };
    std::vector<Entry> entries;
    for (const Series& se : p.series)
      if (!se.label.empty())
        entries.push_back({se.label, se.color, se.style == SeriesStyle::dots ? 1 : se.dashed ? 3 : 0});
    for (const Band& b : p.bands)
      if (!b.label.empty()) entries.push_back({b.label, b.color, 2});
    for (const HLine& h : p.hlines)
      if (!h.label.empty()) entries.push_back({h.label, h.color, 3});
    double lx = right;
    std::string legend;
    for (auto it = entries.rbegin(); it != entries.rend(); ++it) {
      const double w = 24 + char_width_px * static_cast<double>(it->label.size()) * 11.0 / 12.0;
      lx -= w + 10;
      legend_swatch(legend, lx, top + 15, it->color, it->kind);
      text(legend, lx + 22, top + 15, it->label, 11, "start");
    }
    if (!legend.empty()) s += "<g class=\"legend\">\n" + legend + "</g>\n";

    // Frame, grid, ticks.
    s += "<rect x=\"" + num(left) + "\" y=\"" + num(y0) + "\" width=\"" + num(right - left) + "\" height=\"" +
         num(y1 - y0) + "\" fill=\"#fbfbfb\" stroke=\"#999999\"/>\n";
    for (double v : yt.values) {
      const double y = my(v);
      if (y < y0 - 0.5 || y > y1 + 0.5) continue;
      s += "<line x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(right) + "\" y2=\"" + num(y) +
           "\" stroke=\"#e3e3e3\"/>\n";
      text(s, left - 6, y + 4, tick_label(v, yt.decimals), 11, "end");
    }
    for (double v : xt.values) {
      const double x = mx(v);
      if (x < left - 0.5 || x > right + 0.5) continue;
      s += "<line x1=\"" + num(x) + "\" y1=\"" + num(y0) + "\" x2=\"" + num(x) + "\" y2=\"" + num(y1) +
           "\" stroke=\"#e3e3e3\"/>\n";
      text(s, x, y1 + 14, tick_label(v, xt.decimals), 11, "middle");
    }
    text(s, (left + right) / 2, y1 + 30, f.x_label, 11, "middle");
    text(s, 14, (y0 + y1) / 2, p.y_label, 11, "middle",
         (" transform=\"rotate(-90 14 " + num((y0 + y1) / 2) + ")\"").c_str());

    // Data, clipped to the plot area.
    const std::string clip = "clip" + std::to_string(pi);
    s += "<clipPath id=\"" + clip + "\"><rect x=\"" + num(left) + "\" y=\"" + num(y0) + "\" width=\"" +
         num(right - left) + "\" height=\"" + num(y1 - y0) + "\"/></clipPath>\n";
    s += "<g clip-path=\"url(#" + clip + ")\">\n";
    for (const Band& b : p.bands) {
      const double ya = my(std::max(b.y_lo, b.y_hi)), yb = my(std::min(b.y_lo, b.y_hi));
      s += "<rect x=\"" + num(left) + "\" y=\"" + num(ya) + "\" width=\"" + num(right - left) + "\" height=\"" +
           num(std::max(yb - ya, 0.5)) + "\" fill=\"" + svg_escape(b.color) + "\" fill-opacity=\"0.15\"/>\n";
    }
    for (const HLine& h : p.hlines) {
      const double y = my(h.y);
      s += "<line x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(right) + "\" y2=\"" + num(y) +
           "\" stroke=\"" + svg_escape(h.color) + "\" stroke-width=\"1.2\" stroke-dasharray=\"6,4\"/>\n";
    }
    for (const Series& se : p.series) render_series(s, se, mx, my);
    s += "</g>\n";
    if (!any) text(s, (left + right) / 2, (y0 + y1) / 2, "no data", 13, "middle", " fill=\"#888888\"");
    s += "</g>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace magcal::cli
