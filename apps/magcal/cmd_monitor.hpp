#pragma once
// `magcal monitor LOG.csv`: replays a log through the online calibrator
// (magcal/online_calibrator.hpp) causally, one sample at a time with no
// look-ahead, and writes one JSON line per event (calibrated, rejected,
// disturbed, environment_changed, recalibrating, recalibrated, ...) and
// optionally the real-time heading trace with a per-sample status.
#include "log_options.hpp"
#include "model_options.hpp"

#include <magcal/online_calibrator.hpp>

#include <CLI/CLI.hpp>

#include <string>

namespace magcal::cli {

struct MonitorOptions {
  std::string log;          ///< input log (docs/log-format.md)
  std::string params;       ///< optional initial calibration (params JSON): monitoring from the start
  std::string events;       ///< -o: events, one JSON object per line (atomic)
  std::string trace;        ///< --trace: per-sample heading trace CSV (atomic), optional
  LogOptions log_options;   ///< --columns, --mag-unit, --lat, --lon, --alt, --date
  ModelOptions model;       ///< --model, --model-dir, --allow-extrapolation
  double field_tolerance_nT{10.0};  ///< CachedReferenceField tolerance (nT)
  double reference_heading_sigma_deg{1.0};  ///< stated reference heading accuracy (deg, 1σ): quality + monitor limits
  bool no_refine{false};    ///< --no-refine: keep the calibration unless the environment changes
  bool quiet{false};        ///< --quiet: no progress bar, no summary line on stderr
};

/// One event as a JSON object (one line, no trailing newline): time_s, event,
/// state, reason, and per kind: `params` (fit, bias_uT, soft_iron,
/// heading_std_deg, residual_rms_uT, samples) for calibrated/refined/recalibrated,
/// `candidate` for rejected (when a fit existed), `deviation` (deviation_uT,
/// intensity_diff_uT, inclination_diff_deg, heading_diff_deg, onset_time_s) for
/// monitor events.
std::string event_json_line(const OnlineEvent<double>& event);

/// The heading trace header: time_s,status,heading_ref_deg,heading_mag_deg,error_deg.
std::string trace_header();

/// Per-sample status of the trace: "ok" (monitoring), "disturbed" (calibrated
/// but the environment deviates or a recalibration runs), "uncalibrated".
const char* trace_status(const OnlineCalibrator<double>& calibrator);

/// Registers the `monitor` subcommand.
void setup_monitor(CLI::App& app);

/// Runs it: reads the log record by record, evaluates the model field through
/// CachedReferenceField, feeds the online calibrator, writes the events (and the
/// trace) atomically and prints a summary with the model evaluation count on stderr.
/// @throws InputError for a bad log or params file, CliError(exit_model) for a
///   missing model or a point outside its validity, CliError(exit_io) for outputs.
void run_monitor(const MonitorOptions& options);

}  // namespace magcal::cli
