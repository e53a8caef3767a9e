#pragma once
// A small, self-contained SVG line-plot writer for the CLI's --plot outputs:
// vertically stacked panels sharing one x axis, each with "nice" ticks, tick
// labels, axis labels (with units), a legend and a title; line or dot series;
// shaded horizontal bands and dashed reference lines, shaded time spans and
// vertical event markers; and a row of square scatter panels with equal axis
// scales (e.g. the field readings against a circle). The SVG uses only the
// generic font family "sans-serif", no scripts, no external references, so it
// renders the same anywhere (browsers, rsvg-convert, Inkscape).
//
// Long series are decimated while they stream in (MinMaxDecimator): per x
// bucket the first, last, minimum and maximum points are kept, so spikes and
// the envelope survive and a 1M-sample log gives a file of a few hundred kB.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace magcal::cli {

/// One plotted point (data units).
struct PlotPoint {
  double x{0}, y{0};
};

/// Tick positions for an axis: multiples of a 1-2-5 step (1, 2, 2.5 or 5 × 10^k).
struct Ticks {
  std::vector<double> values;  ///< ascending, inside [lo, hi] (with 1e-9 relative slack)
  double step{0};              ///< distance between ticks
  int decimals{0};             ///< digits after the point needed to print the labels
};

/// "Nice" ticks covering [lo, hi] with at most `max_ticks` ticks (≥ 2) and at
/// least 2 when lo < hi. lo > hi is swapped; lo == hi (or non-finite input) gives
/// the single tick lo (0 if non-finite) and step 0.
Ticks nice_ticks(double lo, double hi, int max_ticks = 6);

/// A tick label: the value with `decimals` digits after the point; "-0" is
/// printed as "0".
std::string tick_label(double value, int decimals);

/// Escapes text for SVG/XML character data and attribute values (& < > " ').
/// Control characters other than tab/newline (not allowed in XML 1.0) are
/// replaced by U+FFFD; tab and newline become spaces.
std::string svg_escape(std::string_view text);

/// Streaming min/max decimation of a series with non-decreasing x (a sample
/// time). Memory stays below 4 × max_buckets points whatever the series length.
///
/// The first 2 × max_buckets points are kept exactly. After that, x is cut into
/// equal buckets (width doubling whenever more than max_buckets would be
/// needed) and each bucket keeps its first, minimum, maximum and last point, in
/// x order. So the global extremes and every spike stay in the output, at their
/// own x. A point with x smaller than the bucket start of the previous one goes
/// into the current bucket (the order is only a precondition for resolution).
/// Non-finite x or y are ignored.
class MinMaxDecimator {
 public:
  /// @param max_buckets buckets at most (use the plot width in pixels); ≥ 1.
  explicit MinMaxDecimator(std::size_t max_buckets = 800);
  /// Adds one point.
  void add(double x, double y);
  /// The kept points, in x order (at most 4 × max_buckets).
  std::vector<PlotPoint> points() const;
  /// Points added (finite ones).
  std::size_t count() const { return count_; }

 private:
  struct Bucket {
    PlotPoint first, min, max, last;
  };
  void start_buckets();
  void coarsen();
  void add_to_buckets(const PlotPoint& p);
  std::size_t max_buckets_;
  std::size_t count_{0};
  std::vector<PlotPoint> raw_;  // until bucketing starts
  std::vector<Bucket> buckets_;
  bool bucketed_{false};
  double x0_{0}, width_{0};
};

/// Bounded thinning of a point cloud whose order means nothing to the plot (a
/// scatter of field readings): keeps every stride-th point added, doubling the
/// stride (and dropping every other kept point) whenever more than max_points
/// would be kept. Deterministic; memory stays below max_points + 1 points.
/// Non-finite points are ignored.
class StrideDecimator {
 public:
  /// @param max_points points kept at most; ≥ 2.
  explicit StrideDecimator(std::size_t max_points = 2000);
  void add(double x, double y);
  const std::vector<PlotPoint>& points() const { return kept_; }
  std::size_t count() const { return count_; }  ///< finite points added

 private:
  std::size_t max_points_;
  std::size_t stride_{1};
  std::size_t count_{0};
  std::vector<PlotPoint> kept_;
};

/// The x spans (e.g. time ranges of excluded rows) where a per-row condition
/// holds, from rows with non-decreasing x: consecutive rows with the condition
/// form one span [first x, last x]; a row without it ends the span. At most
/// max_spans are kept: when more would be needed, the spans with the shortest
/// gaps between them are merged (the gap allowed doubles), so a long log with a
/// flickering condition gives a few wide bands, not a growing list.
class SpanCollector {
 public:
  explicit SpanCollector(std::size_t max_spans = 300);
  /// One row at x; `in`: the condition holds for it.
  void add(double x, bool in);
  /// The spans, ascending (lo ≤ hi; a single row gives lo == hi).
  const std::vector<PlotPoint>& spans() const { return spans_; }  ///< x = lo, y = hi
  std::size_t rows_in() const { return rows_in_; }

 private:
  void merge();
  std::size_t max_spans_;
  std::vector<PlotPoint> spans_;
  bool open_{false};
  double gap_{0};
  std::size_t rows_in_{0};
};

/// How a series is drawn.
enum class SeriesStyle {
  line,  ///< polyline; pen lifted where |Δy| > Series::break_jump
  dots,  ///< squares of Series::dot_px (e.g. a heading that wraps 360 → 0)
};

/// One series of a panel.
struct Series {
  std::string label;         ///< legend text (also the SVG id-free `data-label` attribute)
  std::string color{"#1f77b4"};  ///< any SVG colour
  SeriesStyle style{SeriesStyle::line};
  double break_jump{0};      ///< line: lift the pen where |Δy| exceeds this (0: never)
  bool dashed{false};        ///< line: dashed stroke
  /// line: the quantity wraps with this period (360 for roll at ±180°, a heading
  /// error): where consecutive points differ by more than half of it, the line
  /// runs out of the panel across the wrap and comes back on the other side
  /// (no vertical line through the panel). 0: does not wrap.
  double wrap_period{0};
  double dot_px{2};          ///< dots: side of each square (pixels)
  double opacity{1};         ///< fill/stroke opacity in (0, 1]
  std::vector<PlotPoint> points;  ///< data units, x ascending (scatter: any order)
};

/// A shaded horizontal band [y_lo, y_hi] (e.g. the attitude range covered).
struct Band {
  double y_lo{0}, y_hi{0};
  std::string color{"#2ca02c"};
  std::string label;  ///< legend text ("" = no legend entry)
};

/// A dashed horizontal reference line at y (e.g. a required limit, the model value).
struct HLine {
  double y{0};
  std::string color{"#d62728"};
  std::string label;  ///< legend text ("" = none)
};

/// Shaded x spans [x_lo, x_hi] over the whole panel height (e.g. rows left out);
/// all spans of one XBands share one legend entry.
struct XBands {
  std::vector<PlotPoint> spans;  ///< x = lo, y = hi (SpanCollector::spans)
  std::string color{"#999999"};
  std::string label;  ///< legend text ("" = none)
};

/// Vertical markers at the given x (e.g. the times of one kind of event); all
/// markers of one VLines share one legend entry.
struct VLines {
  std::vector<double> x;
  std::string color{"#d62728"};
  std::string label;  ///< legend text ("" = none)
  bool dashed{false};
};

/// One panel: its own y axis; the x axis is shared by the figure.
struct Panel {
  std::string title;
  std::string y_label;  ///< with unit, e.g. "heading (deg)"
  std::vector<Series> series;
  std::vector<Band> bands;
  std::vector<HLine> hlines;
  std::vector<XBands> x_bands;  ///< drawn under everything else
  std::vector<VLines> vlines;   ///< drawn over the series
  bool fixed_y{false};  ///< use [y_min, y_max] instead of the data range
  double y_min{0}, y_max{1};
  double y_tick_step{0};  ///< > 0: y ticks at multiples of this (e.g. 90 for a heading), else nice_ticks
  std::string note;  ///< one line of text under the title (e.g. the spans found)
};

/// A circle in a scatter panel (data units), e.g. the model field magnitude.
struct Circle {
  double cx{0}, cy{0}, r{1};
  std::string color{"#d62728"};
  std::string label;  ///< legend text ("" = none)
  bool dashed{true};
};

/// A square panel with equal x and y scales: dot series (Series::style is
/// ignored) and circles. The panels of a figure's scatter row share one range.
struct ScatterPanel {
  std::string title;
  std::string x_label, y_label;  ///< with unit
  std::vector<Series> series;
  std::vector<Circle> circles;
};

/// A figure of stacked panels sharing the x axis, and optionally a row of
/// scatter panels under them.
struct Figure {
  std::string title;
  std::string subtitle;  ///< e.g. the input file
  std::string x_label{"time (s)"};
  int width_px{1000};
  int panel_height_px{220};
  std::vector<Panel> panels;
  std::string scatter_title;  ///< title of the scatter row (its legend: the first panel's series and circles)
  std::string scatter_note;   ///< one line under it
  std::vector<ScatterPanel> scatter;
};

/// Plot-area width (pixels) of a figure of width `width_px`: the number of
/// pixel columns a series needs at most (use it as MinMaxDecimator's max_buckets).
int plot_area_width(int width_px);

/// Renders a figure as a complete SVG document (UTF-8, with XML declaration).
/// Empty panels (no points) get the text "no data". The y range of a panel
/// without fixed_y is the range of its points, bands and lines, padded 5 %.
std::string render_svg(const Figure& figure);

}  // namespace magcal::cli
