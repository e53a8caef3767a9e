#pragma once
// The log-reading flags shared by calibrate, heading and monitor, declared once:
// --columns, --mag-unit, --lat, --lon, --alt, --date (docs/log-format.md).

#include "cli_fwd.hpp"

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace magcal::cli {

/// Unit of the magnetometer columns in the log.
enum class MagUnit { uT, nT, mG, G };

/// Microtesla per unit: uT 1, nT 1e-3, mG 0.1, G 100.
double micro_tesla_per(MagUnit u);
/// "uT", "nT", "mG", "G".
const char* to_string(MagUnit u);
/// Parses "uT"/"nT"/"mG"/"G" (case-insensitive; "µT" also accepted). False if unknown.
bool parse_mag_unit(const std::string& text, MagUnit& out);

/// The canonical column names a log may use (docs/log-format.md), in order:
/// time_s mag_x mag_y mag_z heading_deg pitch_deg roll_deg qw qx qy qz lat_deg
/// lon_deg alt_m decimal_year date.
const std::vector<std::string>& log_column_keys();

/// Parses a --columns value "key=Name,key=Name,..." into canonical key → file
/// header name. Keys must be log_column_keys(); names are taken verbatim
/// (trimmed), so a header name may contain anything but ',' and '='.
/// @return an empty string on success, else the error message, e.g.
///   "unknown column key 'magx' in --columns (valid keys: time_s, mag_x, ...)".
std::string parse_column_map(const std::string& text, std::map<std::string, std::string>& out);

/// Parses a --date value: ISO 8601 (date.hpp parse_iso_date) or a decimal year
/// in [1900, 2200]. @return false if it is neither.
bool parse_date_option(const std::string& text, double& decimal_year_out);

/// Options for reading a log (filled by add_log_options, or set directly).
struct LogOptions {
  std::map<std::string, std::string> columns;  ///< canonical key → header name (--columns)
  MagUnit mag_unit{MagUnit::uT};               ///< --mag-unit
  bool mag_unit_given{false};                  ///< --mag-unit was on the command line (never overruled)
  std::optional<double> lat_deg;               ///< --lat: constant latitude (deg, WGS84)
  std::optional<double> lon_deg;               ///< --lon: constant longitude (deg)
  std::optional<double> alt_m;                 ///< --alt: constant height above the ellipsoid (m)
  std::optional<double> decimal_year;          ///< --date: constant date (decimal year)
  std::string date_text;                       ///< --date as given (for messages/params)
  /// False: logs without attitude columns are accepted (reference-free fits);
  /// records then have q_nb = identity and has_heading = false. Not a flag.
  bool require_attitude{true};
};

/// Declares --columns, --mag-unit, --lat, --lon, --alt and --date on `app`
/// (with validators: IsMember for the unit, Range for lat/lon, a parser check
/// for --columns and --date), storing into `opts`, which must outlive parsing.
/// Constants given on the command line override the log's columns.
void add_log_options(CLI::App& app, LogOptions& opts);

}  // namespace magcal::cli
