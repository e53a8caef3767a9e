#pragma once
// magcal import: merge a magnetometer stream with attitude and position streams
// (PX4 ulog2csv exports, BROAD files, or any logger via a column mapping) into
// magcal's log format. The logic is in log_import.hpp; see docs/import.md.
#include "cli_fwd.hpp"
#include "log_import.hpp"

#include <optional>
#include <string>

namespace magcal::cli {

/// Command-line options of `magcal import`, as given (strings are empty when the
/// option was not given, so presets can reject generic-only options).
struct ImportOptions {
  std::string preset;                                ///< "", "px4" or "broad"
  std::string ulog_prefix;                           ///< px4: DIR/<log>
  std::string mag_topic{"vehicle_magnetometer"};     ///< px4
  std::string input;                                 ///< broad: the CSV file
  std::string mag_file, attitude_file, position_file;
  std::string mag_columns, attitude_columns, position_columns;
  std::string mag_unit, time_unit, angle_unit, attitude_frame, attitude_of;
  std::string axis_map;
  std::optional<double> lat_deg, lon_deg, alt_m;
  std::string date;
  double max_attitude_gap_s{1.0};
  std::string output;
  bool quiet{false};
};

/// Turns the options into an ImportSpec (preset or generic mapping).
/// @throws CliError(exit_usage, what) for inconsistent options, e.g.
///   "--preset px4 needs --ulog-prefix DIR/LOG",
///   "--mag-columns cannot be used with --preset px4 (the preset fixes the columns)",
///   "generic import needs --mag FILE, --attitude FILE, --mag-columns and --attitude-columns (missing: ...)",
///   "--axis-map: expected x=[-]AXIS,...", and the parse_stream_columns messages.
ImportSpec build_import_spec(const ImportOptions& o);

/// Registers the import subcommand.
void setup_import(CLI::App& app);
/// Runs it: build_import_spec, merge_streams, write_imported, summary on stderr.
/// @throws CliError, InputError.
void run_import(const ImportOptions& o);

}  // namespace magcal::cli
