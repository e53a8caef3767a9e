#pragma once
// `magcal calibrate --time-offset auto|SECONDS`: the magnetometer-to-reference
// time offset (include/magcal/time_offset.hpp for the model and sign). Default:
// estimate it on the fitted samples and report it, nothing applied; `auto`:
// estimate it first (a pre-pass over the log), apply it when determined, re-fit;
// a number: apply that offset (s). Applying = LogSampleReader::set_time_offset.
#include "cli_fwd.hpp"
#include "log_options.hpp"
#include "model_options.hpp"
#include "params_json.hpp"
#include "sample_spool.hpp"

#include <magcal/reference_field.hpp>
#include <magcal/time_offset.hpp>

#include <optional>
#include <string>

namespace magcal::cli {

/// Largest |--time-offset| (s): the re-pairing holds |offset| × rate rows, and
/// stream offsets of real logs are tens of milliseconds.
constexpr double max_time_offset_s = 1.0;

/// The offset (s) `heading` and `monitor` pair readings with: `given` (their
/// --time-offset SECONDS) when set, else the one the params file's calibration was
/// fitted with (time_offset.applied_s: a calibration of re-paired readings holds for
/// readings paired that way), else 0.
/// @throws CliError(exit_input) for a recorded offset outside ±max_time_offset_s
double resolve_time_offset(const std::optional<double>& given, const ParamsDoc& doc, const std::string& params_path);

/// Parses a --time-offset value: "auto" (nullopt) or a number of seconds.
/// @throws CliError(exit_usage) for anything else, or seconds outside ±max_time_offset_s
std::optional<double> parse_time_offset(const std::string& option);

/// Registers --time-offset on a subcommand (value: "", "auto" or seconds).
void add_time_offset_option(CLI::App& sub, std::string& value);

/// The time offset of one calibrate run.
struct TimeOffsetRun {
  std::string mode{"estimate"};  ///< estimate (report only), auto, or given
  double applied_s{0};           ///< offset applied when reading the log (s)
  long rows_dropped{0};          ///< rows the re-pairing dropped (ends, gaps)
  std::optional<TimeOffsetEstimate<double>> before;  ///< auto: the estimate of the pre-pass
  TimeOffsetEstimate<double> after;                  ///< the estimate on the fitted samples
};

/// Parses the option and, for auto, estimates the offset with a pre-pass over
/// `input` (one CSV read into a temporary spool). applied_s is then the offset to
/// give LogSampleReader::set_time_offset (0 when auto finds it not determined).
/// @throws CliError(exit_usage) for a value that is neither auto nor a finite
///   number of seconds within ±max_time_offset_s; as LogSampleReader.
TimeOffsetRun plan_time_offset(const std::string& option, const std::string& input, const LogOptions& log,
                               const ReferenceField& model, const ModelOptions& model_opts);

/// Estimates the remaining offset on the fitted samples (`spool`, after pass 1).
void finish_time_offset(TimeOffsetRun& run, SampleSpool& spool);

/// The params document's section (estimated_s = applied_s + the remaining offset).
TimeOffsetDoc time_offset_doc(const TimeOffsetRun& run);

/// The report line, e.g. "time offset: the magnetometer lags the reference by
/// 27 ms ± 3 ms (estimated; not applied; use --time-offset auto to correct)".
std::string time_offset_line(const TimeOffsetDoc& doc);

}  // namespace magcal::cli
