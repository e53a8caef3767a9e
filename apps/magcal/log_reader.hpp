#pragma once
// The sensor-log contract of the magcal CLI (docs/log-format.md): which columns,
// units, frames and ranges a log has, and the exact errors for bad ones. Reads
// one record at a time on top of CsvReader, so memory does not grow with the log.
#include "csv_reader.hpp"
#include "log_options.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace magcal {
template <class Scalar> class UnitCheck;         // magcal/unit_check.hpp
template <class Scalar> struct UnitCheckResult;  // magcal/unit_check.hpp
template <class Scalar> struct MountingResult;   // magcal/mounting.hpp
}  // namespace magcal

namespace magcal::cli {

/// One validated row of a log.
struct LogRecord {
  long line{0};                                ///< 1-based line in the file
  double time_s{0};                            ///< sample time (s), non-decreasing
  Eigen::Vector3d mag_uT{Eigen::Vector3d::Zero()};  ///< raw reading, body frame (µT)
  /// Reference attitude, body → NED, Hamilton, scalar first, unit norm (frames.hpp).
  Eigen::Quaterniond q_nb{Eigen::Quaterniond::Identity()};
  bool has_heading{true};  ///< false: only the tilt of q_nb is a reference
  double lat_deg{0};       ///< WGS84 latitude (deg), [−90, 90]
  double lon_deg{0};       ///< longitude (deg), [−360, 360]
  double alt_m{0};         ///< height above the WGS84 ellipsoid (m)
  double decimal_year{0};  ///< date (decimal year, date.hpp)
  /// 1-based character column of the date field (the decimal_year or date column)
  /// in the last row where the date changed: this row's whenever its date differs
  /// from the previous row's, which is when the model validity is (re)checked.
  /// 0 when the date is the command-line constant --date.
  long date_column{0};
  /// The same for the altitude field (alt_m); 0 when the height is --alt or the
  /// default 0 m.
  long alt_column{0};
};

/// Where the attitude of the records comes from.
enum class AttitudeSource { quaternion, euler, tilt_only, none };

/// Counters over the records read so far.
struct LogSummary {
  long records{0};                  ///< records returned by next()
  long duplicate_times{0};          ///< rows whose time_s equals the previous row's
  long normalised_quaternions{0};   ///< rows whose |q| was off 1 by more than 1e-6 (≤ 0.01)
  long rows_without_heading{0};     ///< rows with an empty heading_deg field
  AttitudeSource attitude{AttitudeSource::none};
  double first_time_s{0}, last_time_s{0};
};

/// Receives a warning about `file` at `line` (0: the whole file). The CLI prints
/// "magcal: warning: FILE:LINE: what".
using LogWarningHandler =
    std::function<void(const std::string& file, long line, const std::string& what)>;

/// A handler printing "magcal: warning: FILE:LINE: what" to stderr (the CLI's form).
LogWarningHandler stderr_warnings();

/// Reads a log (docs/log-format.md) one validated record at a time.
class LogReader {
 public:
  /// Opens a log and checks its header against the contract.
  /// @throws InputError "file is empty..." / "no header row..." (CsvReader),
  ///   "missing column 'mag_x' (did you mean 'magX'?)" (all missing columns,
  ///   "; "-separated, at the header line), "incomplete quaternion: ...",
  ///   "column 'x' appears twice in the header ...", "column 'M' would be read as
///   both 'mag_x' and 'mag_y': check --columns", and
  ///   "no data rows: the file has only a header" (checked here, at open).
  LogReader(const std::string& path, const LogOptions& opts,
            LogWarningHandler on_warning = LogWarningHandler(),
            std::size_t chunk_bytes = csv_default_chunk_bytes);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// Reads and validates the next record.
  /// @return false at the end of the log.
  /// @throws InputError at line:column for a bad field (see docs/log-format.md):
  ///   non-numeric, NaN/Inf, empty, out-of-range angle or position, a bad date,
  ///   time going backwards, a quaternion with |q| off 1 by more than 0.01.
  bool next(LogRecord& out);

  /// Counters so far.
  const LogSummary& summary() const { return summary_; }
  /// The file name used in messages.
  const std::string& file() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  LogSummary summary_;
};

/// The unit check of calibrate, heading and monitor (magcal/unit_check.hpp):
/// judges `check` for a log read with unit `opts.mag_unit`. When the readings'
/// field changes match another unit (mG, nT, G), throws InputError(file, 0, 0,
/// "... the log looks like mG; use --mag-unit mG"), unless the unit was given
/// explicitly (opts.mag_unit_given): then, and when no unit explains the ratio,
/// it prints a warning instead. Says nothing when the check is consistent or
/// undetermined (too little rotation).
void apply_unit_check(const std::string& file, const UnitCheck<double>& check, const LogOptions& opts);

/// The unit-check sentence for `r` (read with unit `used`), "" when there is
/// nothing to say; `suggested` is set to the unit that explains the data, if any.
std::string unit_check_message(const UnitCheckResult<double>& r, MagUnit used, std::optional<MagUnit>& suggested);

/// The mounting diagnosis (magcal/mounting.hpp) as a sentence, "" when no
/// rotation fits clearly better than the identity, e.g. "the readings fit the
/// model if the sensor is mounted ROLL_180 (...); check its orientation ...".
std::string mounting_message(const MountingResult<double>& r);

/// Levenshtein distance between a and b, ignoring ASCII case (for suggestions).
std::size_t edit_distance(const std::string& a, const std::string& b);

}  // namespace magcal::cli
