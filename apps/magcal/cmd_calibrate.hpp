#pragma once
// magcal calibrate: fit a magnetometer calibration from a log (docs/log-format.md)
// against the model earth field rotated into the body frame with the log's
// reference attitude; check coverage and quality; write the params JSON
// (docs/params.schema.json).
//
// The CSV is parsed once; memory does not grow with the log:
//  1. stream every record into a CalibrationAccumulator (calibration_accumulator.hpp) and a
//     log-scale histogram of |mag| (the unit check), and copy each sample (full
//     double precision) to a SampleSpool (sample_spool.hpp: an unlinked temporary
//     file in $TMPDIR) that the later passes read instead of the CSV;
//  2. --robust only: from the spool keep at most robust_max_samples samples
//     (every k-th record, k = ceil(records / robust_max_samples)) for the Huber
//     re-weighting of fit_calibration();
//  3. the spool into a QualityAccumulator (quality.hpp) with the fitted
//     calibration: the post-calibration checks are computed on every record;
//     --plot reads the spool once more.
// The verdict (coverage, the fit's cause, quality) is calibrate() / judge_fit() of
// <magcal/calibrate.hpp>, with pass 3 as its quality pass; this command reads the
// log, calls it, and writes the params file and the report.
// The results are those of re-reading the CSV (the same samples, bit for bit).
#include "cli_fwd.hpp"
#include "log_options.hpp"
#include "model_options.hpp"

#include <magcal/calibration_prior.hpp>
#include <magcal/coverage.hpp>
#include <magcal/quality.hpp>

#include <array>
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

namespace magcal::cli {

/// Largest number of samples --robust keeps in memory (≈ 100 bytes each).
constexpr long robust_max_samples = 200000;

struct CalibrateOptions {
  std::string input;                  ///< log CSV (the one run_calibrate() works on)
  std::string output;                 ///< params JSON to write
  /// The command line's logs (files or directories). More than one, or a
  /// directory: a batch (batch.hpp), -o and --report are output directories.
  std::vector<std::string> inputs;
  int jobs{1};                        ///< batch: logs calibrated in parallel
  /// Use a second thread: it parses the log while this one fits (LogSampleReader),
  /// then checks half of the samples in the quality pass; same results either way.
  bool reader_thread{true};
  std::string fit{"auto"};            ///< auto or a FitKind name
  ModelOptions model;
  LogOptions log;
  CoverageThresholds<double> coverage{};
  bool coverage_by_uncertainty{false};
  bool robust{false};
  CalibrationPrior<double> prior{};   ///< MAP priors and the local field (--no-prior, --local-field-sigma, ...)
  std::vector<double> local_field_sigma_uT;  ///< --local-field-sigma H,V as given (empty: the prior's)
  std::string reference_tilt_sigma{"auto"};  ///< --reference-tilt-sigma: "auto" or degrees (0: no correction)
  QualityLimits<double> limits{};
  bool force{false};                  ///< write params even when rejected (passed: false)
  std::string report;                 ///< optional JSON report (written even when rejected)
  std::string plot;                   ///< optional SVG figure (written even when rejected)
  bool quiet{false};                  ///< no progress bar, no report on stdout
  bool progress{true};                ///< progress bar on a terminal (off for the logs of a batch)
  std::string time_offset;            ///< --time-offset: "" (estimate, report), "auto", or seconds
};

/// Median of positive values in O(1) memory: log-spaced bins of 0.25 % relative
/// width from 1e-3 to 1e9 (values outside are clamped into the end bins). The
/// median is reported as the geometric centre of its bin, so its relative error
/// is at most 0.125 % inside the range.
class LogMedian {
 public:
  /// Adds a value; non-finite or non-positive values are ignored.
  void add(double v);
  /// The median (0 when empty).
  double median() const;
  /// Values added.
  std::uint64_t count() const { return n_; }

 private:
  static constexpr int bins = 11070;  // ln(1e12) / ln(1.0025) ≈ 11066
  std::array<std::uint32_t, bins> counts_{};
  std::uint64_t n_{0};
};

/// Registers the calibrate subcommand.
void setup_calibrate(CLI::App& app);
/// Runs it.
/// @throws InputError (bad log, unit mistake), CliError(exit_model) (model
///   missing or outside its validity), CliError(exit_rejected) (coverage or
///   quality failed; the params file is written only with --force),
///   CliError(exit_io) (output not writable).
void run_calibrate(const CalibrateOptions& options);
/// Runs it on options.input, printing the report to `report` (run_calibrate: std::cout).
void run_calibrate(const CalibrateOptions& options, std::ostream& report);

/// Runs calibrate on every log of options.inputs (batch.hpp naming rule: with a
/// batch, input DIR/NAME.csv writes OUTPUT/NAME.params.json and, with --report,
/// REPORT/NAME.report.json) on options.jobs threads; one input: run_calibrate().
/// @throws CliError(exit_usage) for an ambiguous batch (see expand_batch_inputs),
///   CliError(worst exit code) naming the failed inputs, after every input ran.
void run_calibrate_inputs(const CalibrateOptions& options);

}  // namespace magcal::cli
