#include "export_hint.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <system_error>

namespace magcal::cli {

namespace fs = std::filesystem;

namespace {

/// The ulog2csv topics that name a file of the export (magcal import reads the
/// first three; the others are common enough to recognise a file by its name).
const char* const px4_topics[] = {"sensor_mag",          "vehicle_magnetometer", "vehicle_attitude",
                                  "vehicle_gps_position", "sensor_gps",           "sensor_combined",
                                  "vehicle_local_position", "vehicle_global_position"};

/// A ulog2csv file name split: LOG_<topic>_<instance>.csv.
struct UlogName {
  std::string log, topic, instance;
};

/// Splits `name` (no directory) as LOG_<topic>_<N>.csv for a topic of
/// px4_topics; false if it is not such a name.
bool split_ulog_name(const std::string& name, UlogName& out) {
  const std::string ext = ".csv";
  if (name.size() <= ext.size() || name.compare(name.size() - ext.size(), ext.size(), ext) != 0) return false;
  const std::string base = name.substr(0, name.size() - ext.size());
  const std::size_t us = base.rfind('_');
  if (us == std::string::npos || us + 1 == base.size()) return false;
  const std::string instance = base.substr(us + 1);
  if (!std::all_of(instance.begin(), instance.end(), [](char c) { return c >= '0' && c <= '9'; })) return false;
  const std::string rest = base.substr(0, us);  // LOG_<topic>
  for (const char* t : px4_topics) {
    const std::string topic = std::string("_") + t;
    if (rest.size() > topic.size() && rest.compare(rest.size() - topic.size(), topic.size(), topic) == 0) {
      out = {rest.substr(0, rest.size() - topic.size()), t, instance};
      return true;
    }
  }
  return false;
}

/// `s` as one shell word: as is when it has only safe characters, else in single quotes.
std::string shell_word(const std::string& s) {
  const bool safe = !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.' || c == '/' || c == '+' || c == ',' || c == ':' || c == '=';
  });
  if (safe) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// The import command for ulog prefix `prefix` (DIR/LOG), with `--mag-topic`
/// when it is not the default vehicle_magnetometer.
std::string import_command(const std::string& prefix, const std::string& mag_topic) {
  std::string cmd = "magcal import --preset px4 --ulog-prefix " + shell_word(prefix);
  if (!mag_topic.empty() && mag_topic != "vehicle_magnetometer") cmd += " --mag-topic " + mag_topic;
  return cmd + " -o " + shell_word(fs::path(prefix).filename().string() + ".csv");
}

const char* const import_doc = " (docs/import.md)";

}  // namespace

std::string px4_export_hint(const std::string& file, const std::vector<std::string>& header) {
  // pyulog's ulog2csv always writes `timestamp` first; magcal's logs start
  // with time_s. The topic's fields: x,y,z (sensor_mag) or arrays `name[0]`.
  if (header.empty() || header[0] != "timestamp") return {};
  const auto has = [&header](const char* f) { return std::find(header.begin(), header.end(), f) != header.end(); };
  const bool xyz = has("x") && has("y") && has("z");
  const bool array = std::any_of(header.begin(), header.end(), [](const std::string& h) {
    return h.size() > 3 && h.compare(h.size() - 3, 3, "[0]") == 0;
  });
  if (!xyz && !array) return {};

  std::string msg = "this looks like a PX4 ulog2csv export (one CSV per topic, first column 'timestamp'), not a "
                    "magcal log (docs/log-format.md); convert it with `";
  UlogName u;
  const fs::path p(file);
  if (split_ulog_name(p.filename().string(), u)) {
    const std::string mag_topic = u.topic == "sensor_mag" ? "sensor_mag_" + u.instance : std::string();
    msg += import_command((p.parent_path() / u.log).string(), mag_topic);
  } else {
    msg += "magcal import --preset px4 --ulog-prefix DIR/LOG -o LOG.csv";
  }
  return msg + "`" + import_doc;
}

std::string px4_directory_hint(const std::string& dir) {
  struct Topics {
    bool attitude{false}, vehicle_mag{false};
    std::string sensor_mag;  // the lowest sensor_mag instance seen, as "sensor_mag_N"
  };
  std::map<std::string, Topics> logs;  // by LOG, sorted
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    UlogName u;
    if (!split_ulog_name(e.path().filename().string(), u)) continue;
    Topics& t = logs[u.log];
    if (u.topic == "vehicle_attitude") t.attitude = true;
    if (u.topic == "vehicle_magnetometer") t.vehicle_mag = true;
    if (u.topic == "sensor_mag" && (t.sensor_mag.empty() || "sensor_mag_" + u.instance < t.sensor_mag))
      t.sensor_mag = "sensor_mag_" + u.instance;
  }
  if (ec) return {};
  std::vector<std::string> commands;
  std::size_t n_exports = 0;
  constexpr std::size_t max_named = 3;  // a folder of many exports: name a few, count the rest
  for (const auto& [log, t] : logs) {
    if (!t.attitude || (!t.vehicle_mag && t.sensor_mag.empty())) continue;
    if (++n_exports <= max_named)
      commands.push_back(import_command((fs::path(dir) / log).string(), t.vehicle_mag ? std::string() : t.sensor_mag));
  }
  if (n_exports == 0) return {};
  std::string msg = "this directory looks like a PX4 ulog2csv export (LOG_<topic>_<N>.csv files), not magcal logs "
                    "(docs/log-format.md); convert it with `" + commands[0] + "`";
  for (std::size_t i = 1; i < commands.size(); ++i) msg += ", `" + commands[i] + "`";
  if (n_exports > max_named) msg += " and " + std::to_string(n_exports - max_named) + " more";
  return msg + import_doc;
}

}  // namespace magcal::cli
