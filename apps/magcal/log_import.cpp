#include "log_import.hpp"
#include "text.hpp"

#include "atomic_output.hpp"
#include "csv_reader.hpp"
#include "errors.hpp"
#include "log_reader.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>

namespace magcal::cli {

double seconds_per(TimeUnit u) {
  switch (u) {
    case TimeUnit::s: return 1.0;
    case TimeUnit::ms: return 1e-3;
    case TimeUnit::us: return 1e-6;
    case TimeUnit::ns: return 1e-9;
  }
  return 1.0;
}

bool parse_time_unit(const std::string& text, TimeUnit& out) {
  if (text == "s") out = TimeUnit::s;
  else if (text == "ms") out = TimeUnit::ms;
  else if (text == "us" || text == "\xC2\xB5s") out = TimeUnit::us;
  else if (text == "ns") out = TimeUnit::ns;
  else return false;
  return true;
}

namespace {


std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}


// Index of header column `name`; `origin` says where the name came from.
std::size_t find_column(const CsvReader& csv, const std::string& name, const std::string& origin) {
  const auto& h = csv.header();
  for (std::size_t i = 0; i < h.size(); ++i)
    if (h[i] == name) return i;
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, name.size() / 3) + 1;
  for (const auto& c : h) {
    const std::size_t d = edit_distance(c, name);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  std::string what = "missing column '" + name + "' (" + origin + ")";
  if (!best.empty()) what += " (did you mean '" + best + "'?)";
  throw InputError(csv.file(), csv.header_line(), 0, what);
}

bool has_column(const CsvReader& csv, const std::string& name) {
  const auto& h = csv.header();
  return std::find(h.begin(), h.end(), name) != h.end();
}

template <class T> long sort_by_time(std::vector<double>& t, std::vector<T>& v) {
  long out_of_order = 0;
  for (std::size_t i = 1; i < t.size(); ++i)
    if (t[i] < t[i - 1]) ++out_of_order;
  if (out_of_order == 0) return 0;
  std::vector<std::size_t> idx(t.size());
  std::iota(idx.begin(), idx.end(), std::size_t(0));
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return t[a] < t[b]; });
  std::vector<double> t2(t.size());
  std::vector<T> v2(v.size());
  for (std::size_t i = 0; i < idx.size(); ++i) {
    t2[i] = t[idx[i]];
    v2[i] = v[idx[i]];
  }
  t.swap(t2);
  v.swap(v2);
  return out_of_order;
}

void finish_summary(StreamSummary& s, const std::vector<double>& t, double gap_factor) {
  s.rows = static_cast<long>(t.size());
  s.intervals = interval_stats(t, gap_factor);
  if (!t.empty()) {
    s.first_s = t.front();
    s.last_s = t.back();
  }
}

void require_rows(const CsvReader& csv) {
  if (csv.rows() == 0) throw InputError(csv.file(), csv.header_line() + 1, 0, "no data rows: the file has only a header");
}

struct MagStream {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> v_uT;
};

MagStream read_mag(const MagStreamSpec& m, StreamSummary& sum, double gap_factor) {
  CsvReader csv(m.file);
  const std::string origin = m.label.empty() ? "--mag-columns" : m.label;
  const std::size_t it = find_column(csv, m.t, origin + " t=" + m.t);
  const std::size_t ix = find_column(csv, m.x, origin + " x=" + m.x);
  const std::size_t iy = find_column(csv, m.y, origin + " y=" + m.y);
  const std::size_t iz = find_column(csv, m.z, origin + " z=" + m.z);
  MagStream s;
  while (csv.next_row()) {
    s.t.push_back(csv.number(it, m.t) * m.s_per_unit);
    s.v_uT.emplace_back(csv.number(ix, m.x) * m.uT_per_unit, csv.number(iy, m.y) * m.uT_per_unit,
                        csv.number(iz, m.z) * m.uT_per_unit);
  }
  require_rows(csv);
  sum.out_of_order = sort_by_time(s.t, s.v_uT);
  finish_summary(sum, s.t, gap_factor);
  return s;
}

struct AttitudeStream {
  std::vector<double> t;
  std::vector<Eigen::Quaterniond> q_nb;
};

AttitudeStream read_attitude(const ImportSpec& spec, StreamSummary& sum) {
  const AttitudeStreamSpec& a = spec.attitude;
  CsvReader csv(a.file);
  const std::string origin = a.label.empty() ? "--attitude-columns" : a.label;
  const std::size_t it = find_column(csv, a.t, origin + " t=" + a.t);
  std::size_t c[4] = {0, 0, 0, 0};
  if (a.quaternion) {
    c[0] = find_column(csv, a.qw, origin + " qw=" + a.qw);
    c[1] = find_column(csv, a.qx, origin + " qx=" + a.qx);
    c[2] = find_column(csv, a.qy, origin + " qy=" + a.qy);
    c[3] = find_column(csv, a.qz, origin + " qz=" + a.qz);
  } else {
    c[0] = find_column(csv, a.heading, origin + " heading=" + a.heading);
    c[1] = find_column(csv, a.pitch, origin + " pitch=" + a.pitch);
    c[2] = find_column(csv, a.roll, origin + " roll=" + a.roll);
  }
  const double deg_per_unit = rad_to_deg(a.rad_per_angle_unit);
  AttitudeStream s;
  while (csv.next_row()) {
    s.t.push_back(csv.number(it, a.t) * a.s_per_unit);
    Eigen::Quaterniond q;
    if (a.quaternion) {
      q = Eigen::Quaterniond(csv.number(c[0], a.qw), csv.number(c[1], a.qx), csv.number(c[2], a.qy),
                             csv.number(c[3], a.qz));
      const double n = q.norm();
      if (!(std::abs(n - 1.0) <= 0.01)) {
        char b[64];
        std::snprintf(b, sizeof b, "%.17g", n);
        csv.fail(c[0], "column '" + a.qw + "': quaternion (" + a.qw + ", " + a.qx + ", " + a.qy + ", " + a.qz +
                           ") has norm " + b + ", expected 1 within 0.01 (scaled, or not a quaternion?)");
      }
      q.normalize();
    } else {
      const double h = csv.number(c[0], a.heading), p = csv.number(c[1], a.pitch), r = csv.number(c[2], a.roll);
      const double p_deg = p * deg_per_unit;
      if (!(std::abs(p_deg) <= 90.0 + 1e-9))
        csv.fail(c[1], "column '" + a.pitch + "': expected pitch in [-90, 90] degrees, got " + fmt("%g", p_deg));
      EulerAngles<double> e;
      e.heading_rad = h * a.rad_per_angle_unit;
      e.pitch_rad = p * a.rad_per_angle_unit;
      e.roll_rad = r * a.rad_per_angle_unit;
      q = quaternion_from_euler(e);
    }
    if (a.frame == AttitudeFrame::enu) q = ned_from_enu(q);
    if (spec.attitude_of_sensor) {
      Eigen::Quaterniond qb;
      if (!body_attitude_from_sensor(q, spec.axis_map, qb))
        throw CliError(exit_usage, "--axis-map " + spec.axis_map.to_string() +
                                       " is a reflection (det -1): with --attitude-of sensor it must be a rotation");
      q = qb;
    }
    s.q_nb.push_back(q);
  }
  require_rows(csv);
  sum.out_of_order = sort_by_time(s.t, s.q_nb);
  finish_summary(sum, s.t, spec.gap_factor);
  return s;
}

struct PositionStream {
  std::vector<double> t;
  std::vector<PositionFix> fixes;
  std::vector<double> utc_offsets_s;  // utc − t of rows with a known UTC time
  bool has_decimal_year{false}, has_utc{false};
};

PositionStream read_position(const PositionStreamSpec& p, StreamSummary& sum, double gap_factor) {
  CsvReader csv(p.file);
  const std::string origin = p.label.empty() ? "--position-columns" : p.label;
  const std::size_t it = find_column(csv, p.t, origin + " t=" + p.t);
  const std::size_t ila = find_column(csv, p.lat, origin + " lat=" + p.lat);
  const std::size_t ilo = find_column(csv, p.lon, origin + " lon=" + p.lon);
  const std::size_t ial = find_column(csv, p.alt, origin + " alt=" + p.alt);
  PositionStream s;
  std::size_t idy = 0, iut = 0, ifx = 0;
  if (!p.decimal_year.empty()) {
    idy = find_column(csv, p.decimal_year, origin + " decimal_year=" + p.decimal_year);
    s.has_decimal_year = true;
  }
  if (!p.utc.empty()) {
    iut = find_column(csv, p.utc, origin + " utc=" + p.utc);
    s.has_utc = true;
  }
  const bool filter_fix = !p.fix_type.empty() && has_column(csv, p.fix_type);
  if (filter_fix) ifx = find_column(csv, p.fix_type, origin);
  while (csv.next_row()) {
    if (filter_fix && csv.number(ifx, p.fix_type) < p.min_fix_type) {
      ++sum.skipped;
      continue;
    }
    PositionFix f;
    f.time_s = csv.number(it, p.t) * p.s_per_unit;
    f.lat_deg = csv.number(ila, p.lat) * p.deg_per_unit;
    if (!(std::abs(f.lat_deg) <= 90.0))
      csv.fail(ila, "column '" + p.lat + "': expected latitude in [-90, 90] degrees, got " + fmt("%g", f.lat_deg));
    f.lon_deg = csv.number(ilo, p.lon) * p.deg_per_unit;
    if (!(std::abs(f.lon_deg) <= 360.0))
      csv.fail(ilo, "column '" + p.lon + "': expected longitude in [-360, 360] degrees, got " + fmt("%g", f.lon_deg));
    f.alt_m = csv.number(ial, p.alt) * p.m_per_unit;
    if (s.has_decimal_year) f.decimal_year = csv.number(idy, p.decimal_year);
    if (s.has_utc) {
      const double u = csv.number(iut, p.utc) * p.utc_s_per_unit;
      if (u > 0) s.utc_offsets_s.push_back(u - f.time_s);
    }
    s.t.push_back(f.time_s);
    s.fixes.push_back(f);
  }
  require_rows(csv);
  sum.out_of_order = sort_by_time(s.t, s.fixes);
  finish_summary(sum, s.t, gap_factor);
  return s;
}

double median(std::vector<double> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

}  // namespace

std::string parse_stream_columns(const std::string& text, const std::string& option,
                                 const std::vector<std::string>& keys, std::map<std::string, std::string>& out) {
  std::map<std::string, std::string> m;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t comma = text.find(',', pos);
    if (comma == std::string::npos) comma = text.size();
    const std::string item = text.substr(pos, comma - pos);
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || trim(item.substr(0, eq)).empty() || trim(item.substr(eq + 1)).empty())
      return option + ": expected key=COLUMN, got '" + trim(item) + "'";
    const std::string key = trim(item.substr(0, eq)), name = trim(item.substr(eq + 1));
    if (std::find(keys.begin(), keys.end(), key) == keys.end())
      return "unknown key '" + key + "' in " + option + " (valid keys: " + join(keys) + ")";
    if (m.count(key)) return "key '" + key + "' given twice in " + option;
    m[key] = name;
    pos = comma + 1;
  }
  out = m;
  return std::string();
}

namespace {
std::string missing_keys(const std::map<std::string, std::string>& cols, const std::vector<std::string>& need) {
  std::vector<std::string> miss;
  for (const auto& k : need)
    if (!cols.count(k)) miss.push_back("'" + k + "'");
  return join(miss);
}
std::string get(const std::map<std::string, std::string>& m, const std::string& k) {
  auto it = m.find(k);
  return it == m.end() ? std::string() : it->second;
}
}  // namespace

MagStreamSpec mag_spec_from_columns(const std::string& file, const std::map<std::string, std::string>& cols) {
  const std::string miss = missing_keys(cols, {"t", "x", "y", "z"});
  if (!miss.empty()) throw CliError(exit_usage, "--mag-columns needs t, x, y, z; missing " + miss);
  MagStreamSpec m;
  m.file = file;
  m.t = get(cols, "t");
  m.x = get(cols, "x");
  m.y = get(cols, "y");
  m.z = get(cols, "z");
  return m;
}

AttitudeStreamSpec attitude_spec_from_columns(const std::string& file, const std::map<std::string, std::string>& cols) {
  const bool any_q = cols.count("qw") || cols.count("qx") || cols.count("qy") || cols.count("qz");
  const bool any_e = cols.count("heading") || cols.count("pitch") || cols.count("roll");
  const std::string head = "--attitude-columns needs t and either qw, qx, qy, qz or heading, pitch, roll";
  if (any_q && any_e) throw CliError(exit_usage, head + "; got both quaternion and Euler keys");
  if (!any_q && !any_e) throw CliError(exit_usage, head + "; got neither");
  const std::string miss = missing_keys(
      cols, any_q ? std::vector<std::string>{"t", "qw", "qx", "qy", "qz"} : std::vector<std::string>{"t", "heading", "pitch", "roll"});
  if (!miss.empty()) throw CliError(exit_usage, head + "; missing " + miss);
  AttitudeStreamSpec a;
  a.file = file;
  a.t = get(cols, "t");
  a.quaternion = any_q;
  a.qw = get(cols, "qw");
  a.qx = get(cols, "qx");
  a.qy = get(cols, "qy");
  a.qz = get(cols, "qz");
  a.heading = get(cols, "heading");
  a.pitch = get(cols, "pitch");
  a.roll = get(cols, "roll");
  return a;
}

PositionStreamSpec position_spec_from_columns(const std::string& file, const std::map<std::string, std::string>& cols) {
  const std::string miss = missing_keys(cols, {"t", "lat", "lon", "alt"});
  if (!miss.empty())
    throw CliError(exit_usage, "--position-columns needs t, lat, lon, alt (optional decimal_year or utc); missing " + miss);
  if (cols.count("decimal_year") && cols.count("utc"))
    throw CliError(exit_usage, "--position-columns: give decimal_year or utc, not both");
  PositionStreamSpec p;
  p.file = file;
  p.t = get(cols, "t");
  p.lat = get(cols, "lat");
  p.lon = get(cols, "lon");
  p.alt = get(cols, "alt");
  p.decimal_year = get(cols, "decimal_year");
  p.utc = get(cols, "utc");
  return p;
}

namespace {

// The header of a CSV file (InputError if it cannot be opened).
std::vector<std::string> header_of(const std::string& file) { return CsvReader(file).header(); }

bool contains(const std::vector<std::string>& h, const std::string& n) {
  return std::find(h.begin(), h.end(), n) != h.end();
}

}  // namespace

ImportSpec px4_preset(const std::string& prefix, const std::string& mag_topic) {
  namespace fs = std::filesystem;
  ImportSpec s;
  auto need = [&](const std::string& topic) {
    const std::string f = prefix + "_" + topic + ".csv";
    if (!fs::is_regular_file(f))
      throw InputError(f, 0, 0, "cannot open: no such file (PX4 preset: expected ulog2csv's <log>_" + topic +
                                    ".csv next to --ulog-prefix " + prefix + ")");
    return f;
  };
  MagStreamSpec& m = s.mag;
  m.uT_per_unit = micro_tesla_per(MagUnit::G);
  m.s_per_unit = 1e-6;
  if (mag_topic == "vehicle_magnetometer") {
    m.file = need("vehicle_magnetometer_0");
    m.label = "PX4 vehicle_magnetometer";
    m.x = "magnetometer_ga[0]";
    m.y = "magnetometer_ga[1]";
    m.z = "magnetometer_ga[2]";
  } else if (mag_topic.rfind("sensor_mag", 0) == 0) {
    std::string inst = mag_topic.size() > 10 ? mag_topic.substr(10) : "_0";
    if (inst.size() < 2 || inst[0] != '_' || inst.find_first_not_of("0123456789", 1) != std::string::npos)
      throw CliError(exit_usage, "--mag-topic: expected vehicle_magnetometer, sensor_mag or sensor_mag_N, got '" +
                                     mag_topic + "'");
    m.file = need("sensor_mag" + inst);
    m.label = "PX4 sensor_mag" + inst;
    m.x = "x";
    m.y = "y";
    m.z = "z";
  } else {
    throw CliError(exit_usage, "--mag-topic: expected vehicle_magnetometer, sensor_mag or sensor_mag_N, got '" +
                                   mag_topic + "'");
  }
  // The sample time where the topic has it (sensor_mag; vehicle_magnetometer from v1.12).
  m.t = contains(header_of(m.file), "timestamp_sample") ? "timestamp_sample" : "timestamp";

  AttitudeStreamSpec& a = s.attitude;
  a.file = need("vehicle_attitude_0");
  a.label = "PX4 vehicle_attitude";
  a.t = contains(header_of(a.file), "timestamp_sample") ? "timestamp_sample" : "timestamp";
  a.quaternion = true;
  a.qw = "q[0]";
  a.qx = "q[1]";
  a.qy = "q[2]";
  a.qz = "q[3]";
  a.s_per_unit = 1e-6;
  a.frame = AttitudeFrame::ned;

  for (const char* topic : {"vehicle_gps_position_0", "sensor_gps_0"}) {
    const std::string f = prefix + "_" + topic + ".csv";
    if (!fs::is_regular_file(f)) continue;
    const auto h = header_of(f);
    PositionStreamSpec p;
    p.file = f;
    p.label = std::string("PX4 ") + topic;
    p.t = "timestamp";
    p.s_per_unit = 1e-6;
    if (contains(h, "lat")) {  // up to v1.13: int 1e-7 deg, mm
      p.lat = "lat";
      p.lon = "lon";
      p.deg_per_unit = 1e-7;
      p.alt = "alt_ellipsoid";
      p.m_per_unit = 1e-3;
    } else {  // v1.14+: latitude_deg, longitude_deg, altitude_ellipsoid_m
      p.lat = "latitude_deg";
      p.lon = "longitude_deg";
      p.alt = "altitude_ellipsoid_m";
    }
    p.utc = "time_utc_usec";
    p.utc_s_per_unit = 1e-6;
    p.fix_type = "fix_type";
    p.min_fix_type = 3;
    s.position = p;
    break;
  }
  if (!s.position)
    s.no_position_note = "no " + prefix + "_vehicle_gps_position_0.csv or " + prefix + "_sensor_gps_0.csv";
  return s;
}

ImportSpec broad_preset(const std::string& file) {
  ImportSpec s;
  s.mag.file = file;
  s.mag.label = "BROAD";
  s.mag.t = "time_s";
  s.mag.x = "mag_x";
  s.mag.y = "mag_y";
  s.mag.z = "mag_z";
  s.attitude.file = file;
  s.attitude.label = "BROAD";
  s.attitude.t = "time_s";
  s.attitude.quaternion = true;
  s.attitude.qw = "qw";
  s.attitude.qx = "qx";
  s.attitude.qy = "qy";
  s.attitude.qz = "qz";
  PositionStreamSpec p;
  p.file = file;
  p.label = "BROAD";
  p.t = "time_s";
  p.lat = "lat_deg";
  p.lon = "lon_deg";
  p.alt = "alt_m";
  p.decimal_year = "decimal_year";
  s.position = p;
  return s;
}

std::vector<ImportedRow> merge_streams(const ImportSpec& spec, ImportSummary& sum) {
  sum = ImportSummary();
  sum.mag.label = spec.mag.label.empty() ? spec.mag.file : spec.mag.label;
  sum.attitude.label = spec.attitude.label.empty() ? spec.attitude.file : spec.attitude.label;

  // Position and date sources are decided before reading the large streams, so a
  // missing constant is reported at once.
  const bool pos_stream = spec.position.has_value();
  const bool need_latlon = !(spec.lat_deg && spec.lon_deg);
  if (!pos_stream) {
    std::vector<std::string> miss;
    if (!spec.lat_deg) miss.push_back("--lat");
    if (!spec.lon_deg) miss.push_back("--lon");
    if (!spec.alt_m) miss.push_back("--alt");
    if (!spec.decimal_year) miss.push_back("--date");
    if (!miss.empty())
      throw CliError(exit_usage, spec.no_position_note.empty()
                                     ? "no position stream: give --position FILE, or the constants --lat, --lon, "
                                       "--alt and --date (missing: " + join(miss) + ")"
                                     : "no position stream (" + spec.no_position_note +
                                           "): give the constants --lat, --lon, --alt and --date (missing: " +
                                           join(miss) + ")");
  } else if (!spec.decimal_year && spec.position->decimal_year.empty() && spec.position->utc.empty()) {
    throw CliError(exit_usage, "no date: the position stream has no decimal_year or utc column; give --date");
  }

  MagStream mag = read_mag(spec.mag, sum.mag, spec.gap_factor);
  AttitudeStream att = read_attitude(spec, sum.attitude);
  PositionStream pos;
  double utc_offset_s = 0;
  bool date_from_utc = false;
  if (pos_stream) {
    sum.have_position_stream = true;
    sum.position.label = spec.position->label.empty() ? spec.position->file : spec.position->label;
    pos = read_position(*spec.position, sum.position, spec.gap_factor);
    if (pos.fixes.empty() && (need_latlon || !spec.alt_m || !spec.decimal_year))
      throw InputError(spec.position->file, 0, 0,
                       "no position fixes: all " + std::to_string(sum.position.skipped) + " rows have " +
                           spec.position->fix_type + " < " + std::to_string(spec.position->min_fix_type) +
                           "; give --lat, --lon, --alt and --date");
    if (!spec.decimal_year && pos.has_utc) {
      if (pos.utc_offsets_s.empty())
        throw InputError(spec.position->file, 0, 0,
                         "no date: column '" + spec.position->utc + "' is never > 0 (no UTC time); give --date");
      utc_offset_s = median(pos.utc_offsets_s);
      date_from_utc = true;
    }
  }
  sum.position_source = !pos_stream ? "constants" : (spec.lat_deg || spec.lon_deg || spec.alt_m) ? "stream + constants" : "stream";
  sum.date_source = spec.decimal_year ? "--date" : date_from_utc ? "UTC column '" + spec.position->utc + "'"
                                                                 : "column '" + (pos_stream ? spec.position->decimal_year : std::string()) + "'";

  std::vector<ImportedRow> rows;
  rows.reserve(mag.t.size());
  for (std::size_t k = 0; k < mag.t.size(); ++k) {
    const double t = mag.t[k];
    Bracket b;
    if (!find_bracket(att.t, t, b)) {
      if (att.t.empty() || t < att.t.front()) ++sum.dropped_before;
      else ++sum.dropped_after;
      continue;
    }
    // A mag sample at an attitude sample's time needs no interpolation, so an
    // attitude gap next to it does not matter (BROAD: both streams share one clock).
    const bool at_left = t == att.t[b.index];
    const bool at_right = !at_left && att.t.size() > 1 && t == att.t[b.index + 1];
    if (!at_left && !at_right && b.width_s > spec.max_attitude_gap_s) {
      ++sum.dropped_in_gap;
      continue;
    }
    ImportedRow r;
    r.time_s = t;
    r.mag_uT = spec.axis_map.apply(mag.v_uT[k]);
    r.q_nb = at_left ? att.q_nb[b.index]
             : at_right ? att.q_nb[b.index + 1]
                        : slerp(att.q_nb[b.index], att.q_nb[b.index + 1], b.fraction);
    if (r.q_nb.w() < 0) r.q_nb.coeffs() = -r.q_nb.coeffs();
    PositionFix f;
    if (pos_stream && !pos.fixes.empty()) interpolate_position(pos.fixes, pos.t, t, f);
    r.lat_deg = spec.lat_deg ? *spec.lat_deg : f.lat_deg;
    r.lon_deg = spec.lon_deg ? *spec.lon_deg : f.lon_deg;
    r.alt_m = spec.alt_m ? *spec.alt_m : f.alt_m;
    r.decimal_year = spec.decimal_year ? *spec.decimal_year
                     : date_from_utc   ? decimal_year_from_unix_seconds(t + utc_offset_s)
                                       : f.decimal_year;
    rows.push_back(r);
  }
  sum.written = static_cast<long>(rows.size());
  if (!rows.empty()) sum.first_decimal_year = rows.front().decimal_year;
  if (!rows.empty() && date_from_utc) {
    const CivilTime c = civil_from_unix_seconds(rows.front().time_s + utc_offset_s);
    char b[40];
    const int sec = static_cast<int>(c.seconds_of_day);
    std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d", c.year, c.month, c.day, sec / 3600, sec / 60 % 60,
                  sec % 60);
    sum.first_utc = b;
  }
  if (rows.empty())
    throw CliError(exit_input, "nothing to import: all " + std::to_string(mag.t.size()) +
                                   " magnetometer samples (" + fmt("%.6f", sum.mag.first_s) + " .. " +
                                   fmt("%.6f", sum.mag.last_s) + " s) fall outside the attitude samples (" +
                                   fmt("%.6f", sum.attitude.first_s) + " .. " + fmt("%.6f", sum.attitude.last_s) +
                                   " s) or in attitude gaps > " + fmt("%g", spec.max_attitude_gap_s) +
                                   " s: check --time-unit and that both streams use one clock");
  return rows;
}

std::string imported_header() {
  return "time_s,mag_x,mag_y,mag_z,heading_deg,pitch_deg,roll_deg,lat_deg,lon_deg,alt_m,decimal_year,qw,qx,qy,qz";
}

std::string imported_row_text(const ImportedRow& r) {
  const EulerAngles<double> e = euler_from_quaternion(r.q_nb);
  double h = wrap_360_deg(rad_to_deg(e.heading_rad));
  if (h >= 359.99995) h = 0.0;  // would print as 360.0000
  char b[512];
  auto z = [](double v, double half_ulp) { return std::abs(v) < half_ulp ? 0.0 : v; };  // no "-0.0000"
  std::snprintf(b, sizeof b, "%.6f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.8f,%.8f,%.3f,%.8f,%.9f,%.9f,%.9f,%.9f", r.time_s,
                z(r.mag_uT.x(), 5e-5), z(r.mag_uT.y(), 5e-5), z(r.mag_uT.z(), 5e-5), h,
                z(rad_to_deg(e.pitch_rad), 5e-5), z(rad_to_deg(e.roll_rad), 5e-5), r.lat_deg, r.lon_deg, r.alt_m,
                r.decimal_year, r.q_nb.w(), z(r.q_nb.x(), 5e-10), z(r.q_nb.y(), 5e-10), z(r.q_nb.z(), 5e-10));
  return b;
}

void write_imported(const std::string& output, const std::vector<ImportedRow>& rows) {
  AtomicOutputFile out(output);
  std::string chunk = imported_header() + "\n";
  for (const auto& r : rows) {
    chunk += imported_row_text(r);
    chunk += '\n';
    if (chunk.size() > (std::size_t(1) << 16)) {
      out.write(chunk);
      chunk.clear();
    }
  }
  out.write(chunk);
  out.commit();
}

namespace {
std::string stream_line(const char* what, const StreamSummary& s) {
  std::ostringstream o;
  const IntervalStats& iv = s.intervals;
  o << "  " << what << ": " << s.rows << " rows (" << s.label << "), " << fmt("%.6f", s.first_s) << " .. "
    << fmt("%.6f", s.last_s) << " s";
  if (iv.intervals > 0) {
    o << ", median interval " << fmt("%.4g", iv.median_s) << " s";
    if (iv.median_s > 0) o << " (" << fmt("%.4g", 1.0 / iv.median_s) << " Hz)";
    o << ", " << iv.gaps << (iv.gaps == 1 ? " gap" : " gaps") << " > " << fmt("%.4g", iv.gap_threshold_s)
      << " s, largest interval " << fmt("%.4g", iv.largest_s) << " s at " << fmt("%.6f", iv.largest_at_s) << " s";
  }
  if (s.out_of_order > 0) o << ", " << s.out_of_order << " rows out of time order (sorted)";
  if (s.skipped > 0) o << ", " << s.skipped << " rows skipped (no 3D fix)";
  o << "\n";
  return o.str();
}
}  // namespace

std::string format_import_summary(const ImportSummary& s, const std::string& output) {
  std::ostringstream o;
  o << "magcal import: " << s.written << " samples written to " << (output == "-" ? "<stdout>" : output) << "\n";
  o << stream_line("mag", s.mag);
  o << stream_line("attitude", s.attitude);
  if (s.have_position_stream) o << stream_line("position", s.position);
  o << "  dropped mag samples: " << s.dropped_before << " before the first attitude sample, " << s.dropped_after
    << " after the last, " << s.dropped_in_gap << " inside attitude gaps\n";
  o << "  position from " << s.position_source << "; date from " << s.date_source << ": "
    << (s.first_utc.empty() ? std::string() : s.first_utc + " UTC, ") << "decimal year "
    << fmt("%.6f", s.first_decimal_year) << "\n";
  return o.str();
}

}  // namespace magcal::cli
