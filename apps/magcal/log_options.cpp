#include "log_options.hpp"
#include "text.hpp"

#include "magcal/date.hpp"

#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>

namespace magcal::cli {

double micro_tesla_per(MagUnit u) {
  switch (u) {
    case MagUnit::uT: return 1.0;
    case MagUnit::nT: return 1e-3;
    case MagUnit::mG: return 0.1;
    case MagUnit::G: return 100.0;
  }
  return 1.0;
}

const char* to_string(MagUnit u) {
  switch (u) {
    case MagUnit::uT: return "uT";
    case MagUnit::nT: return "nT";
    case MagUnit::mG: return "mG";
    case MagUnit::G: return "G";
  }
  return "uT";
}

bool parse_mag_unit(const std::string& text, MagUnit& out) {
  std::string t;
  for (char c : text) t += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  if (t == "ut" || t == "\xC2\xB5t" || t == "\xCE\xBCt") out = MagUnit::uT;
  else if (t == "nt") out = MagUnit::nT;
  else if (t == "mg") out = MagUnit::mG;
  else if (t == "g") out = MagUnit::G;
  else return false;
  return true;
}

const std::vector<std::string>& log_column_keys() {
  static const std::vector<std::string> keys = {
      "time_s", "mag_x", "mag_y", "mag_z", "heading_deg", "pitch_deg", "roll_deg", "qw",
      "qx", "qy", "qz", "lat_deg", "lon_deg", "alt_m", "decimal_year", "date"};
  return keys;
}

namespace {
std::string join_keys() {
  std::string s;
  for (const auto& k : log_column_keys()) s += (s.empty() ? "" : ", ") + k;
  return s;
}
}  // namespace

std::string parse_column_map(const std::string& text, std::map<std::string, std::string>& out) {
  std::map<std::string, std::string> m;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t comma = text.find(',', pos);
    if (comma == std::string::npos) comma = text.size();
    const std::string item = trim(text.substr(pos, comma - pos));
    pos = comma + 1;
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos)
      return "--columns item '" + item + "' is not KEY=NAME (e.g. mag_x=MagX)";
    const std::string key = trim(item.substr(0, eq));
    const std::string name = trim(item.substr(eq + 1));
    bool known = false;
    for (const auto& k : log_column_keys()) known = known || k == key;
    if (!known)
      return "unknown column key '" + key + "' in --columns (valid keys: " + join_keys() + ")";
    if (name.empty()) return "--columns item '" + item + "' has an empty column name";
    if (m.count(key)) return "column key '" + key + "' is mapped twice in --columns";
    m[key] = name;
  }
  out = std::move(m);
  return std::string();
}

bool parse_date_option(const std::string& text, double& decimal_year_out) {
  if (parse_iso_date(text.data(), text.size(), decimal_year_out)) return true;
  double y = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), y);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(y) ||
      y < 1900.0 || y > 2200.0)
    return false;
  decimal_year_out = y;
  return true;
}

void add_log_options(CLI::App& app, LogOptions& opts) {
  app.add_option_function<std::string>(
         "--columns",
         [&opts](const std::string& v) { parse_column_map(v, opts.columns); },
         "Map log columns to other header names: KEY=NAME[,KEY=NAME...], keys: " + join_keys())
      ->check(CLI::Validator(
          [](std::string& v) {
            std::map<std::string, std::string> m;
            return parse_column_map(v, m);
          },
          "KEY=NAME,..."));
  app.add_option_function<std::string>(
         "--mag-unit",
         [&opts](const std::string& v) { opts.mag_unit_given = parse_mag_unit(v, opts.mag_unit); },
         "Unit of the magnetometer columns (default uT; 1 nT = 1e-3 uT, 1 mG = 0.1 uT, 1 G = 100 uT)")
      ->check(CLI::IsMember({"uT", "nT", "mG", "G"}, CLI::ignore_case));
  app.add_option_function<double>(
         "--lat", [&opts](const double& v) { opts.lat_deg = v; },
         "Latitude (deg, WGS84) for a log without a lat_deg column; overrides the column")
      ->check(CLI::Range(-90.0, 90.0));
  app.add_option_function<double>(
         "--lon", [&opts](const double& v) { opts.lon_deg = v; },
         "Longitude (deg) for a log without a lon_deg column; overrides the column")
      ->check(CLI::Range(-360.0, 360.0));
  app.add_option_function<double>(
         "--alt", [&opts](const double& v) { opts.alt_m = v; },
         "Height above the WGS84 ellipsoid (m) for a log without an alt_m column; overrides it")
      ->check(CLI::Range(-20000.0, 1.0e6));
  app.add_option_function<std::string>(
         "--date",
         [&opts](const std::string& v) {
           double y = 0;
           if (parse_date_option(v, y)) {
             opts.decimal_year = y;
             opts.date_text = v;
           }
         },
         "Date (ISO YYYY-MM-DD[THH:MM[:SS]] UTC, or a decimal year) for a log without a "
         "decimal_year/date column; overrides them")
      ->check(CLI::Validator(
          [](std::string& v) {
            double y = 0;
            return parse_date_option(v, y)
                       ? std::string()
                       : "expected an ISO date YYYY-MM-DD[THH:MM[:SS]] or a decimal year, got '" +
                             v + "'";
          },
          "DATE"));
}

}  // namespace magcal::cli
