#pragma once
// magcal field: the model earth field at a point, or at every point of a CSV file,
// like GeographicLib's MagneticField.
#include "cli_fwd.hpp"
#include "model_options.hpp"

#include <cstdint>
#include <fstream>
#include <string>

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
  long date_column{0};  ///< 1-based character column of the date field
  long alt_column{0};   ///< 1-based character column of the alt_m field
};

/// Parses a date argument: ISO `YYYY-MM-DD[THH:MM[:SS[.f]]][Z]` or a decimal year.
/// @return false if it is neither.
bool parse_date_or_decimal_year(const std::string& text, double& decimal_year);

/// Streams a batch file, one point at a time (memory does not grow with the
/// file): lines `decimal_year,lat_deg,lon_deg,alt_m` (the first column may also be
/// an ISO date); an optional header line starting with "decimal_year", blank
/// lines and lines starting with '#' are skipped.
class FieldPointReader {
 public:
  /// Opens `path`. @throws CliError(exit_io) if it cannot be opened.
  explicit FieldPointReader(const std::string& path);
  /// The next point. @return false at the end of the file.
  /// @throws InputError(file, line, column, what) for a malformed line or a
  ///   latitude outside [−90, 90]; CliError(exit_io) on a read error.
  bool next(FieldPoint& out);
  /// Bytes consumed so far (for a progress bar).
  std::uint64_t bytes_read() const { return bytes_; }

 private:
  std::string path_;
  std::ifstream in_;
  std::string line_;
  long line_no_{0};
  bool first_content_{true};
  std::uint64_t bytes_{0};
};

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
