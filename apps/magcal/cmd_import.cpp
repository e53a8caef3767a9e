#include "cmd_import.hpp"

#include "errors.hpp"
#include "log_options.hpp"
#include "progress.hpp"

#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <vector>

namespace magcal::cli {

namespace {

void reject_with_preset(const ImportOptions& o) {
  const std::pair<const char*, const std::string*> generic[] = {
      {"--mag", &o.mag_file},           {"--attitude", &o.attitude_file},
      {"--position", &o.position_file}, {"--mag-columns", &o.mag_columns},
      {"--attitude-columns", &o.attitude_columns}, {"--position-columns", &o.position_columns},
      {"--mag-unit", &o.mag_unit},      {"--time-unit", &o.time_unit},
      {"--angle-unit", &o.angle_unit},  {"--attitude-frame", &o.attitude_frame},
      {"--attitude-of", &o.attitude_of}};
  for (const auto& g : generic)
    if (!g.second->empty())
      throw CliError(exit_usage, std::string(g.first) + " cannot be used with --preset " + o.preset +
                                     " (the preset fixes the files, columns and units)");
}

std::map<std::string, std::string> columns(const std::string& text, const std::string& option,
                                           const std::vector<std::string>& keys) {
  std::map<std::string, std::string> m;
  const std::string err = parse_stream_columns(text, option, keys, m);
  if (!err.empty()) throw CliError(exit_usage, err);
  return m;
}

}  // namespace

ImportSpec build_import_spec(const ImportOptions& o) {
  ImportSpec s;
  if (o.preset != "px4" && !o.ulog_prefix.empty()) throw CliError(exit_usage, "--ulog-prefix needs --preset px4");
  if (o.preset != "px4" && o.mag_topic != "vehicle_magnetometer")
    throw CliError(exit_usage, "--mag-topic needs --preset px4");
  if (o.preset == "px4") {
    reject_with_preset(o);
    if (o.ulog_prefix.empty()) throw CliError(exit_usage, "--preset px4 needs --ulog-prefix DIR/LOG");
    if (!o.input.empty()) throw CliError(exit_usage, "--preset px4 takes no FILE argument (use --ulog-prefix)");
    s = px4_preset(o.ulog_prefix, o.mag_topic);
  } else if (o.preset == "broad") {
    reject_with_preset(o);
    if (o.input.empty()) throw CliError(exit_usage, "--preset broad needs the BROAD CSV file as argument");
    s = broad_preset(o.input);
  } else if (o.preset.empty()) {
    if (!o.input.empty()) throw CliError(exit_usage, "a FILE argument needs --preset broad (generic import uses --mag, --attitude, --position)");
    std::vector<std::string> miss;
    if (o.mag_file.empty()) miss.push_back("--mag");
    if (o.attitude_file.empty()) miss.push_back("--attitude");
    if (o.mag_columns.empty()) miss.push_back("--mag-columns");
    if (o.attitude_columns.empty()) miss.push_back("--attitude-columns");
    if (!miss.empty()) {
      std::string m;
      for (std::size_t i = 0; i < miss.size(); ++i) m += (i ? ", " : "") + miss[i];
      throw CliError(exit_usage, "generic import needs --mag FILE, --attitude FILE, --mag-columns and "
                                 "--attitude-columns, or a --preset (missing: " + m + ")");
    }
    if (o.position_file.empty() != o.position_columns.empty())
      throw CliError(exit_usage, "--position and --position-columns go together");
    s.mag = mag_spec_from_columns(o.mag_file, columns(o.mag_columns, "--mag-columns", {"t", "x", "y", "z"}));
    s.attitude = attitude_spec_from_columns(
        o.attitude_file, columns(o.attitude_columns, "--attitude-columns",
                                 {"t", "qw", "qx", "qy", "qz", "heading", "pitch", "roll"}));
    if (!o.position_file.empty())
      s.position = position_spec_from_columns(
          o.position_file,
          columns(o.position_columns, "--position-columns", {"t", "lat", "lon", "alt", "decimal_year", "utc"}));
    MagUnit mu = MagUnit::uT;
    if (!o.mag_unit.empty() && !parse_mag_unit(o.mag_unit, mu))
      throw CliError(exit_usage, "--mag-unit: expected uT, nT, mG or G, got '" + o.mag_unit + "'");
    TimeUnit tu = TimeUnit::s;
    if (!o.time_unit.empty() && !parse_time_unit(o.time_unit, tu))
      throw CliError(exit_usage, "--time-unit: expected s, ms, us or ns, got '" + o.time_unit + "'");
    if (!o.angle_unit.empty() && o.angle_unit != "deg" && o.angle_unit != "rad")
      throw CliError(exit_usage, "--angle-unit: expected deg or rad, got '" + o.angle_unit + "'");
    if (!o.attitude_frame.empty() && o.attitude_frame != "ned" && o.attitude_frame != "enu")
      throw CliError(exit_usage, "--attitude-frame: expected ned or enu, got '" + o.attitude_frame + "'");
    if (!o.attitude_of.empty() && o.attitude_of != "body" && o.attitude_of != "sensor")
      throw CliError(exit_usage, "--attitude-of: expected body or sensor, got '" + o.attitude_of + "'");
    s.mag.uT_per_unit = micro_tesla_per(mu);
    s.mag.s_per_unit = s.attitude.s_per_unit = seconds_per(tu);
    if (s.position) s.position->s_per_unit = s.position->utc_s_per_unit = seconds_per(tu);
    s.attitude.rad_per_angle_unit = o.angle_unit == "rad" ? 1.0 : deg_to_rad(1.0);
    s.attitude.frame = o.attitude_frame == "enu" ? AttitudeFrame::enu : AttitudeFrame::ned;
    s.attitude_of_sensor = o.attitude_of == "sensor";
  } else {
    throw CliError(exit_usage, "--preset: expected px4 or broad, got '" + o.preset + "'");
  }
  if (!o.axis_map.empty()) {
    std::string reason;
    if (parse_axis_map(o.axis_map, s.axis_map, reason) != Status::ok)
      throw CliError(exit_usage, "--axis-map: " + reason);
    if (s.attitude_of_sensor && s.axis_map.determinant() != 1)
      throw CliError(exit_usage, "--axis-map " + s.axis_map.to_string() +
                                     " is a reflection (det -1): with --attitude-of sensor it must be a rotation");
  }
  s.lat_deg = o.lat_deg;
  s.lon_deg = o.lon_deg;
  s.alt_m = o.alt_m;
  if (!o.date.empty()) {
    double y = 0;
    if (!parse_date_option(o.date, y))
      throw CliError(exit_usage, "--date: expected an ISO date YYYY-MM-DD[THH:MM[:SS]] or a decimal year, got '" +
                                     o.date + "'");
    s.decimal_year = y;
  }
  if (!(o.max_attitude_gap_s > 0)) throw CliError(exit_usage, "--max-attitude-gap must be > 0 s");
  s.max_attitude_gap_s = o.max_attitude_gap_s;
  return s;
}

void run_import(const ImportOptions& o) {
  if (o.output.empty()) throw CliError(exit_usage, "import needs -o/--output FILE (or - for stdout)");
  const ImportSpec spec = build_import_spec(o);
  ImportSummary summary;
  std::vector<ImportedRow> rows;
  {
    ReadProgress progress(o.quiet, "import",
                          file_size_bytes(spec.mag.file) + file_size_bytes(spec.attitude.file) +
                              (spec.position ? file_size_bytes(spec.position->file) : 0));
    rows = merge_streams(spec, summary);
  }
  write_imported(o.output, rows);
  if (!o.quiet) std::cerr << format_import_summary(summary, o.output);
}

void setup_import(CLI::App& app) {
  auto opt = std::make_shared<ImportOptions>();
  CLI::App* sub = app.add_subcommand(
      "import",
      "Merge a magnetometer stream with attitude and position streams (different rates) into\n"
      "magcal's log format: PX4 ulog2csv exports (--preset px4), BROAD files (--preset broad),\n"
      "or any logger (--mag/--attitude/--position with column mappings). See docs/import.md.");
  sub->add_option("--preset", opt->preset, "px4 or broad (default: generic mapping)");
  sub->add_option("file", opt->input, "--preset broad: the BROAD CSV file");
  sub->add_option("--ulog-prefix", opt->ulog_prefix,
                  "--preset px4: DIR/LOG, the ulog2csv files are DIR/LOG_<topic>_<N>.csv");
  sub->add_option("--mag-topic", opt->mag_topic,
                  "--preset px4: vehicle_magnetometer (FRD body), sensor_mag or sensor_mag_N (board frame)")
      ->capture_default_str();
  sub->add_option("--mag", opt->mag_file, "magnetometer CSV");
  sub->add_option("--attitude", opt->attitude_file, "attitude CSV");
  sub->add_option("--position", opt->position_file, "position CSV (optional: else --lat/--lon/--alt/--date)");
  sub->add_option("--mag-columns", opt->mag_columns, "t=COL,x=COL,y=COL,z=COL");
  sub->add_option("--attitude-columns", opt->attitude_columns,
                  "t=COL,qw=COL,qx=COL,qy=COL,qz=COL or t=COL,heading=COL,pitch=COL,roll=COL");
  sub->add_option("--position-columns", opt->position_columns,
                  "t=COL,lat=COL,lon=COL,alt=COL[,decimal_year=COL|utc=COL] (deg, deg, m; utc = Unix time in --time-unit)");
  sub->add_option("--mag-unit", opt->mag_unit, "uT (default), nT, mG or G");
  sub->add_option("--time-unit", opt->time_unit, "unit of every t (and utc) column: s (default), ms, us, ns");
  sub->add_option("--angle-unit", opt->angle_unit, "Euler attitude columns: deg (default) or rad");
  sub->add_option("--attitude-frame", opt->attitude_frame,
                  "world frame of the attitude: ned (default) or enu (converted to NED)");
  sub->add_option("--attitude-of", opt->attitude_of,
                  "body (default): the attitude is of magcal's body frame; sensor: of the mag file's axes "
                  "(then --axis-map is applied to it too)");
  sub->add_option("--axis-map", opt->axis_map,
                  "body axes from file mag axes, e.g. x=-y,y=x,z=-z: body_x = -file_y, ... (default identity)");
  sub->add_option_function<double>("--lat", [opt](const double& v) { opt->lat_deg = v; },
                                   "constant latitude (deg, WGS84); overrides the position stream")
      ->check(CLI::Range(-90.0, 90.0));
  sub->add_option_function<double>("--lon", [opt](const double& v) { opt->lon_deg = v; },
                                   "constant longitude (deg); overrides the position stream")
      ->check(CLI::Range(-360.0, 360.0));
  sub->add_option_function<double>("--alt", [opt](const double& v) { opt->alt_m = v; },
                                   "constant height above the WGS84 ellipsoid (m); overrides the stream")
      ->check(CLI::Range(-20000.0, 1.0e6));
  sub->add_option("--date", opt->date, "constant date (ISO YYYY-MM-DD[THH:MM[:SS]] UTC or decimal year)");
  sub->add_option("--max-attitude-gap", opt->max_attitude_gap_s,
                  "drop mag samples inside an attitude interval longer than this (s)")
      ->capture_default_str();
  sub->add_option("-o,--output", opt->output, "output log CSV (written atomically; - for stdout)");
  sub->add_flag("-q,--quiet", opt->quiet, "no progress bar and no summary on stderr");
  sub->callback([opt]() { run_import(*opt); });
}

}  // namespace magcal::cli
