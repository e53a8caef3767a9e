#include "log_reader.hpp"
#include "text.hpp"

#include "errors.hpp"
#include "export_hint.hpp"

#include "magcal/date.hpp"
#include "magcal/mounting.hpp"
#include "magcal/unit_check.hpp"
#include "magcal/frames.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

namespace magcal::cli {

namespace {

// Canonical keys, by index (must match log_column_keys()).
enum Key : int {
  k_time, k_mx, k_my, k_mz, k_heading, k_pitch, k_roll, k_qw, k_qx, k_qy, k_qz,
  k_lat, k_lon, k_alt, k_year, k_date, k_count
};


char lower(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

std::string strip_unit_suffix(const std::string& k) {
  for (const char* suf : {"_deg", "_s", "_m"}) {
    const std::string s = suf;
    if (k.size() > s.size() && k.compare(k.size() - s.size(), s.size(), s) == 0)
      return k.substr(0, k.size() - s.size());
  }
  return k;
}

constexpr int max_repeated_warnings = 5;

/// Header fields searched for a "did you mean" suggestion (a real log has tens).
constexpr std::size_t max_suggestion_fields = 1000;

}  // namespace

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (lower(a[i - 1]) == lower(b[j - 1]) ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

struct LogReader::Impl {
  CsvReader csv;
  LogOptions opts;
  LogWarningHandler warn;
  std::array<int, k_count> idx{};          // field index per key, −1 if absent
  std::array<std::string, k_count> name{};  // header name per key (after --columns)
  double mag_factor{1.0};
  bool pending{false};  // csv holds a row not yet returned (read at open)
  bool have_prev{false};
  double prev_time{0};
  long prev_line{0};
  int dup_warnings{0};
  bool warned_heading{false};  // a heading outside [-360, 720) was reported
  bool have_place{false};           // prev_year/prev_alt hold the previous row's values
  double prev_year{0}, prev_alt{0};
  long date_column{0}, alt_column{0};  // where those values last changed

  Impl(const std::string& path, const LogOptions& o, LogWarningHandler w, std::size_t chunk)
      : csv(path, ',', chunk), opts(o), warn(std::move(w)) {}

  void warning(long line, const std::string& what) {
    if (warn) warn(csv.file(), line, what);
  }
  double num(int k) const { return csv.number(static_cast<std::size_t>(idx[k]), name[k]); }
  [[noreturn]] void fail(int k, const std::string& what) const {
    csv.fail(static_cast<std::size_t>(idx[k]), "column '" + name[k] + "': " + what);
  }
  /// The heading field: any finite angle, wrapped into [0, 360) (a log may print
  /// 360.000 for 359.9996, or keep an unwrapped integral of the yaw rate). Values
  /// outside [-360, 720) are more than one turn off any convention: one warning.
  double wrapped_heading(long line) {
    const double v = num(k_heading);
    if (!(v >= -360.0 && v < 720.0) && !warned_heading) {
      warned_heading = true;
      warning(line, "column '" + name[k_heading] + "': heading " + shortest(v) +
                        " deg is outside [-360, 720): wrapped into [0, 360) (further such values are not reported)");
    }
    if (v >= 0.0 && v < 360.0) return v;
    double w = std::fmod(v, 360.0);
    if (w < 0.0) w += 360.0;
    return w >= 360.0 ? 0.0 : w;  // -1e-17 + 360 rounds to 360
  }
  double ranged(int k, double lo, double hi, bool hi_open, const char* what) const {
    const double v = num(k);
    if (v < lo || (hi_open ? v >= hi : v > hi))
      fail(k, std::string("expected ") + what + " in [" + shortest(lo) + ", " + shortest(hi) +
                  (hi_open ? ")" : "]") + " degrees, got " + shortest(v));
    return v;
  }
};

LogReader::LogReader(const std::string& path, const LogOptions& opts, LogWarningHandler on_warning,
                     std::size_t chunk_bytes)
    : impl_(std::make_unique<Impl>(path, opts, std::move(on_warning), chunk_bytes)) {
  Impl& m = *impl_;
  const auto& keys = log_column_keys();
  const auto& header = m.csv.header();
  const long hl = m.csv.header_line();
  std::vector<bool> used(header.size(), false);
  for (int k = 0; k < k_count; ++k) {
    const auto it = opts.columns.find(keys[k]);
    m.name[k] = it != opts.columns.end() ? it->second : keys[k];
    m.idx[k] = -1;
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] != m.name[k]) continue;
      if (m.idx[k] >= 0)
        throw InputError(m.csv.file(), hl, m.csv.header_column(i),
                         "column '" + m.name[k] + "' appears twice in the header (columns " +
                             std::to_string(m.idx[k] + 1) + " and " + std::to_string(i + 1) +
                             ")");
      m.idx[k] = static_cast<int>(i);
      used[i] = true;
    }
  }
  const auto has = [&m](int k) { return m.idx[k] >= 0; };
  for (int a = 0; a < k_count; ++a)
    for (int b = a + 1; b < k_count; ++b)
      if (has(a) && m.idx[a] == m.idx[b])
        throw InputError(m.csv.file(), hl, m.csv.header_column(static_cast<std::size_t>(m.idx[a])),
                         "column '" + m.name[a] + "' would be read as both '" + keys[a] +
                             "' and '" + keys[b] + "': check --columns");

  // An export `magcal import` converts (a PX4 ulog2csv topic) lacks the time
  // and magnetometer columns: one error that says how to convert it, before the
  // warnings about absent columns and instead of one "missing column" per column.
  if (!(has(k_time) && has(k_mx) && has(k_my) && has(k_mz))) {
    const std::string hint = px4_export_hint(m.csv.file(), header);
    if (!hint.empty()) throw InputError(m.csv.file(), hl, 0, hint);
  }

  std::vector<std::string> missing;
  const auto miss = [&](int k, const std::string& alternative) {
    std::string s = "missing column '" + m.name[k] + "'";
    if (m.name[k] != keys[k]) s += " (" + keys[k] + ", from --columns)";
    // Suggest the closest unused header name among the first
    // max_suggestion_fields (a hostile header with 10^5 fields or a 1 MiB name
    // must not take minutes). The distance is at least the length difference,
    // so names too long or too short to be within the limit are skipped.
    std::size_t best = std::string::npos;
    std::size_t best_d = 0;
    const std::string stripped = strip_unit_suffix(m.name[k]);
    const std::size_t limit = std::max<std::size_t>(2, m.name[k].size() / 3);
    const auto len_diff = [](std::size_t a, std::size_t b) { return a > b ? a - b : b - a; };
    const std::size_t n_search = std::min(header.size(), max_suggestion_fields);
    for (std::size_t i = 0; i < n_search; ++i) {
      if (used[i] || header[i].empty()) continue;
      if (std::min(len_diff(header[i].size(), m.name[k].size()),
                   len_diff(header[i].size(), stripped.size())) > limit)
        continue;
      const std::size_t d = std::min(edit_distance(header[i], m.name[k]),
                                     edit_distance(header[i], stripped));
      if (d <= limit && (best == std::string::npos || d < best_d)) {
        best = i;
        best_d = d;
      }
    }
    if (best != std::string::npos) s += " (did you mean '" + header[best] + "'?)";
    if (!alternative.empty()) s += " (" + alternative + ")";
    missing.push_back(s);
  };

  for (int k : {k_time, k_mx, k_my, k_mz})
    if (!has(k)) miss(k, "");

  // Attitude: a complete quaternion wins over Euler angles.
  const int nq = has(k_qw) + has(k_qx) + has(k_qy) + has(k_qz);
  if (nq == 4) {
    // magcal's own logs (simulate, import) carry both on purpose: no warning.
    summary_.attitude = AttitudeSource::quaternion;
  } else if (nq > 0) {
    for (int k : {k_qw, k_qx, k_qy, k_qz})
      if (!has(k)) miss(k, "a quaternion needs all of qw, qx, qy, qz");
  } else if (has(k_pitch) || has(k_roll) || has(k_heading) || opts.require_attitude) {
    if (!has(k_heading) && !has(k_pitch) && !has(k_roll)) {
      for (int k : {k_heading, k_pitch, k_roll}) miss(k, "or give qw, qx, qy, qz");
    } else {
      for (int k : {k_pitch, k_roll})
        if (!has(k)) miss(k, "");
      summary_.attitude = has(k_heading) ? AttitudeSource::euler : AttitudeSource::tilt_only;
    }
  }

  // Position and date: a command-line constant overrides a column.
  const auto constant_or_column = [&](const std::optional<double>& c, int k, const char* flag) {
    if (c) {
      if (has(k))
        m.warning(hl, std::string(flag) + " overrides the log's column '" + m.name[k] + "'");
      m.idx[k] = -1;
    } else if (!has(k)) {
      miss(k, std::string("or give ") + flag);
    }
  };
  constant_or_column(opts.lat_deg, k_lat, "--lat");
  constant_or_column(opts.lon_deg, k_lon, "--lon");
  if (opts.alt_m) {
    if (has(k_alt)) m.warning(hl, "--alt overrides the log's column '" + m.name[k_alt] + "'");
    m.idx[k_alt] = -1;
  } else if (!has(k_alt)) {
    m.warning(hl, "no column '" + m.name[k_alt] +
                      "' and no --alt: assuming 0 m above the ellipsoid (the field changes by "
                      "about 0.03% per km)");
  }
  if (opts.decimal_year) {
    if (has(k_year) || has(k_date))
      m.warning(hl, "--date overrides the log's column '" +
                        m.name[has(k_year) ? k_year : k_date] + "'");
    m.idx[k_year] = m.idx[k_date] = -1;
  } else if (has(k_year)) {
    m.idx[k_date] = -1;  // decimal_year wins over date
  } else if (!has(k_date)) {
    miss(k_year, "or a 'date' column, or give --date");
  }

  if (!missing.empty()) {
    std::string msg;
    for (const auto& s : missing) msg += (msg.empty() ? "" : "; ") + s;
    throw InputError(m.csv.file(), hl, 0, msg);
  }
  m.mag_factor = micro_tesla_per(opts.mag_unit);

  if (!m.csv.next_row())
    throw InputError(m.csv.file(), hl, 0, "no data rows: the file has only a header");
  m.pending = true;
}

LogReader::~LogReader() = default;

const std::string& LogReader::file() const { return impl_->csv.file(); }

bool LogReader::next(LogRecord& r) {
  Impl& m = *impl_;
  if (m.pending) {
    m.pending = false;
  } else if (!m.csv.next_row()) {
    return false;
  }
  const CsvReader& csv = m.csv;
  r.line = csv.line();

  r.time_s = m.num(k_time);
  if (m.have_prev) {
    if (r.time_s < m.prev_time)
      m.fail(k_time, "time goes backwards (" + shortest(r.time_s) + " s after " + shortest(m.prev_time) +
                         " s at line " + std::to_string(m.prev_line) +
                         "); time_s must not decrease");
    if (r.time_s == m.prev_time) {
      ++summary_.duplicate_times;
      if (m.dup_warnings < max_repeated_warnings) {
        ++m.dup_warnings;
        std::string w = "duplicate time " + shortest(r.time_s) + " s (same as line " +
                        std::to_string(m.prev_line) + "): the row is kept";
        if (m.dup_warnings == max_repeated_warnings) w += " (further duplicate-time warnings suppressed)";
        m.warning(r.line, w);
      }
    }
  }
  m.have_prev = true;
  m.prev_time = r.time_s;
  m.prev_line = r.line;

  for (int a = 0; a < 3; ++a) {
    const int k = k_mx + a;
    const double raw = m.num(k);
    r.mag_uT[a] = raw * m.mag_factor;
    // A finite reading can overflow in the conversion (1e307 G is 1e309 uT).
    if (!std::isfinite(r.mag_uT[a]))
      m.fail(k, "number out of range in uT (--mag-unit " + std::string(to_string(m.opts.mag_unit)) +
                    "), got " + shortest(raw));
  }

  r.has_heading = true;
  switch (summary_.attitude) {
    case AttitudeSource::quaternion: {
      const Eigen::Quaterniond q(m.num(k_qw), m.num(k_qx), m.num(k_qy), m.num(k_qz));
      const double n = q.norm();
      if (std::abs(n - 1.0) > 0.01)
        m.fail(k_qw, "quaternion (qw, qx, qy, qz) has norm " + shortest(n) +
                         ", expected 1 within 0.01 (scaled, or not a quaternion?)");
      if (std::abs(n - 1.0) > 1e-6) ++summary_.normalised_quaternions;
      r.q_nb = q.normalized();
      break;
    }
    case AttitudeSource::euler:
    case AttitudeSource::tilt_only: {
      double heading_deg = 0.0;
      if (summary_.attitude == AttitudeSource::tilt_only ||
          csv.field(static_cast<std::size_t>(m.idx[k_heading])).empty()) {
        r.has_heading = false;
        if (summary_.attitude == AttitudeSource::euler) ++summary_.rows_without_heading;
      } else {
        heading_deg = m.wrapped_heading(r.line);
      }
      const double pitch_deg = m.ranged(k_pitch, -90.0, 90.0, false, "pitch");
      const double roll_deg = m.ranged(k_roll, -180.0, 180.0, false, "roll");
      const EulerAngles<double> e{deg_to_rad(heading_deg), deg_to_rad(pitch_deg),
                                  deg_to_rad(roll_deg)};
      r.q_nb = quaternion_from_euler(e);
      break;
    }
    case AttitudeSource::none:
      r.q_nb = Eigen::Quaterniond::Identity();
      r.has_heading = false;
      break;
  }

  if (m.idx[k_lat] >= 0) {
    const double v = m.num(k_lat);
    if (v < -90.0 || v > 90.0)
      m.fail(k_lat, "expected latitude in [-90, 90] degrees, got " + shortest(v));
    r.lat_deg = v;
  } else {
    r.lat_deg = *m.opts.lat_deg;
  }
  if (m.idx[k_lon] >= 0) {
    const double v = m.num(k_lon);
    if (v < -360.0 || v > 360.0)
      m.fail(k_lon, "expected longitude in [-360, 360] degrees, got " + shortest(v));
    r.lon_deg = v;
  } else {
    r.lon_deg = *m.opts.lon_deg;
  }
  r.alt_m = m.idx[k_alt] >= 0 ? m.num(k_alt) : m.opts.alt_m.value_or(0.0);

  if (m.idx[k_year] >= 0) {
    r.decimal_year = m.num(k_year);
  } else if (m.idx[k_date] >= 0) {
    const std::string_view t = csv.field(static_cast<std::size_t>(m.idx[k_date]));
    if (t.empty()) m.fail(k_date, "empty field, expected an ISO date YYYY-MM-DD[THH:MM[:SS]]");
    if (!parse_iso_date(t.data(), t.size(), r.decimal_year))
      m.fail(k_date, "expected an ISO date YYYY-MM-DD[THH:MM[:SS]], got " + quote_for_message(t));
  } else {
    r.decimal_year = *m.opts.decimal_year;
  }
  // Columns only where the value changed (LogRecord::date_column): finding a
  // character column scans the line, 5-15 % of the parse time if done per row.
  if (!m.have_place || r.decimal_year != m.prev_year) {
    const int kd = m.idx[k_year] >= 0 ? k_year : k_date;
    m.date_column = m.idx[kd] >= 0 ? csv.column(static_cast<std::size_t>(m.idx[kd])) : 0;
  }
  if (!m.have_place || r.alt_m != m.prev_alt)
    m.alt_column = m.idx[k_alt] >= 0 ? csv.column(static_cast<std::size_t>(m.idx[k_alt])) : 0;
  m.have_place = true;
  m.prev_year = r.decimal_year;
  m.prev_alt = r.alt_m;
  r.date_column = m.date_column;
  r.alt_column = m.alt_column;

  if (summary_.records == 0) summary_.first_time_s = r.time_s;
  summary_.last_time_s = r.time_s;
  ++summary_.records;
  return true;
}

LogWarningHandler stderr_warnings() {
  return [](const std::string& file, long line, const std::string& what) {
    std::string loc = file;
    if (line > 0) loc += ":" + std::to_string(line);
    std::fprintf(stderr, "magcal: warning: %s: %s\n", loc.c_str(), what.c_str());
  };
}

std::string unit_check_message(const UnitCheckResult<double>& r, MagUnit used,
                               std::optional<MagUnit>& suggested) {
  suggested.reset();
  if (r.verdict != UnitVerdict::inconsistent) return std::string();
  const MagUnit units[] = {MagUnit::uT, MagUnit::nT, MagUnit::mG, MagUnit::G};
  // r.match indexes the factors given to evaluate(): see apply_unit_check.
  std::vector<MagUnit> others;
  for (MagUnit u : units)
    if (u != used) others.push_back(u);
  if (r.match >= 0 && static_cast<std::size_t>(r.match) < others.size()) suggested = others[static_cast<std::size_t>(r.match)];
  char ratio[32];
  std::snprintf(ratio, sizeof ratio, r.ratio >= 100.0 ? "%.0f" : "%.3g", r.ratio);  // "1030x", not "1.03e+03x"
  char buf[320];
  if (r.evidence == UnitEvidence::field_change)
    std::snprintf(buf, sizeof buf,
                  "the magnetometer readings change %sx as much as the model field (%.1f uT) turned by the "
                  "reference attitude (median over %ld pairs of samples; --mag-unit %s)",
                  ratio, r.model_field_uT, r.pairs, to_string(used));
  else
    std::snprintf(buf, sizeof buf,
                  "the magnetometer readings lie on a sphere of radius %.4g uT about their centre, %sx the "
                  "model field %.1f uT (--mag-unit %s)",
                  r.sphere_radius_uT, ratio, r.model_field_uT, to_string(used));
  std::string s = buf;
  if (suggested) return s + ": the log looks like " + to_string(*suggested) + "; use --mag-unit " + to_string(*suggested);
  return s + ": no unit explains it; check the magnetometer columns and their scale";
}

void apply_unit_check(const std::string& file, const UnitCheck<double>& check, const LogOptions& opts) {
  // Candidate mistakes as ratio factors: data in unit u read as `used` give
  // ratio µT-per-used / µT-per-u (mG read as uT: 10).
  std::vector<double> factors;
  for (MagUnit u : {MagUnit::uT, MagUnit::nT, MagUnit::mG, MagUnit::G})
    if (u != opts.mag_unit) factors.push_back(micro_tesla_per(opts.mag_unit) / micro_tesla_per(u));
  std::optional<MagUnit> suggested;
  const std::string msg = unit_check_message(check.evaluate(factors), opts.mag_unit, suggested);
  if (msg.empty()) return;
  if (suggested && !opts.mag_unit_given) throw InputError(file, 0, 0, msg);
  std::fprintf(stderr, "magcal: warning: %s: %s%s\n", file.c_str(), msg.c_str(),
               suggested ? " (kept: --mag-unit was given explicitly)" : "");
}

std::string mounting_message(const MountingResult<double>& r) {
  const AxisRotation* rot = r.named();
  if (!rot) return std::string();
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "the readings fit the model field if the sensor is mounted %s (residual RMS %.2f uT against "
                "%.2f uT as mounted, |F| %.1f uT; fit %s); check its orientation, or rotate the axes with "
                "magcal import --axis-map %s",
                rot->name, r.rms_uT, r.identity_rms_uT, r.model_field_uT,
                r.fit == MountingFit::with_bias ? "with bias" : "without bias", axis_map_text(*rot).c_str());
  return buf;
}

}  // namespace magcal::cli
