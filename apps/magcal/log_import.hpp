#pragma once
// magcal import: reads a magnetometer stream, an attitude stream and an optional
// position stream (each its own CSV, with its own columns, units and rate),
// merges them on the magnetometer's timestamps (attitude by slerp, position
// linearly, held at the ends) and writes magcal's log format (docs/log-format.md).
// Presets for PX4 ulog2csv exports and the BROAD dataset build an ImportSpec; the
// generic --mag/--attitude/--position mapping builds one from the command line.
// The merge math lives in include/magcal/{stream_merge,frames,axis_map,date}.hpp. See docs/import.md.
#include "log_options.hpp"

#include <magcal/axis_map.hpp>
#include <magcal/date.hpp>
#include <magcal/stream_merge.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace magcal::cli {

/// Unit of the timestamp columns.
enum class TimeUnit { s, ms, us, ns };
/// Seconds per unit: 1, 1e-3, 1e-6, 1e-9.
double seconds_per(TimeUnit u);
/// Parses "s", "ms", "us" (or "µs"), "ns". False if unknown.
bool parse_time_unit(const std::string& text, TimeUnit& out);

/// The world frame an attitude stream refers to.
enum class AttitudeFrame { ned, enu };

/// Magnetometer stream: time and three field columns (header names).
struct MagStreamSpec {
  std::string file;
  std::string t, x, y, z;
  double uT_per_unit{1};   ///< field unit → µT (micro_tesla_per(MagUnit))
  double s_per_unit{1};    ///< time unit → s
  std::string label;       ///< for the summary, e.g. "vehicle_magnetometer_0"
};

/// Attitude stream: a quaternion (qw, qx, qy, qz; Hamilton, scalar first, rotating
/// the attitude's own frame into the world frame) or ZYX Euler angles of that
/// same rotation (heading about the world z axis, then pitch, then roll).
struct AttitudeStreamSpec {
  std::string file;
  std::string t;
  bool quaternion{true};
  std::string qw, qx, qy, qz;          ///< when quaternion
  std::string heading, pitch, roll;    ///< when !quaternion
  double s_per_unit{1};
  double rad_per_angle_unit{deg_to_rad(1.0)};
  AttitudeFrame frame{AttitudeFrame::ned};
  std::string label;
};

/// Position stream. lat/lon/alt are required columns; the date comes from a
/// decimal_year column, from a UTC column (Unix time in utc_s_per_unit units,
/// ≤ 0 = not known on that row), or from a constant.
struct PositionStreamSpec {
  std::string file;
  std::string t, lat, lon, alt;
  std::string decimal_year;    ///< optional column
  std::string utc;             ///< optional column (Unix time)
  std::string fix_type;        ///< optional column: rows with fix_type < min_fix_type are skipped
  int min_fix_type{3};
  double s_per_unit{1};
  double deg_per_unit{1};      ///< lat/lon unit → deg (PX4: 1e-7)
  double m_per_unit{1};        ///< alt unit → m (PX4: 1e-3)
  double utc_s_per_unit{1};    ///< utc unit → s (PX4: 1e-6)
  std::string label;
};

/// Everything `import` needs; filled by a preset or by the generic mapping.
struct ImportSpec {
  MagStreamSpec mag;
  AttitudeStreamSpec attitude;
  std::optional<PositionStreamSpec> position;
  AxisMap axis_map;                   ///< body mag = M · file mag (identity by default)
  bool attitude_of_sensor{false};     ///< true: the attitude is of the file's mag axes, M applies to it too
  std::optional<double> lat_deg, lon_deg, alt_m, decimal_year;  ///< constants (override the stream)
  double max_attitude_gap_s{1.0};     ///< mag samples in a longer attitude interval are dropped
  double gap_factor{5.0};             ///< a gap is an interval > gap_factor × median (reported)
  std::string no_position_note;       ///< why a preset found no position stream (for the error)
};

/// One output row (docs/log-format.md columns).
struct ImportedRow {
  double time_s{0};
  Eigen::Vector3d mag_uT{Eigen::Vector3d::Zero()};                  ///< body frame, µT
  Eigen::Quaterniond q_nb{Eigen::Quaterniond::Identity()};          ///< body → NED, w ≥ 0
  double lat_deg{0}, lon_deg{0}, alt_m{0}, decimal_year{0};
};

/// Per-stream counters for the summary.
struct StreamSummary {
  std::string label;
  long rows{0};               ///< rows read (after skipped ones)
  long out_of_order{0};       ///< rows whose time was smaller than the previous row's (then sorted)
  long skipped{0};            ///< rows skipped (position: fix_type below the minimum)
  IntervalStats intervals;
  double first_s{0}, last_s{0};
};

/// What the merge did.
struct ImportSummary {
  StreamSummary mag, attitude, position;
  bool have_position_stream{false};
  long written{0};
  long dropped_before{0};     ///< mag samples before the first attitude sample
  long dropped_after{0};      ///< mag samples after the last attitude sample
  long dropped_in_gap{0};     ///< mag samples inside an attitude interval > max_attitude_gap_s
  std::string position_source;  ///< "stream", "constants", "stream + constants"
  std::string date_source;      ///< "UTC column", "decimal_year column", "--date"
  double first_decimal_year{0};  ///< date of the first written row
  std::string first_utc;          ///< its UTC time "YYYY-MM-DDTHH:MM:SS" when the date came from a UTC column
};

/// Parses a per-stream column mapping "key=Header,key=Header" for option `option`
/// (e.g. "--mag-columns") with the allowed `keys`. Header names are verbatim
/// (trimmed). @return "" on success, else the message, e.g.
///   "unknown key 'w' in --mag-columns (valid keys: t, x, y, z)",
///   "--mag-columns: expected key=COLUMN, got 'x'",
///   "key 'x' given twice in --mag-columns".
std::string parse_stream_columns(const std::string& text, const std::string& option,
                                 const std::vector<std::string>& keys,
                                 std::map<std::string, std::string>& out);

/// Builds the mag stream spec from a parsed --mag-columns map.
/// @throws CliError(exit_usage, "--mag-columns needs t, x, y, z; missing 'z'").
MagStreamSpec mag_spec_from_columns(const std::string& file, const std::map<std::string, std::string>& cols);
/// Builds the attitude spec from --attitude-columns: t plus either qw,qx,qy,qz or
/// heading,pitch,roll. @throws CliError(exit_usage, "--attitude-columns needs t and
///   either qw, qx, qy, qz or heading, pitch, roll; missing ...") or for a mix of both.
AttitudeStreamSpec attitude_spec_from_columns(const std::string& file,
                                              const std::map<std::string, std::string>& cols);
/// Builds the position spec from --position-columns: t, lat, lon, alt and optional
/// decimal_year or utc. @throws CliError(exit_usage, ...) for a missing key.
PositionStreamSpec position_spec_from_columns(const std::string& file,
                                              const std::map<std::string, std::string>& cols);

/// The PX4 ulog2csv preset for files "<prefix>_<topic>_<N>.csv".
/// @param mag_topic "vehicle_magnetometer" (file ..._vehicle_magnetometer_0.csv,
///   columns magnetometer_ga[0..2], FRD body, Gauss), "sensor_mag" (= sensor_mag_0)
///   or "sensor_mag_N" (columns x, y, z, FRD board frame, Gauss, time timestamp_sample).
/// Attitude: <prefix>_vehicle_attitude_0.csv q[0..3] (body FRD → NED). Position:
/// <prefix>_vehicle_gps_position_0.csv, else <prefix>_sensor_gps_0.csv (lat/lon 1e-7 deg
/// or latitude_deg/longitude_deg, alt_ellipsoid mm or altitude_ellipsoid_m,
/// time_utc_usec, fix_type ≥ 3); none found: no position stream. Timestamps µs.
/// @throws CliError(exit_usage, ...) for an unknown topic; InputError(file, 0, 0,
///   "cannot open ...: no such file (PX4 preset: ...)") when a needed file is missing.
ImportSpec px4_preset(const std::string& prefix, const std::string& mag_topic);

/// The BROAD preset: the file is already in magcal's format (docs: BROAD section of
/// docs/import.md): mag_x..z µT body, qw..qz body→NED, lat_deg/lon_deg/alt_m/decimal_year.
ImportSpec broad_preset(const std::string& file);

/// Reads the streams of `spec` and merges them on the magnetometer timestamps.
/// Streams are sorted by time (a stable sort; out-of-order rows are counted).
/// Mag samples outside the attitude time range, or inside an attitude interval
/// longer than max_attitude_gap_s, are dropped and counted.
/// @throws InputError for a missing column (at the header line, with a
///   suggestion), a bad number (line:column), a bad quaternion norm or angle,
///   an empty stream; CliError(exit_usage, ...) when no position or date is
///   available ("no position: ..."), or when nothing is left to write.
std::vector<ImportedRow> merge_streams(const ImportSpec& spec, ImportSummary& summary);

/// The output header line (no newline): time_s,mag_x,...,qz.
std::string imported_header();
/// One output row (no newline): time 6 decimals, mag 4, heading/pitch/roll 4
/// (heading in [0, 360)), lat/lon 8, alt 3, decimal_year 8, quaternion 9.
std::string imported_row_text(const ImportedRow& r);

/// Writes rows to `output` ("-": stdout) atomically (AtomicOutputFile).
void write_imported(const std::string& output, const std::vector<ImportedRow>& rows);

/// The stderr summary (several lines, each ending in '\n').
std::string format_import_summary(const ImportSummary& s, const std::string& output);

}  // namespace magcal::cli
