#pragma once
// A small, self-contained SVG line-plot writer for the CLI's --plot outputs:
// vertically stacked panels sharing one x axis, each with "nice" ticks, tick
// labels, axis labels (with units), a legend and a title; line or dot series;
// shaded horizontal bands and dashed reference lines. The SVG uses only the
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

/// How a series is drawn.
enum class SeriesStyle {
  line,  ///< polyline; pen lifted where |Δy| > Series::break_jump
  dots,  ///< small squares (e.g. a heading that wraps 360 → 0)
};

/// One series of a panel.
struct Series {
  std::string label;         ///< legend text (also the SVG id-free `data-label` attribute)
  std::string color{"#1f77b4"};  ///< any SVG colour
  SeriesStyle style{SeriesStyle::line};
  double break_jump{0};      ///< line: lift the pen where |Δy| exceeds this (0: never)
  bool dashed{false};        ///< line: dashed stroke
  std::vector<PlotPoint> points;  ///< data units, x ascending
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

/// One panel: its own y axis; the x axis is shared by the figure.
struct Panel {
  std::string title;
  std::string y_label;  ///< with unit, e.g. "heading (deg)"
  std::vector<Series> series;
  std::vector<Band> bands;
  std::vector<HLine> hlines;
  bool fixed_y{false};  ///< use [y_min, y_max] instead of the data range
  double y_min{0}, y_max{1};
  double y_tick_step{0};  ///< > 0: y ticks at multiples of this (e.g. 90 for a heading), else nice_ticks
  std::string note;  ///< one line of text under the title (e.g. the spans found)
};

/// A figure of stacked panels sharing the x axis.
struct Figure {
  std::string title;
  std::string subtitle;  ///< e.g. the input file
  std::string x_label{"time (s)"};
  int width_px{1000};
  int panel_height_px{220};
  std::vector<Panel> panels;
};

/// Plot-area width (pixels) of a figure of width `width_px`: the number of
/// pixel columns a series needs at most (use it as MinMaxDecimator's max_buckets).
int plot_area_width(int width_px);

/// Renders a figure as a complete SVG document (UTF-8, with XML declaration).
/// Empty panels (no points) get the text "no data". The y range of a panel
/// without fixed_y is the range of its points, bands and lines, padded 5 %.
std::string render_svg(const Figure& figure);

}  // namespace magcal::cli
