#pragma once
// `magcal monitor LOG.csv`: replays a log through the online calibrator
// (magcal/online_calibrator.hpp) causally, one sample at a time with no
// look-ahead, and writes one JSON line per event (calibrated, rejected,
// disturbed, environment_changed, recalibrating, recalibrated, ...) as it
// happens (JSON Lines: a live stream, `tail -f live.csv | magcal monitor - -o -`)
// and optionally the real-time heading trace with a per-sample status and an SVG
// figure of the heading deviation with the events (plot_reports.hpp MonitorPlot).
#include "cli_fwd.hpp"
#include "log_options.hpp"
#include "model_options.hpp"

#include <magcal/online_calibrator.hpp>

#include <optional>
#include <string>

namespace magcal::cli {

struct MonitorOptions {
  std::string log;          ///< input log (docs/log-format.md)
  std::string params;       ///< optional initial calibration (params JSON): monitoring from the start
  std::string events;       ///< -o: events, one JSON object per line, each written as it happens
  std::string trace;        ///< --trace: per-sample heading trace CSV (atomic), optional
  std::string plot;         ///< --plot: SVG of the heading deviation and the events (atomic), optional
  LogOptions log_options;   ///< --columns, --mag-unit, --lat, --lon, --alt, --date
  /// --model, --model-dir, --allow-extrapolation; by default the model recorded in
  /// --params (reference_field.model), else "auto" on the first record's date
  ModelOptions model;
  double field_tolerance_nT{10.0};  ///< CachedReferenceField tolerance (nT)
  double reference_heading_sigma_deg{1.0};  ///< stated reference heading accuracy (deg, 1σ): quality + monitor limits
  /// The candidates' coverage thresholds (--min-heading-span, …; quality_options.hpp).
  CoverageThresholds<double> coverage{};
  /// The candidates' quality limits (--max-heading-sigma, --max-bias, …; quality_options.hpp);
  /// its reference_heading_sigma_deg is replaced by the one above.
  QualityLimits<double> limits{};
  /// --time-offset SECONDS: each reading at t is paired with the attitude at
  /// t + SECONDS (time_offset.hpp AttitudeShifter; negative: the magnetometer lags),
  /// e.g. the lag `magcal calibrate` estimated; 0: as logged. `auto`: start as if
  /// not given, and from each time_offset event on pair the rows with the offset
  /// it estimated (at most max_auto_time_offsets times). Not given: the offset the
  /// --params calibration was fitted with (its time_offset.applied_s), else 0.
  std::string time_offset;
  bool no_refine{false};    ///< --no-refine: keep the calibration unless the environment changes
  bool force{false};        ///< --force: start from a --params calibration with "passed": false
  bool quiet{false};        ///< --quiet: no progress bar, no summary line on stderr
};

/// Most re-pairings by `--time-offset auto` in one run: the first applies the
/// first-order estimate, the second its remainder (1–3 ms on fast motions).
constexpr int max_auto_time_offsets = 2;

/// One event as a JSON object (one line, no trailing newline): time_s, event,
/// state, reason, and per kind: `params` (fit, bias_uT, soft_iron,
/// heading_std_deg, residual_rms_uT, samples) for calibrated/refined/recalibrated,
/// `candidate` for rejected (when a fit existed), `deviation` (deviation_uT,
/// intensity_diff_uT, inclination_diff_deg, heading_diff_deg, onset_time_s) for
/// monitor events, `time_offset` (estimated_s = applied_time_offset_s + the
/// library's estimate, stddev_s, applied_s, and `applied_from_now_s` when
/// `--time-offset auto` re-pairs the rows after it) for time_offset events.
/// @param applied_time_offset_s the offset (s) the monitor applied to the pairing it fed
/// @param applied_from_now_s the offset (s) it applies from this event on, if it changes
std::string event_json_line(const OnlineEvent<double>& event, double applied_time_offset_s = 0,
                            std::optional<double> applied_from_now_s = std::nullopt);

/// The heading trace header: time_s,status,heading_ref_deg,heading_mag_deg,error_deg.
std::string trace_header();

/// Per-sample status of the trace: "ok" (monitoring), "disturbed" (calibrated
/// but the environment deviates or a recalibration runs), "uncalibrated".
const char* trace_status(const OnlineCalibrator<double>& calibrator);

/// The events output of monitor, a live stream (not an atomic batch output): each
/// event is one write(2) of one JSON line, so a reader (a pipe, `tail -f`) sees it
/// as it happens. "-" is standard output. A file is created (truncated) at the
/// first event, or at finish() if there was none: a run that fails before its
/// first event leaves no file (an existing one untouched); one that fails later
/// leaves the events that happened before the failure.
class EventStream {
 public:
  /// @throws CliError(exit_io) if the file could never be created (no such
  ///   directory, not writable, a directory): checked before any input is read.
  explicit EventStream(std::string path);
  ~EventStream();
  EventStream(const EventStream&) = delete;
  EventStream& operator=(const EventStream&) = delete;
  /// Writes @p line and a newline at once. @throws CliError(exit_io) on a write error.
  void write_line(std::string line);
  /// The end of a successful run: creates the (empty) file if no event was written.
  void finish();
  /// Lines written so far.
  long lines() const { return lines_; }

 private:
  void open();
  std::string path_;
  int fd_{-1};
  bool owns_fd_{false};
  long lines_{0};
};

/// Registers the `monitor` subcommand.
void setup_monitor(CLI::App& app);

/// Runs it: reads the log record by record, evaluates the model field through
/// CachedReferenceField, feeds the online calibrator, writes each event as it
/// happens (EventStream), the trace and the plot atomically at the end, and prints a summary
/// with the model evaluation count on stderr.
/// @throws InputError for a bad log or params file (also "passed": false without
///   --force), CliError(exit_model) for a missing model or a point outside its
///   validity, CliError(exit_io) for outputs.
void run_monitor(const MonitorOptions& options);

}  // namespace magcal::cli
