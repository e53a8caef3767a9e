#include "params_json.hpp"

#include "atomic_output.hpp"
#include "errors.hpp"

#include <Eigen/SVD>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <cerrno>
#include <filesystem>
#include <fstream>

namespace magcal::cli {

namespace {

using ojson = nlohmann::ordered_json;
using json = nlohmann::json;

// ---- writing ------------------------------------------------------------------

double finite(double v, const char* key) {
  if (!std::isfinite(v))
    throw CliError(exit_internal, std::string("refusing to write params: key '") + key +
                                      "' is not finite");
  return v;
}

ojson vec(const Eigen::Vector3d& v, const char* key) {
  return ojson::array({finite(v.x(), key), finite(v.y(), key), finite(v.z(), key)});
}

ojson mat(const Eigen::Matrix3d& m, const char* key) {
  ojson a = ojson::array();
  for (int i = 0; i < 3; ++i) a.push_back(vec(m.row(i).transpose(), key));
  return a;
}

// ---- reading ------------------------------------------------------------------

struct Reader {
  const std::string& file;
  [[noreturn]] void fail(const std::string& what) const { throw InputError(file, 0, 0, what); }

  const json& need(const json& obj, const std::string& key, const std::string& path) const {
    const auto it = obj.find(key);
    if (it == obj.end()) fail("missing key '" + path + "'");
    return *it;
  }
  double number(const json& v, const std::string& path) const {
    if (!v.is_number()) fail("key '" + path + "' must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail("key '" + path + "' must be a finite number");
    return d;
  }
  std::string string(const json& v, const std::string& path) const {
    if (!v.is_string()) fail("key '" + path + "' must be a string");
    return v.get<std::string>();
  }
  bool boolean(const json& v, const std::string& path) const {
    if (!v.is_boolean()) fail("key '" + path + "' must be true or false");
    return v.get<bool>();
  }
  Eigen::Vector3d vec3(const json& v, const std::string& path) const {
    if (!v.is_array() || v.size() != 3) fail("key '" + path + "' must be an array of 3 numbers");
    Eigen::Vector3d out;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number()) fail("key '" + path + "' must be an array of 3 numbers");
      out[i] = number(v[i], path + "[" + std::to_string(i) + "]");
    }
    return out;
  }
  Eigen::Matrix3d mat3(const json& v, const std::string& path) const {
    const std::string msg = "key '" + path + "' must be a 3×3 array of numbers";
    if (!v.is_array() || v.size() != 3) fail(msg);
    Eigen::Matrix3d out;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_array() || v[i].size() != 3) fail(msg);
      for (int j = 0; j < 3; ++j) {
        if (!v[i][j].is_number()) fail(msg);
        out(i, j) = number(v[i][j], path + "[" + std::to_string(i) + "][" + std::to_string(j) + "]");
      }
    }
    return out;
  }
  const json& object(const json& v, const std::string& path) const {
    if (!v.is_object()) fail("key '" + path + "' must be an object");
    return v;
  }
};

}  // namespace

Calibration<double> calibration_of(const ParamsDoc& doc) {
  Calibration<double> c;
  if (!parse_fit_kind(doc.fit.c_str(), c.fit)) c.fit = FitKind::affine;
  c.soft_iron = doc.soft_iron;
  c.bias = doc.bias_uT;
  return c;
}

void set_calibration(ParamsDoc& doc, const Calibration<double>& cal) {
  doc.fit = to_string(cal.fit);
  doc.bias_uT = cal.bias;
  doc.soft_iron = cal.soft_iron;
  if (cal.fit == FitKind::bias || cal.fit == FitKind::diagonal) doc.scale = cal.scale();
  else doc.scale.reset();
}

std::string params_to_json(const ParamsDoc& d) {
  ojson j;
  j["format_version"] = d.format_version;
  j["magcal_version"] = d.magcal_version.empty() ? std::string(MAGCAL_VERSION) : d.magcal_version;
  j["fit"] = d.fit;
  j["unit"] = d.unit;
  j["bias"] = vec(d.bias_uT, "bias");
  if (d.scale) j["scale"] = vec(*d.scale, "scale");
  j["soft_iron"] = mat(d.soft_iron, "soft_iron");
  if (d.reference_field) {
    const ReferenceFieldDoc& r = *d.reference_field;
    ojson o;
    o["model"] = r.model;
    o["decimal_year"] = finite(r.decimal_year, "reference_field.decimal_year");
    o["date"] = r.date;
    o["lat_deg"] = finite(r.lat_deg, "reference_field.lat_deg");
    o["lon_deg"] = finite(r.lon_deg, "reference_field.lon_deg");
    o["alt_m"] = finite(r.alt_m, "reference_field.alt_m");
    o["field_ned_uT"] = vec(r.field_ned_uT, "reference_field.field_ned_uT");
    o["declination_deg"] = finite(r.declination_deg, "reference_field.declination_deg");
    o["inclination_deg"] = finite(r.inclination_deg, "reference_field.inclination_deg");
    o["total_uT"] = finite(r.total_uT, "reference_field.total_uT");
    j["reference_field"] = o;
  }
  if (d.coverage) {
    ojson o;
    o["heading_span_deg"] = finite(d.coverage->heading_span_deg, "coverage.heading_span_deg");
    o["pitch_span_deg"] = finite(d.coverage->pitch_span_deg, "coverage.pitch_span_deg");
    o["roll_span_deg"] = finite(d.coverage->roll_span_deg, "coverage.roll_span_deg");
    o["samples"] = d.coverage->samples;
    j["coverage"] = o;
  }
  if (d.residual_rms_uT) j["residual_rms_uT"] = vec(*d.residual_rms_uT, "residual_rms_uT");
  if (d.uncertainty) {
    ojson o;
    o["bias_std_uT"] = vec(d.uncertainty->bias_std_uT, "uncertainty.bias_std_uT");
    o["scale_std"] = vec(d.uncertainty->scale_std, "uncertainty.scale_std");
    o["soft_iron_std"] = mat(d.uncertainty->soft_iron_std, "uncertainty.soft_iron_std");
    j["uncertainty"] = o;
  }
  if (d.heading_std_deg) j["heading_std_deg"] = finite(*d.heading_std_deg, "heading_std_deg");
  if (d.envelope) {
    ojson o;
    ojson t = ojson::array(), sd = ojson::array();
    for (double v : d.envelope->tilt_deg) t.push_back(finite(v, "envelope.tilt_deg"));
    for (double v : d.envelope->heading_std_deg) sd.push_back(finite(v, "envelope.heading_std_deg"));
    o["tilt_deg"] = t;
    o["heading_std_deg"] = sd;
    o["trusted_tilt_deg"] = finite(d.envelope->trusted_tilt_deg, "envelope.trusted_tilt_deg");
    o["expected_heading_accuracy_deg"] =
        finite(d.envelope->expected_heading_accuracy_deg, "envelope.expected_heading_accuracy_deg");
    j["envelope"] = o;
  }
  if (d.local_field_offset_ned_uT)
    j["local_field_offset_ned_uT"] = vec(*d.local_field_offset_ned_uT, "local_field_offset_ned_uT");
  j["passed"] = d.passed;
  ojson checks = ojson::array();
  for (const CheckDoc& c : d.checks) {
    ojson o;
    o["name"] = c.name;
    o["value"] = finite(c.value, "checks[].value");
    o["limit"] = finite(c.limit, "checks[].limit");
    o["passed"] = c.passed;
    o["code"] = c.code;
    o["message"] = c.message;
    checks.push_back(o);
  }
  j["checks"] = checks;
  j["auto_reason"] = d.auto_reason;
  if (d.time_offset) {
    const TimeOffsetDoc& t = *d.time_offset;
    ojson o;
    o["mode"] = t.mode;
    o["applied_s"] = finite(t.applied_s, "time_offset.applied_s");
    o["estimated"] = t.estimated;
    o["estimated_s"] = finite(t.estimated_s, "time_offset.estimated_s");
    o["stddev_s"] = finite(t.stddev_s, "time_offset.stddev_s");
    o["determined"] = t.determined;
    o["rows_dropped"] = t.rows_dropped;
    o["note"] = t.note;
    j["time_offset"] = o;
  }
  return j.dump(2) + "\n";
}

void write_params(const std::string& path, const ParamsDoc& doc) {
  const std::string text = params_to_json(doc);  // validate before touching the file
  write_file_atomically(path, text);
}

ParamsDoc params_from_json(const std::string& text, const std::string& file) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    // nlohmann reports a 1-based byte offset of the last character read.
    const std::size_t byte = e.byte == 0 ? 0 : std::min<std::size_t>(e.byte - 1, text.size());
    long line = 1, col = 1;
    for (std::size_t i = 0; i < byte; ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) {
        ++col;
      }
    }
    std::string detail = e.what();
    const std::size_t p = detail.find(": ", detail.find("column"));
    if (p != std::string::npos) detail = detail.substr(p + 2);
    if (text.find_first_not_of(" \t\r\n") == std::string::npos)
      throw InputError(file, 0, 0, "file is empty, expected a JSON calibration parameters object");
    throw InputError(file, line, col, "malformed JSON: " + detail);
  } catch (const json::exception& e) {
    // e.g. out_of_range.406 "number overflow parsing '1e999'": no position given.
    std::string detail = e.what();
    const std::size_t p = detail.find("] ");
    if (p != std::string::npos) detail = detail.substr(p + 2);
    throw InputError(file, 0, 0, "malformed JSON: " + detail);
  }
  const Reader r{file};
  if (!j.is_object()) r.fail("expected a JSON object with calibration parameters");

  ParamsDoc d;
  const json& fv = r.need(j, "format_version", "format_version");
  if (!fv.is_number_integer()) r.fail("key 'format_version' must be an integer");
  const long long v = fv.get<long long>();
  if (v < 1 || v > params_format_version)
    r.fail("format_version " + fv.dump() + " is not supported (this magcal reads 1 to " +
           std::to_string(params_format_version) + ")");
  d.format_version = static_cast<int>(v);
  if (j.contains("magcal_version")) d.magcal_version = r.string(j["magcal_version"], "magcal_version");

  d.fit = r.string(r.need(j, "fit", "fit"), "fit");
  FitKind kind{};
  if (!parse_fit_kind(d.fit.c_str(), kind))
    r.fail("key 'fit' must be one of bias, diagonal, affine, sphere, ellipsoid, got '" + d.fit + "'");
  d.unit = r.string(r.need(j, "unit", "unit"), "unit");
  if (d.unit != "uT") r.fail("key 'unit' must be \"uT\", got \"" + d.unit + "\"");
  d.bias_uT = r.vec3(r.need(j, "bias", "bias"), "bias");
  d.soft_iron = r.mat3(r.need(j, "soft_iron", "soft_iron"), "soft_iron");
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(d.soft_iron);
  const Eigen::Vector3d sv = svd.singularValues();
  // Also singular in practice: an inverse (the scale) that is not finite, as
  // for a subnormal soft_iron like 1e-310·I (|inverse entries| ≤ 1/sv[2]).
  if (!(sv[2] > 1e-9 * sv[0]) || !(sv[0] > 0.0) || !(1.0 / sv[2] < 1e300))
    r.fail("key 'soft_iron' is singular (singular values " + std::to_string(sv[0]) + ", " +
           std::to_string(sv[1]) + ", " + std::to_string(sv[2]) + "): it cannot be a calibration");
  if (j.contains("scale")) {
    d.scale = r.vec3(j["scale"], "scale");
    for (int i = 0; i < 3; ++i)
      if (!(std::abs((*d.scale)[i] * d.soft_iron(i, i) - 1.0) <= 1e-6))
        r.fail("key 'scale' disagrees with 'soft_iron': scale[" + std::to_string(i) +
               "] must be 1/soft_iron[" + std::to_string(i) + "][" + std::to_string(i) + "]");
  }
  if (j.contains("reference_field")) {
    const json& o = r.object(j["reference_field"], "reference_field");
    ReferenceFieldDoc f;
    const std::string p = "reference_field.";
    f.model = r.string(r.need(o, "model", p + "model"), p + "model");
    f.decimal_year = r.number(r.need(o, "decimal_year", p + "decimal_year"), p + "decimal_year");
    if (o.contains("date")) f.date = r.string(o["date"], p + "date");
    f.lat_deg = r.number(r.need(o, "lat_deg", p + "lat_deg"), p + "lat_deg");
    f.lon_deg = r.number(r.need(o, "lon_deg", p + "lon_deg"), p + "lon_deg");
    f.alt_m = r.number(r.need(o, "alt_m", p + "alt_m"), p + "alt_m");
    f.field_ned_uT = r.vec3(r.need(o, "field_ned_uT", p + "field_ned_uT"), p + "field_ned_uT");
    f.declination_deg = r.number(r.need(o, "declination_deg", p + "declination_deg"), p + "declination_deg");
    f.inclination_deg = r.number(r.need(o, "inclination_deg", p + "inclination_deg"), p + "inclination_deg");
    f.total_uT = r.number(r.need(o, "total_uT", p + "total_uT"), p + "total_uT");
    if (f.lat_deg < -90.0 || f.lat_deg > 90.0) r.fail("key 'reference_field.lat_deg' must be in [-90, 90]");
    d.reference_field = f;
  }
  if (j.contains("coverage")) {
    const json& o = r.object(j["coverage"], "coverage");
    CoverageDoc c;
    c.heading_span_deg = r.number(r.need(o, "heading_span_deg", "coverage.heading_span_deg"), "coverage.heading_span_deg");
    c.pitch_span_deg = r.number(r.need(o, "pitch_span_deg", "coverage.pitch_span_deg"), "coverage.pitch_span_deg");
    c.roll_span_deg = r.number(r.need(o, "roll_span_deg", "coverage.roll_span_deg"), "coverage.roll_span_deg");
    const json& s = r.need(o, "samples", "coverage.samples");
    if (!s.is_number_integer() || s.get<long long>() < 0)
      r.fail("key 'coverage.samples' must be a non-negative integer");
    c.samples = static_cast<long>(s.get<long long>());
    d.coverage = c;
  }
  if (j.contains("residual_rms_uT")) d.residual_rms_uT = r.vec3(j["residual_rms_uT"], "residual_rms_uT");
  if (j.contains("uncertainty")) {
    const json& o = r.object(j["uncertainty"], "uncertainty");
    UncertaintyDoc u;
    u.bias_std_uT = r.vec3(r.need(o, "bias_std_uT", "uncertainty.bias_std_uT"), "uncertainty.bias_std_uT");
    u.scale_std = r.vec3(r.need(o, "scale_std", "uncertainty.scale_std"), "uncertainty.scale_std");
    u.soft_iron_std = r.mat3(r.need(o, "soft_iron_std", "uncertainty.soft_iron_std"), "uncertainty.soft_iron_std");
    d.uncertainty = u;
  }
  if (j.contains("heading_std_deg")) d.heading_std_deg = r.number(j["heading_std_deg"], "heading_std_deg");
  if (j.contains("envelope")) {
    const json& o = r.object(j["envelope"], "envelope");
    EnvelopeDoc e;
    const auto numbers = [&](const char* key, std::vector<double>& out) {
      const std::string k = std::string("envelope.") + key;
      const json& a = r.need(o, key, k);
      if (!a.is_array()) r.fail("key '" + k + "' must be an array of numbers");
      for (const json& item : a) out.push_back(r.number(item, k));
    };
    numbers("tilt_deg", e.tilt_deg);
    numbers("heading_std_deg", e.heading_std_deg);
    if (e.tilt_deg.size() != e.heading_std_deg.size())
      r.fail("keys 'envelope.tilt_deg' and 'envelope.heading_std_deg' must have the same length");
    e.trusted_tilt_deg = r.number(r.need(o, "trusted_tilt_deg", "envelope.trusted_tilt_deg"), "envelope.trusted_tilt_deg");
    e.expected_heading_accuracy_deg =
        r.number(r.need(o, "expected_heading_accuracy_deg", "envelope.expected_heading_accuracy_deg"),
                 "envelope.expected_heading_accuracy_deg");
    d.envelope = e;
  }
  if (j.contains("local_field_offset_ned_uT"))
    d.local_field_offset_ned_uT = r.vec3(j["local_field_offset_ned_uT"], "local_field_offset_ned_uT");
  d.passed = r.boolean(r.need(j, "passed", "passed"), "passed");
  if (j.contains("checks")) {
    const json& a = j["checks"];
    if (!a.is_array()) r.fail("key 'checks' must be an array");
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string p = "checks[" + std::to_string(i) + "]";
      const json& o = r.object(a[i], p);
      CheckDoc c;
      c.name = r.string(r.need(o, "name", p + ".name"), p + ".name");
      c.value = r.number(r.need(o, "value", p + ".value"), p + ".value");
      c.limit = r.number(r.need(o, "limit", p + ".limit"), p + ".limit");
      c.passed = r.boolean(r.need(o, "passed", p + ".passed"), p + ".passed");
      c.code = r.string(r.need(o, "code", p + ".code"), p + ".code");
      c.message = r.string(r.need(o, "message", p + ".message"), p + ".message");
      d.checks.push_back(c);
    }
  }
  if (j.contains("auto_reason")) d.auto_reason = r.string(j["auto_reason"], "auto_reason");
  if (j.contains("time_offset")) {
    const json& o = r.object(j["time_offset"], "time_offset");
    TimeOffsetDoc t;
    const std::string p = "time_offset.";
    t.mode = r.string(r.need(o, "mode", p + "mode"), p + "mode");
    t.applied_s = r.number(r.need(o, "applied_s", p + "applied_s"), p + "applied_s");
    t.estimated = r.boolean(r.need(o, "estimated", p + "estimated"), p + "estimated");
    t.estimated_s = r.number(r.need(o, "estimated_s", p + "estimated_s"), p + "estimated_s");
    t.stddev_s = r.number(r.need(o, "stddev_s", p + "stddev_s"), p + "stddev_s");
    t.determined = r.boolean(r.need(o, "determined", p + "determined"), p + "determined");
    const json& rd = r.need(o, "rows_dropped", p + "rows_dropped");
    if (!rd.is_number_integer() || rd.get<long long>() < 0)
      r.fail("key 'time_offset.rows_dropped' must be a non-negative integer");
    t.rows_dropped = static_cast<long>(rd.get<long long>());
    if (o.contains("note")) t.note = r.string(o["note"], p + "note");
    d.time_offset = t;
  }
  return d;
}

void require_passed(const ParamsDoc& doc, const std::string& path, bool force) {
  if (doc.passed || force) return;
  std::string failed;
  for (const CheckDoc& c : doc.checks)
    if (!c.passed) failed += (failed.empty() ? "" : ", ") + c.name;
  throw InputError(path, 0, 0,
                   "this calibration failed its quality checks (\"passed\": false" +
                       (failed.empty() ? std::string() : "; failed: " + failed) +
                       "), so its headings cannot be trusted; recalibrate, or use --force to apply it anyway");
}

ParamsDoc read_params(const std::string& path) {
  constexpr std::uintmax_t max_bytes = std::uintmax_t(16) << 20;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path, 0, 0, "is a directory, expected a JSON parameters file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, 0, std::string("cannot open: ") + std::strerror(errno));
  std::string text;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes)
      throw InputError(path, 0, 0, "file is larger than 16 MiB: not a calibration parameters file");
  }
  if (in.bad()) throw InputError(path, 0, 0, "read error");
  return params_from_json(text, path);
}

}  // namespace magcal::cli
