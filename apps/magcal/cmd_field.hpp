#pragma once
// magcal field: the model earth field at a point, or at every point of a CSV file,
// like GeographicLib's MagneticField.
#include "model_options.hpp"

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace magcal::cli {

struct FieldOptions {
  ModelOptions model;
  double lat_deg{0}, lon_deg{0}, alt_m{0};  ///< geodetic; alt above the WGS84 ellipsoid
  std::string date;                         ///< YYYY-MM-DD[THH:MM[:SS]] or a decimal year
  std::string input;                        ///< batch CSV: decimal_year,lat_deg,lon_deg,alt_m
  std::string output;                       ///< batch output (default: stdout)
  std::string format{"text"};               ///< single point: text, json or csv
  bool quiet{false};                        ///< batch: no progress bar
  bool have_lat{false}, have_lon{false};
};

/// One point of a batch file.
struct FieldPoint {
  double decimal_year, lat_deg, lon_deg, alt_m;
  long line;  ///< 1-based line in the file
};

/// Parses a date argument: ISO `YYYY-MM-DD[THH:MM[:SS[.f]]][Z]` or a decimal year.
/// @return false if it is neither.
bool parse_date_or_decimal_year(const std::string& text, double& decimal_year);

/// Reads a batch file: lines `decimal_year,lat_deg,lon_deg,alt_m` (the first
/// column may also be an ISO date); an optional header line starting with
/// "decimal_year", blank lines and lines starting with '#' are skipped.
/// @throws InputError(file, line, column, what) for a malformed line or a latitude
///   outside [−90, 90]; CliError(exit_io) if the file cannot be read.
std::vector<FieldPoint> read_field_points(const std::string& path);

/// The batch output header (no newline).
std::string field_csv_header();
/// One batch output row (no newline): the point, then N, E, D, H, F (nT, 4
/// decimals), declination and inclination (deg, 6 decimals).
std::string field_csv_row(const FieldPoint& p, const FieldValue& v);

/// Registers the field subcommand.
void setup_field(CLI::App& app);
/// Runs it. @throws CliError, InputError.
void run_field(const FieldOptions& options);

}  // namespace magcal::cli
