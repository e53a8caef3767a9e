#pragma once
// The --plot figures of `magcal heading`, `magcal monitor` and `magcal calibrate`
// (SVG, svg_plot.hpp). heading and monitor feed theirs row by row in their own
// pass (HeadingPlot, MonitorPlot); calibrate's makes a pass over samples the
// caller already has (its SampleSpool) or over the log. Every series is
// decimated per pixel column (time) or thinned to a fixed count (field view),
// so memory does not grow with the log. Nothing here writes a file: the caller
// writes the returned text atomically together with its other outputs.
#include "log_options.hpp"
#include "model_options.hpp"

#include <magcal/calibration.hpp>
#include <magcal/coverage.hpp>
#include <magcal/heading.hpp>
#include <magcal/reference_field.hpp>
#include <magcal/sample.hpp>

#include "svg_plot.hpp"

#include <functional>
#include <string>
#include <vector>

namespace magcal::cli {

/// Figure for `magcal heading --plot`, fed with the rows of the trace in the
/// command's own pass: panel 1 the reference, raw and calibrated headings (deg,
/// [0, 360), dots: they wrap; the reference as a large pale under-layer, raw
/// medium, calibrated small on top, so none hides another) over time (s);
/// panel 2 the errors calibrated − reference and raw − reference (deg, wrapped
/// to (−180, 180], lines that run out of the panel at a wrap). Rows left out of
/// the statistics (--max-abs-pitch) and rows without a reference heading are
/// shaded time spans with a legend entry in both panels.
class HeadingPlot {
 public:
  HeadingPlot();
  /// A row with a reference heading (the numbers of the trace); `excluded`: left
  /// out of the statistics.
  void add(double time_s, const HeadingComparison<double>& c, bool excluded);
  /// A row without a reference heading: only c.raw_rad and c.calibrated_rad
  /// (headings from the tilt) are drawn.
  void add_tilt_only(double time_s, const HeadingComparison<double>& c);
  /// @param excluded_label legend text of the excluded rows, e.g. "|pitch| > 60° (not in the statistics)"
  std::string render(const std::string& title, const std::string& subtitle, const std::string& excluded_label) const;

 private:
  MinMaxDecimator ref_, raw_, cal_, err_, raw_err_;
  SpanCollector excluded_, no_ref_;
};

/// Figure for `magcal monitor --plot`, fed sample by sample in the replay: the
/// heading deviation calibrated − reference (with the calibration the online
/// calibrator holds at that sample; none before the first one) and raw −
/// reference (deg, wrapped to (−180, 180]) over time (s), the events as vertical
/// markers (one colour and legend entry per kind), the spans without a
/// calibration and those where the heading is not trusted (disturbed,
/// recalibrating) shaded; panel 2 the reference and calibrated headings.
class MonitorPlot {
 public:
  MonitorPlot();
  /// One sample. @param c compare_heading() of the calibrated and raw field;
  /// @param has_reference the row has a reference heading (else only the
  /// calibrated heading is drawn); @param calibrated the calibrator has a
  /// calibration; @param trusted its heading is trusted (heading_trusted()).
  void add(double time_s, const HeadingComparison<double>& c, bool has_reference, bool calibrated, bool trusted);
  /// One event, by its name (to_string(OnlineEventKind): "calibrated", "rejected", ...).
  void add_event(double time_s, const std::string& kind);
  std::string render(const std::string& title, const std::string& subtitle) const;

 private:
  MinMaxDecimator err_, raw_err_, ref_, cal_;
  SpanCollector uncalibrated_, untrusted_;
  std::vector<std::string> kinds_;
  std::vector<StrideDecimator> events_;  // x = time, per kind (bounded)
};

/// Figure for `magcal calibrate --plot`: attitude coverage (reference heading,
/// pitch and roll over time, deg, with the spans found and required written in
/// the panel notes and the pitch/roll ranges shaded), residuals per body axis
/// (calibrated − model field in the body frame, µT), total intensity |h_cal| vs
/// the model |h| (µT) and inclination of the calibrated field (rotated into NED
/// with q_nb) vs the model inclination (deg), all over time (s).
/// @param coverage the coverage the fit found (spans); @param required the thresholds.
/// @param subtitle e.g. "fit diagonal: passed" (the log path is added).
/// @throws InputError / CliError(exit_model) exactly as LogSampleReader.
std::string render_calibration_plot(const std::string& log_path, const LogOptions& log, const ReferenceField& model,
                                    const ModelOptions& model_opts, const Calibration<double>& cal,
                                    const CoverageReport<double>& coverage,
                                    const CoverageThresholds<double>& required, const std::string& subtitle);

/// The same figure from samples already paired with the model field (e.g. the
/// SampleSpool of calibrate's first pass): `next` fills the next sample of the log
/// in order and returns false at the end; the figure is identical to the one of
/// the overload above for the same samples.
/// @throws whatever `next` throws.
std::string render_calibration_plot(const std::string& log_path, const std::function<bool(Sample<double>&)>& next,
                                    const Calibration<double>& cal, const CoverageReport<double>& coverage,
                                    const CoverageThresholds<double>& required, const std::string& subtitle);

}  // namespace magcal::cli
