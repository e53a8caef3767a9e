#pragma once
// magcal heading: apply a calibration (params JSON) to a log and compare the
// magnetometer heading with the log's reference heading, row by row (a trace CSV)
// and as statistics (mean |error|, RMS, p95, max), calibrated and raw.
//
// Per row: heading_ref_deg is the heading of the log's attitude q_nb (ZYX,
// frames.hpp); heading_mag_deg / heading_raw_deg are the tilt-compensated
// magnetometer headings of the calibrated / uncalibrated reading, using the same
// attitude's tilt and the model declination at the row's position and date
// (heading.hpp heading_from_field(field_body, q_nb, D)); error_deg / raw_error_deg
// = magnetometer − reference wrapped to (−180, 180], computed by heading_error(),
// which rotates the whole field into NED with q_nb and so stays well defined near
// pitch ±90° (where the Euler heading and roll are not separable).
#include "cli_fwd.hpp"
#include "log_options.hpp"
#include "model_options.hpp"

#include <magcal/quality.hpp>

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace magcal::cli {

struct HeadingOptions {
  std::string input;    ///< log CSV (the one run_heading() works on)
  /// The command line's logs (files or directories). More than one, or a
  /// directory: a batch (batch.hpp), -o and --summary are output directories.
  std::vector<std::string> inputs;
  int jobs{1};          ///< batch: logs processed in parallel
  /// Parse the log on a second thread while this one fits (LogSampleReader); same results.
  bool reader_thread{true};
  std::string params;   ///< params JSON (magcal calibrate)
  std::string output;   ///< trace CSV
  std::string summary;  ///< optional summary JSON
  std::optional<double> max_abs_pitch_deg;  ///< rows with |pitch| above are left out of the statistics
  /// --time-offset SECONDS: each reading at t is paired with the attitude at t + SECONDS
  /// (negative: the magnetometer lags); not given: the offset the calibration was
  /// fitted with (the params file's time_offset.applied_s), else 0.
  std::optional<double> time_offset_s;
  std::string plot;     ///< optional SVG figure (plot_reports.hpp HeadingPlot, fed in the same pass)
  bool force{false};    ///< --force: apply a calibration whose checks failed ("passed": false)
  bool quiet{false};    ///< no progress bar, no statistics table
  bool progress{true};  ///< progress bar on a terminal (off for the logs of a batch)
  /// --model; by default the model recorded in the params file (reference_field.model),
  /// else "auto" (model_options.hpp)
  ModelOptions model;
  LogOptions log;
};

/// Streaming statistics of heading errors (degrees): mean |e|, RMS, max |e| exact;
/// p95 |e| from HeadingErrorHistogram (quality.hpp: 0.02° bins below 20°, 1° bins
/// up to 180°; reported as the upper bin edge, at most one bin high).
class HeadingErrorStats {
 public:
  /// Adds one error (deg); non-finite values are ignored.
  void add(double error_deg);
  std::uint64_t count() const { return hist_.count(); }
  double mean_abs_deg() const;  ///< 0 when empty
  double rms_deg() const;       ///< 0 when empty
  double p95_deg() const { return hist_.percentile(0.95); }
  double max_abs_deg() const { return hist_.max(); }

 private:
  HeadingErrorHistogram hist_;
  double sum_abs_{0}, sum_sq_{0};
};

/// The trace CSV header (no newline).
std::string heading_trace_header();

/// Registers the heading subcommand.
void setup_heading(CLI::App& app);
/// Runs it. @throws InputError (bad log or params, or a params file with "passed": false
///   without --force), CliError(exit_model), CliError(exit_io).
void run_heading(const HeadingOptions& options);
/// Runs it on options.input, printing the statistics to `report` (run_heading:
/// std::cout, or std::cerr when the trace goes to stdout).
void run_heading(const HeadingOptions& options, std::ostream& report);

/// Runs heading on every log of options.inputs with the one --params file
/// (batch.hpp naming rule: with a batch, input DIR/NAME.csv writes
/// OUTPUT/NAME.heading.csv and, with --summary, SUMMARY/NAME.summary.json) on
/// options.jobs threads; one input: run_heading().
/// @throws CliError(exit_usage) for an ambiguous batch or "-o -" with a batch,
///   CliError(worst exit code) naming the failed inputs, after every input ran.
void run_heading_inputs(const HeadingOptions& options);

}  // namespace magcal::cli
