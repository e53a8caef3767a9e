#pragma once
// Reading a log as calibration samples: each validated LogRecord (log_reader.hpp)
// with the model field at its position and date (CachedReferenceField, nT → µT),
// the model's validity enforced (model_options.hpp check_validity). Shared by
// calibrate and heading; one record in memory at a time.
#include "log_options.hpp"
#include "log_reader.hpp"
#include "model_options.hpp"

#include <magcal/field_cache.hpp>
#include <magcal/reference_field.hpp>
#include <magcal/sample.hpp>
#include <magcal/time_offset.hpp>

#include <cstddef>
#include <memory>
#include <string>

namespace magcal::cli {

/// The location prefix of a model-validity problem of record `r` of `file`:
/// "FILE:LINE:COLUMN: " with the column of the date field when the date is outside
/// `model`'s time range, else of the altitude field; "FILE:LINE: " when that value
/// is a command-line constant (--date, --alt).
std::string validity_location(const std::string& file, const LogRecord& r, const ReferenceField& model);

/// One log row as a sample, with the model field it was paired with.
struct LogSample {
  LogRecord record;          ///< the validated row (line, position, date, raw µT, q_nb)
  Sample<double> sample;     ///< mag_raw_uT µT body, q_nb body→NED, field_ned_uT µT
  double declination_deg{0};  ///< model declination at the row (deg, east positive)
};

/// Streams a log as samples (see file comment).
///
/// With `reader_thread`, a second thread parses and validates the rows
/// (LogReader) ahead of the caller, in batches of reader_batch_records, at most
/// two batches ahead (memory stays constant); the caller pairs them with the model
/// field. The samples, their order, and the first error (the same InputError,
/// thrown by next() at the same row) are exactly those of the single-threaded
/// reader; only the reader's stderr warnings may come earlier relative to the
/// caller's own output.
class LogSampleReader {
 public:
  /// Rows handed over per batch when reading on a second thread.
  static constexpr std::size_t reader_batch_records = 2048;

  /// Opens the log. @throws InputError as LogReader.
  /// @param model the loaded model (copied, cheap)
  /// @param model_opts for --allow-extrapolation (validity violations: CliError(exit_model),
  ///   or one warning per log on stderr when allowed)
  /// @param warnings false: the reader's warnings are not printed (a second pass)
  /// @param reader_thread parse on a second thread (see the class comment)
  LogSampleReader(const std::string& path, const LogOptions& log_opts, const ReferenceField& model,
                  const ModelOptions& model_opts, bool warnings = true, bool reader_thread = false);
  ~LogSampleReader();
  LogSampleReader(const LogSampleReader&) = delete;
  LogSampleReader& operator=(const LogSampleReader&) = delete;
  /// Reads the next row. @return false at the end.
  /// @throws InputError for a bad row, CliError(exit_model) for a date/height outside the model.
  /// With a time offset, a bad row's error may come up to |offset| × rate rows early.
  bool next(LogSample& out);
  /// Pairs each magnetometer row at time_s with the attitude slerped between the
  /// rows that bracket time_s + offset_s (time_offset.hpp, AttitudeShifter: the
  /// reading reflects the attitude at time_s + offset_s). Rows whose shifted time
  /// lies outside the log, or whose bracketing rows are more than
  /// TimeOffsetOptions::max_interval_s apart, are dropped (time_offset_dropped()).
  /// Precondition: before the first next(); 0 leaves the rows as they are.
  void set_time_offset(double offset_s);
  /// Rows dropped by the time offset so far (ends and gaps).
  long time_offset_dropped() const {
    return shift_ ? shift_->dropped_at_ends() + shift_->dropped_in_gaps() : 0;
  }
  /// The reader's counters. `records` counts the rows next() returned; with a
  /// reader thread the other counters may run up to two batches ahead until the end.
  const LogSummary& summary() const;
  /// Model evaluations made so far (cache misses).
  std::size_t evaluations() const { return field_.evaluations(); }

 private:
  struct Prefetch;
  bool next_record(LogRecord& r);
  bool next_unshifted(LogSample& out);

  LogReader reader_;
  std::unique_ptr<Prefetch> prefetch_;
  CachedReferenceField field_;
  ModelOptions model_opts_;
  ReferenceField model_;
  std::unique_ptr<AttitudeShifter<double, LogSample>> shift_;
  bool shift_input_done_{false};
  bool have_last_{false};
  bool warned_{false};
  double last_year_{0}, last_alt_{0};
};

}  // namespace magcal::cli
