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

std::string opacity_attr(const char* name, double opacity) {
  if (!(opacity < 1.0)) return "";
  char b[48];
  std::snprintf(b, sizeof b, " %s=\"%.2f\"", name, std::max(opacity, 0.05));
  return b;
}

// Legend swatch kinds.
enum SwatchKind { swatch_line = 0, swatch_dots = 1, swatch_band = 2, swatch_dashed = 3, swatch_circle = 4 };

void legend_swatch(std::string& s, double x, double y, const std::string& color, int kind, double dot_px = 6,
                   double opacity = 1) {
  const std::string c = svg_escape(color);
  if (kind == swatch_band) {
    s += "<rect x=\"" + num(x) + "\" y=\"" + num(y - 8) + "\" width=\"18\" height=\"10\" fill=\"" + c +
         "\" fill-opacity=\"0.18\" stroke=\"" + c + "\" stroke-opacity=\"0.5\"/>\n";
  } else if (kind == swatch_dots) {
    const double d = std::clamp(dot_px + 2, 4.0, 9.0);  // a little larger than on the plot: readable
    s += "<rect x=\"" + num(x + 9 - d / 2) + "\" y=\"" + num(y - 3 - d / 2) + "\" width=\"" + num(d) +
         "\" height=\"" + num(d) + "\" fill=\"" + c + "\"" + opacity_attr("fill-opacity", opacity) + "/>\n";
  } else if (kind == swatch_circle) {
    s += "<circle cx=\"" + num(x + 9) + "\" cy=\"" + num(y - 3) + "\" r=\"6\" fill=\"none\" stroke=\"" + c +
         "\" stroke-width=\"1.5\" stroke-dasharray=\"3,2\"/>\n";
  } else {
    s += "<line x1=\"" + num(x) + "\" y1=\"" + num(y - 3) + "\" x2=\"" + num(x + 18) + "\" y2=\"" + num(y - 3) +
         "\" stroke=\"" + c + "\" stroke-width=\"2\"" + (kind == swatch_dashed ? " stroke-dasharray=\"5,3\"" : "") +
         opacity_attr("stroke-opacity", opacity) + "/>\n";
  }
}

struct LegendEntry {
  std::string label, color;
  int kind;
  double dot_px{6}, opacity{1};
};

LegendEntry entry_of(const Series& se) {
  return {se.label, se.color, se.style == SeriesStyle::dots ? swatch_dots : se.dashed ? swatch_dashed : swatch_line,
          se.dot_px, se.opacity};
}

/// Draws a legend right-aligned at `right` on the line y, continuing on the line
/// y + 15 when an entry would reach x = `min_x` (the end of the title).
void render_legend(std::string& s, const std::vector<LegendEntry>& entries, double right, double y, double min_x,
                   double min_x_second_line) {
  double lx = right, ly = y;
  bool second = false;
  std::string legend;
  for (auto it = entries.rbegin(); it != entries.rend(); ++it) {
    const double w = 24 + char_width_px * static_cast<double>(it->label.size()) * 11.0 / 12.0;
    if (lx - w - 10 < min_x && !second && lx < right) {
      second = true;
      lx = right;
      ly = y + 15;
      min_x = min_x_second_line;
    }
    lx -= w + 10;
    legend_swatch(legend, lx, ly, it->color, it->kind, it->dot_px, it->opacity);
    text(legend, lx + 22, ly, it->label, 11, "start");
  }
  if (!legend.empty()) s += "<g class=\"legend\">\n" + legend + "</g>\n";
}

double text_width(const std::string& t, int size_px) {
  // Bytes overestimate multi-byte characters a little: a safe estimate for layout.
  return char_width_px * static_cast<double>(t.size()) * size_px / 12.0;
}

void render_dots(std::string& s, const Series& se, const Mapper& mx, const Mapper& my) {
  const double d = std::clamp(se.dot_px, 0.5, 20.0), h = d / 2;
  std::string path;
  char side_text[32];
  std::snprintf(side_text, sizeof side_text, "%g", d);  // "2", "3.5": short, the path repeats it per point
  const std::string side = side_text;
  for (const PlotPoint& p : se.points)
    path += "M" + num(mx(p.x) - h) + " " + num(my(p.y) - h) + "h" + side + "v" + side + "h-" + side + "z";
  if (!path.empty())
    s += "<path d=\"" + path + "\" fill=\"" + svg_escape(se.color) + "\"" + opacity_attr("fill-opacity", se.opacity) +
         "/>\n";
}

void render_series(std::string& s, const Series& se, const Mapper& mx, const Mapper& my) {
  const std::string c = svg_escape(se.color);
  s += "<g data-label=\"" + svg_escape(se.label) + "\">\n";
  if (se.style == SeriesStyle::dots) {
    render_dots(s, se, mx, my);
  } else {
    std::string pts;
    int n = 0;
    auto flush = [&]() {
      if (n >= 2)
        s += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + c +
             "\" stroke-width=\"1.3\" stroke-linejoin=\"round\"" + (se.dashed ? " stroke-dasharray=\"5,3\"" : "") +
             opacity_attr("stroke-opacity", se.opacity) + "/>\n";
      else if (n == 1)  // a lone point between two breaks: a dot
        s += "<circle cx=\"" + pts.substr(0, pts.find(',')) + "\" cy=\"" + pts.substr(pts.find(',') + 1) +
             "\" r=\"1.2\" fill=\"" + c + "\"/>\n";
      pts.clear();
      n = 0;
    };
    auto point = [&](double x, double y) {
      if (n) pts += ' ';
      pts += num(mx(x)) + "," + num(my(y));
      ++n;
    };
    for (std::size_t i = 0; i < se.points.size(); ++i) {
      const PlotPoint& p = se.points[i];
      if (i > 0) {
        const PlotPoint& q = se.points[i - 1];
        const double dy = p.y - q.y;
        if (se.wrap_period > 0 && std::abs(dy) > se.wrap_period / 2) {
          // Wrapped: continue to p unwrapped (outside the panel, clipped), then
          // start again from q unwrapped the other way.
          const double k = dy > 0 ? -se.wrap_period : se.wrap_period;
          point(p.x, p.y + k);
          flush();
          point(q.x, q.y - k);
        } else if (se.break_jump > 0 && std::abs(dy) > se.break_jump) {
          flush();
        }
      }
      point(p.x, p.y);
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

StrideDecimator::StrideDecimator(std::size_t max_points) : max_points_(std::max<std::size_t>(max_points, 2)) {
  kept_.reserve(max_points_ + 1);
}

void StrideDecimator::add(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  if (count_++ % stride_ != 0) return;
  kept_.push_back(PlotPoint{x, y});
  if (kept_.size() > max_points_) {
    // Keep the points with index ≡ 0 (mod 2 × stride): every other kept one.
    std::size_t j = 0;
    for (std::size_t i = 0; i < kept_.size(); i += 2) kept_[j++] = kept_[i];
    kept_.resize(j);
    stride_ *= 2;
  }
}

SpanCollector::SpanCollector(std::size_t max_spans) : max_spans_(std::max<std::size_t>(max_spans, 1)) {}

void SpanCollector::add(double x, bool in) {
  if (!std::isfinite(x)) return;
  if (!in) {
    open_ = false;
    return;
  }
  ++rows_in_;
  if (!spans_.empty() && (open_ || x - spans_.back().y <= gap_)) {
    spans_.back().y = std::max(spans_.back().y, x);
  } else {
    spans_.push_back(PlotPoint{x, x});
    if (spans_.size() > max_spans_) merge();
  }
  open_ = true;
}

void SpanCollector::merge() {
  double smallest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < spans_.size(); ++i) smallest = std::min(smallest, spans_[i].x - spans_[i - 1].y);
  gap_ = std::max(2 * gap_, smallest);
  std::size_t j = 0;
  for (std::size_t i = 1; i < spans_.size(); ++i) {
    if (spans_[i].x - spans_[j].y <= gap_)
      spans_[j].y = std::max(spans_[j].y, spans_[i].y);
    else
      spans_[++j] = spans_[i];
  }
  spans_.resize(j + 1);
}

int plot_area_width(int width_px) { return std::max(width_px - margin_left - margin_right, 50); }

namespace {

constexpr int scatter_header = 48;  // row title, note
constexpr int scatter_cell_header = 18;
constexpr int scatter_footer = 34;
constexpr int scatter_tick_room = 46;  // y tick labels left of each square

int scatter_side_px(const Figure& f, int width) {
  if (f.scatter.empty()) return 0;
  const double cell = (width - margin_left - margin_right + scatter_tick_room) / static_cast<double>(f.scatter.size());
  return static_cast<int>(std::clamp(cell - scatter_tick_room - 14, 60.0, 320.0));
}

void render_scatter_row(std::string& s, const Figure& f, int width, double top) {
  const int side = scatter_side_px(f, width);
  const double left0 = margin_left, right = width - margin_right;
  text(s, left0, top + 15, f.scatter_title, 13, "start", " font-weight=\"bold\"");
  if (!f.scatter_note.empty()) text(s, left0, top + 30, f.scatter_note, 11, "start", " fill=\"#444444\"");
  std::vector<LegendEntry> entries;
  for (const Series& se : f.scatter.front().series)
    if (!se.label.empty()) entries.push_back({se.label, se.color, swatch_dots, se.dot_px, se.opacity});
  for (const Circle& c : f.scatter.front().circles)
    if (!c.label.empty()) entries.push_back({c.label, c.color, swatch_circle});
  render_legend(s, entries, right, top + 15, left0 + text_width(f.scatter_title, 13) + 16,
                left0 + text_width(f.scatter_note, 11) + 16);

  // One range for every panel of the row, equal on both axes.
  Range xr, yr;
  bool any = false;
  for (const ScatterPanel& p : f.scatter) {
    for (const Series& se : p.series)
      for (const PlotPoint& q : se.points) {
        xr.add(q.x);
        yr.add(q.y);
        any = true;
      }
    for (const Circle& c : p.circles) {
      xr.add(c.cx - c.r);
      xr.add(c.cx + c.r);
      yr.add(c.cy - c.r);
      yr.add(c.cy + c.r);
    }
  }
  const Range xu = usable(xr, 0.0), yu = usable(yr, 0.0);
  const double half = 0.53 * std::max(xu.hi - xu.lo, yu.hi - yu.lo);
  const double cx = 0.5 * (xu.lo + xu.hi), cy = 0.5 * (yu.lo + yu.hi);

  const double cell = (right - left0 + scatter_tick_room) / static_cast<double>(f.scatter.size());
  for (std::size_t k = 0; k < f.scatter.size(); ++k) {
    const ScatterPanel& p = f.scatter[k];
    const double x0 = left0 + static_cast<double>(k) * cell, x1 = x0 + side;
    const double y0 = top + scatter_header + scatter_cell_header, y1 = y0 + side;
    const Mapper mx{cx - half, cx + half, x0, x1};
    const Mapper my{cy - half, cy + half, y1, y0};
    s += "<g data-scatter=\"" + svg_escape(p.title) + "\">\n";
    text(s, x0, y0 - 6, p.title, 12, "start", " font-weight=\"bold\"");
    s += "<rect x=\"" + num(x0) + "\" y=\"" + num(y0) + "\" width=\"" + num(side) + "\" height=\"" + num(side) +
         "\" fill=\"#fbfbfb\" stroke=\"#999999\"/>\n";
    // Each axis its own round ticks over the same span (equal scales).
    const Ticks tx = nice_ticks(cx - half, cx + half, std::max(3, side / 55));
    const Ticks ty = nice_ticks(cy - half, cy + half, std::max(3, side / 55));
    for (double v : tx.values) {
      const double x = mx(v);
      s += "<line x1=\"" + num(x) + "\" y1=\"" + num(y0) + "\" x2=\"" + num(x) + "\" y2=\"" + num(y1) +
           "\" stroke=\"#e3e3e3\"/>\n";
      text(s, x, y1 + 13, tick_label(v, tx.decimals), 10, "middle");
    }
    for (double v : ty.values) {
      const double y = my(v);
      s += "<line x1=\"" + num(x0) + "\" y1=\"" + num(y) + "\" x2=\"" + num(x1) + "\" y2=\"" + num(y) +
           "\" stroke=\"#e3e3e3\"/>\n";
      text(s, x0 - 4, y + 3.5, tick_label(v, ty.decimals), 10, "end");
    }
    text(s, (x0 + x1) / 2, y1 + 27, p.x_label, 11, "middle");
    text(s, x0 - scatter_tick_room + 8, (y0 + y1) / 2, p.y_label, 11, "middle",
         (" transform=\"rotate(-90 " + num(x0 - scatter_tick_room + 8) + " " + num((y0 + y1) / 2) + ")\"").c_str());
    const std::string clip = "sclip" + std::to_string(k);
    s += "<clipPath id=\"" + clip + "\"><rect x=\"" + num(x0) + "\" y=\"" + num(y0) + "\" width=\"" + num(side) +
         "\" height=\"" + num(side) + "\"/></clipPath>\n";
    s += "<g clip-path=\"url(#" + clip + ")\">\n";
    for (const Series& se : p.series) {
      s += "<g data-label=\"" + svg_escape(se.label) + "\">\n";
      render_dots(s, se, mx, my);
      s += "</g>\n";
    }
    for (const Circle& c : p.circles) {
      const double r_px = c.r / (2 * half) * side;
      s += "<circle data-label=\"" + svg_escape(c.label) + "\" cx=\"" + num(mx(c.cx)) + "\" cy=\"" + num(my(c.cy)) +
           "\" r=\"" + num(r_px) + "\" fill=\"none\" stroke=\"" + svg_escape(c.color) + "\" stroke-width=\"1.5\"" +
           (c.dashed ? " stroke-dasharray=\"6,4\"" : "") + "/>\n";
    }
    s += "</g>\n";
    if (!any) text(s, (x0 + x1) / 2, (y0 + y1) / 2, "no data", 12, "middle", " fill=\"#888888\"");
    s += "</g>\n";
  }
}

}  // namespace

std::string render_svg(const Figure& f) {
  const int width = std::max(f.width_px, margin_left + margin_right + 50);
  const int panel_h = std::max(f.panel_height_px, panel_header + panel_footer + 40);
  const int n_panels = static_cast<int>(f.panels.size());
  const int scatter_h =
      f.scatter.empty() ? 0 : scatter_header + scatter_cell_header + scatter_side_px(f, width) + scatter_footer;
  const int height = figure_header + n_panels * panel_h + scatter_h + figure_footer;
  const double left = margin_left, right = width - margin_right;

  // The shared x range.
  Range xr;
  for (const Panel& p : f.panels) {
    for (const Series& se : p.series)
      for (const PlotPoint& q : se.points) xr.add(q.x);
    for (const XBands& b : p.x_bands)
      for (const PlotPoint& q : b.spans) {
        xr.add(q.x);
        xr.add(q.y);
      }
    for (const VLines& v : p.vlines)
      for (double x : v.x) xr.add(x);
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

    // Legend, right-aligned on the title line (and the note line when long): series, bands, lines.
    std::vector<LegendEntry> entries;
    for (const Series& se : p.series)
      if (!se.label.empty()) entries.push_back(entry_of(se));
    for (const Band& b : p.bands)
      if (!b.label.empty()) entries.push_back({b.label, b.color, swatch_band});
    for (const HLine& h : p.hlines)
      if (!h.label.empty()) entries.push_back({h.label, h.color, swatch_dashed});
    for (const XBands& b : p.x_bands)
      if (!b.label.empty() && !b.spans.empty()) entries.push_back({b.label, b.color, swatch_band});
    for (const VLines& v : p.vlines)
      if (!v.label.empty() && !v.x.empty()) entries.push_back({v.label, v.color, v.dashed ? swatch_dashed : swatch_line});
    render_legend(s, entries, right, top + 15, left + text_width(p.title, 13) + 16,
                  left + text_width(p.note, 11) + 16);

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
    for (const XBands& b : p.x_bands) {
      if (b.spans.empty()) continue;
      s += "<g data-xbands=\"" + svg_escape(b.label) + "\" fill=\"" + svg_escape(b.color) + "\" fill-opacity=\"0.22\">\n";
      for (const PlotPoint& q : b.spans) {
        const double xa = mx(q.x), xb = mx(q.y);
        const double w = std::max(xb - xa, 1.0);  // a single row: one pixel wide
        s += "<rect x=\"" + num(xb - xa < 1.0 ? (xa + xb - 1.0) / 2 : xa) + "\" y=\"" + num(y0) + "\" width=\"" +
             num(w) + "\" height=\"" + num(y1 - y0) + "\"/>\n";
      }
      s += "</g>\n";
    }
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
    for (const VLines& v : p.vlines) {
      if (v.x.empty()) continue;
      s += "<g data-vlines=\"" + svg_escape(v.label) + "\" stroke=\"" + svg_escape(v.color) +
           "\" stroke-width=\"1.4\"" + (v.dashed ? " stroke-dasharray=\"5,3\"" : "") + ">\n";
      for (double x : v.x)
        s += "<line x1=\"" + num(mx(x)) + "\" y1=\"" + num(y0) + "\" x2=\"" + num(mx(x)) + "\" y2=\"" + num(y1) +
             "\"/>\n";
      s += "</g>\n";
    }
    s += "</g>\n";
    if (!any) text(s, (left + right) / 2, (y0 + y1) / 2, "no data", 13, "middle", " fill=\"#888888\"");
    s += "</g>\n";
  }
  if (!f.scatter.empty()) render_scatter_row(s, f, width, figure_header + n_panels * panel_h);
  s += "</svg>\n";
  return s;
}

}  // namespace magcal::cli
