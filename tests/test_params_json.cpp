// The params file of the library's json component (include/magcal/params_json.hpp).
#include "io_test_support.hpp"

#include <magcal/params_json.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>

using namespace magcal;
using magcal::test::slurp;
using magcal::test::source_dir;
using magcal::test::tmp_dir;
using magcal::test::write_tmp;

namespace {

ParamsDoc full_doc() {
  ParamsDoc d;
  d.fit = "diagonal";
  d.bias_uT = Eigen::Vector3d(12.5, -3.25, 40.0);
  d.soft_iron = Eigen::Vector3d(1.0 / 1.1, 1.0 / 0.95, 1.0 / 1.02).asDiagonal();
  d.scale = Eigen::Vector3d(1.1, 0.95, 1.02);
  ReferenceFieldDoc r;
  r.model = "WMM2025";
  r.decimal_year = 2026.4147;
  r.date = "2026-06-01";
  r.lat_deg = 51.08;
  r.lon_deg = -114.13;
  r.alt_m = 1100;
  r.field_ned_uT = Eigen::Vector3d(14.1, 3.9, 51.2);
  r.declination_deg = 13.9;
  r.inclination_deg = 73.4;
  r.total_uT = 53.25;
  d.reference_field = r;
  d.coverage = CoverageDoc{350.0, 12.5, 8.25, 1200};
  d.residual_rms_uT = Eigen::Vector3d(0.31, 0.29, 0.4);
  UncertaintyDoc u;
  u.bias_std_uT = Eigen::Vector3d(0.1, 0.12, 0.5);
  u.scale_std = Eigen::Vector3d(0.002, 0.003, 0.01);
  u.soft_iron_std.diagonal() = Eigen::Vector3d(0.0017, 0.0033, 0.0096);
  d.uncertainty = u;
  d.heading_std_deg = 0.8;
  EnvelopeDoc e;
  e.tilt_deg = {0, 20, 40, 60};
  e.heading_std_deg = {0.5, 0.8, 1.5, 2.5};
  e.trusted_tilt_deg = 40;
  e.expected_heading_accuracy_deg = 2.25;
  e.predicted_deviation_uT = 0.75;
  e.per_sample_heading_sigma_deg = 2.0;
  d.envelope = e;
  d.passed = true;
  d.checks.push_back(CheckDoc{"residual_rms", 0.33, 2.0, true, "ok", "residual 0.33 uT <= 2 uT"});
  d.checks.push_back(CheckDoc{"heading_span", 350, 180, true, "ok", "heading span 350 deg"});
  d.auto_reason = "pitch and roll span too small for affine";
  d.time_offset = TimeOffsetDoc{"auto", -0.027, true, -0.0272, 0.0004, true, 2, ""};
  d.reference_noise = ReferenceNoiseDoc{1.5, 0.49, "estimated", 0.49, true, false};
  return d;
}

/// The located message of the ParamsError that reading the text as file `name`
/// throws (with the scratch directory left out); "no error" if none.
std::string params_error(const std::string& name, const std::string& text) {
  const auto p = write_tmp(name, text);
  try {
    read_params(p);
  } catch (const ParamsError& e) {
    CHECK(e.kind() == ParamsError::Kind::invalid_input);
    CHECK(e.file() == p);
    std::string s = e.located();
    const std::string prefix = tmp_dir().string() + "/";
    if (s.compare(0, prefix.size(), prefix) == 0) s.erase(0, prefix.size());
    return s;
  }
  return "no error";
}

/// Replaces the value of one top-level key of a valid document.
std::string with(const std::string& key, const nlohmann::json& value) {
  auto j = nlohmann::json::parse(params_to_json(full_doc()));
  if (value.is_discarded()) j.erase(key);
  else j[key] = value;
  return j.dump();
}

// Structural check of a JSON value against the subset of JSON Schema that
// docs/params.schema.json uses: type, required, properties,
// additionalProperties=false, items (object or array form), minItems/maxItems, enum, const.
void check_schema(const nlohmann::json& s, const nlohmann::json& v, const std::string& path,
                  std::vector<std::string>& errors) {
  if (s.contains("type")) {
    const std::string t = s["type"];
    const bool ok = (t == "object" && v.is_object()) || (t == "array" && v.is_array()) ||
                    (t == "number" && v.is_number()) ||
                    (t == "integer" && v.is_number_integer()) || (t == "string" && v.is_string()) ||
                    (t == "boolean" && v.is_boolean());
    if (!ok) {
      errors.push_back(path + ": expected " + t);
      return;
    }
  }
  if (s.contains("enum")) {
    bool found = false;
    for (const auto& e : s["enum"]) found = found || e == v;
    if (!found) errors.push_back(path + ": not in enum");
  }
  if (s.contains("const") && s["const"] != v) errors.push_back(path + ": not the const");
  if (v.is_object()) {
    for (const auto& r : s.value("required", nlohmann::json::array()))
      if (!v.contains(r.get<std::string>())) errors.push_back(path + ": missing " + r.get<std::string>());
    const auto props = s.value("properties", nlohmann::json::object());
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (props.contains(it.key())) check_schema(props[it.key()], it.value(), path + "." + it.key(), errors);
      else if (s.value("additionalProperties", true) == false)
        errors.push_back(path + ": unexpected key " + it.key());
    }
  }
  if (v.is_array()) {
    if (s.contains("minItems") && v.size() < s["minItems"].get<std::size_t>()) errors.push_back(path + ": too few items");
    if (s.contains("maxItems") && v.size() > s["maxItems"].get<std::size_t>()) errors.push_back(path + ": too many items");
    if (s.contains("items"))
      for (std::size_t i = 0; i < v.size(); ++i)
        check_schema(s["items"], v[i], path + "[" + std::to_string(i) + "]", errors);
  }
}

}  // namespace

TEST_CASE("params: round trip", "[params]") {
  const std::string path = (tmp_dir() / "params_roundtrip.json").string();
  const ParamsDoc d = full_doc();
  write_params(path, d);
  const ParamsDoc r = read_params(path);
  CHECK(r.format_version == params_format_version);
  CHECK(r.magcal_version == MAGCAL_VERSION);
  CHECK(r.fit == d.fit);
  CHECK(r.unit == "uT");
  CHECK(r.bias_uT == d.bias_uT);  // 17 significant digits: exact
  CHECK(r.soft_iron == d.soft_iron);
  REQUIRE(r.scale);
  CHECK(*r.scale == *d.scale);
  REQUIRE(r.reference_field);
  CHECK(r.reference_field->model == "WMM2025");
  CHECK(r.reference_field->field_ned_uT == d.reference_field->field_ned_uT);
  CHECK(r.reference_field->date == "2026-06-01");
  CHECK(r.reference_field->total_uT == 53.25);
  REQUIRE(r.coverage);
  CHECK(r.coverage->samples == 1200);
  CHECK(r.coverage->roll_span_deg == 8.25);
  CHECK(*r.residual_rms_uT == *d.residual_rms_uT);
  REQUIRE(r.uncertainty);
  CHECK(r.uncertainty->soft_iron_std == d.uncertainty->soft_iron_std);
  CHECK(*r.heading_std_deg == 0.8);
  REQUIRE(r.envelope);
  CHECK(r.envelope->heading_std_deg == d.envelope->heading_std_deg);
  CHECK(r.envelope->trusted_tilt_deg == 40);
  CHECK(r.envelope->predicted_deviation_uT == 0.75);
  CHECK(r.envelope->per_sample_heading_sigma_deg == 2.0);
  CHECK(r.passed);
  REQUIRE(r.checks.size() == 2);
  CHECK(r.checks[1].name == "heading_span");
  CHECK(r.checks[0].message == "residual 0.33 uT <= 2 uT");
  CHECK(r.auto_reason == d.auto_reason);
  REQUIRE(r.reference_noise);
  CHECK(r.reference_noise->heading_sigma_deg == 1.5);
  CHECK(r.reference_noise->tilt_sigma_deg == 0.49);
  CHECK(r.reference_noise->tilt_source == "estimated");
  CHECK(r.reference_noise->tilt_estimate_significant);
  CHECK_FALSE(r.reference_noise->tilt_refit_unstable);
  // Writing what was read gives the same bytes.
  CHECK(params_to_json(r) == slurp(path));
}

TEST_CASE("params: a minimal hand-made file", "[params]") {
  const ParamsDoc r = params_from_json(
      R"({"format_version": 1, "fit": "affine", "unit": "uT", "bias": [1, 2, 3],
          "soft_iron": [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]], "passed": false, "future_key": 7})",
      "min.json");
  CHECK(r.fit == "affine");
  CHECK(r.soft_iron(0, 1) == 0.1);
  CHECK_FALSE(r.scale);
  CHECK_FALSE(r.reference_field);
  CHECK(r.checks.empty());
  // An envelope written before predicted_deviation_uT existed reads it as 0.
  const ParamsDoc old_env = params_from_json(
      R"({"format_version": 1, "fit": "affine", "unit": "uT", "bias": [1, 2, 3],
          "soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "passed": true,
          "envelope": {"tilt_deg": [0], "heading_std_deg": [0.4], "trusted_tilt_deg": 0,
                       "expected_heading_accuracy_deg": 1.9}})",
      "old.json");
  REQUIRE(old_env.envelope);
  CHECK(old_env.envelope->predicted_deviation_uT == 0);
  CHECK(old_env.envelope->per_sample_heading_sigma_deg == -1);  // absent: no expected σ per row
  CHECK(old_env.envelope->expected_sigma_at(10) == -1);
}

TEST_CASE("params: written file matches docs/params.schema.json", "[params]") {
  const auto schema = nlohmann::json::parse(slurp((source_dir() / "docs" / "params.schema.json").string()));
  std::vector<std::string> errors;
  check_schema(schema, nlohmann::json::parse(params_to_json(full_doc())), "$", errors);
  CHECK(errors == std::vector<std::string>{});
  ParamsDoc minimal;
  minimal.fit = "bias";
  check_schema(schema, nlohmann::json::parse(params_to_json(minimal)), "$", errors);
  CHECK(errors == std::vector<std::string>{});
  // The check itself can fail.
  auto bad = nlohmann::json::parse(params_to_json(full_doc()));
  bad["soft_iron"] = {1, 2};
  bad["surprise"] = 1;
  check_schema(schema, bad, "$", errors);
  CHECK(errors.size() >= 2);
}

TEST_CASE("params: malformed JSON reports line and column", "[params]") {
  CHECK(params_error("params_syntax.json", "{\n  \"fit\": \"diagonal\",\n  \"bias\": [1, 2,, 3]\n}\n") ==
        "params_syntax.json:3:17: malformed JSON: syntax error while parsing value - unexpected "
        "','; expected '[', '{', or a literal");
  CHECK(params_error("params_truncated.json", "{\n  \"fit\": \"diag") ==
        "params_truncated.json:2:15: malformed JSON: syntax error while parsing value - invalid "
        "string: missing closing quote; last read: '\"diag'");
  CHECK(params_error("params_empty.json", "\n") ==
        "params_empty.json: file is empty, expected a JSON calibration parameters object");
  CHECK(params_error("params_array.json", "[1, 2]") ==
        "params_array.json: expected a JSON object with calibration parameters");
}

TEST_CASE("params: missing and ill-typed keys name the key", "[params]") {
  const nlohmann::json erase = nlohmann::json(nlohmann::json::value_t::discarded);
  CHECK(params_error("params_no_bias.json", with("bias", erase)) ==
        "params_no_bias.json: missing key 'bias'");
  CHECK(params_error("params_si_shape.json", with("soft_iron", {{1, 0, 0}, {0, 1}})) ==
        "params_si_shape.json: key 'soft_iron' must be a 3×3 array of numbers");
  CHECK(params_error("params_si_string.json", with("soft_iron", "identity")) ==
        "params_si_string.json: key 'soft_iron' must be a 3×3 array of numbers");
  CHECK(params_error("params_bias_null.json", with("bias", {1, nullptr, 3})) ==
        "params_bias_null.json: key 'bias' must be an array of 3 numbers");
  CHECK(params_error("params_fit.json", with("fit", "magic")) ==
        "params_fit.json: key 'fit' must be one of bias, diagonal, affine, sphere, ellipsoid, got "
        "'magic'");
  CHECK(params_error("params_unit.json", with("unit", "nT")) ==
        "params_unit.json: key 'unit' must be \"uT\", got \"nT\"");
  CHECK(params_error("params_version.json", with("format_version", 2)) ==
        "params_version.json: format_version 2 is not supported (this magcal reads 1 to 1)");
  CHECK(params_error("params_passed.json", with("passed", "yes")) ==
        "params_passed.json: key 'passed' must be true or false");
  auto j = nlohmann::json::parse(params_to_json(full_doc()));
  j["checks"][1].erase("limit");
  CHECK(params_error("params_check.json", j.dump()) ==
        "params_check.json: missing key 'checks[1].limit'");
  j = nlohmann::json::parse(params_to_json(full_doc()));
  j["reference_field"]["field_ned_uT"] = {1, 2};
  CHECK(params_error("params_ref.json", j.dump()) ==
        "params_ref.json: key 'reference_field.field_ned_uT' must be an array of 3 numbers");
  j = nlohmann::json::parse(params_to_json(full_doc()));
  j["reference_noise"]["tilt_source"] = "guessed";
  CHECK(params_error("params_tilt_source.json", j.dump()) ==
        "params_tilt_source.json: key 'reference_noise.tilt_source' must be \"stated\", \"estimated\" or "
        "\"none\", got \"guessed\"");
  j = nlohmann::json::parse(params_to_json(full_doc()));
  j["envelope"]["per_sample_heading_sigma_deg"] = -1;
  CHECK(params_error("params_per_sample.json", j.dump()) ==
        "params_per_sample.json: key 'envelope.per_sample_heading_sigma_deg' must be >= 0");
  j = nlohmann::json::parse(params_to_json(full_doc()));
  j["reference_noise"]["tilt_sigma_deg"] = -0.5;
  CHECK(params_error("params_tilt_sigma.json", j.dump()) ==
        "params_tilt_sigma.json: keys 'reference_noise.heading_sigma_deg' and 'reference_noise.tilt_sigma_deg' "
        "must be >= 0");
}

TEST_CASE("params: non-finite numbers, singular soft iron, inconsistent scale", "[params]") {
  CHECK(params_error("params_nan.json", with("heading_std_deg", "NaN")) ==
        "params_nan.json: key 'heading_std_deg' must be a number");
  CHECK(params_error("params_huge.json",
                     "{\"format_version\":1,\"fit\":\"bias\",\"unit\":\"uT\",\"bias\":[1e999,0,0],"
                     "\"soft_iron\":[[1,0,0],[0,1,0],[0,0,1]],\"passed\":true}")
            == "params_huge.json: malformed JSON: number overflow parsing '1e999'");
  CHECK(params_error("params_singular.json", with("soft_iron", {{1, 2, 3}, {2, 4, 6}, {0, 0, 1}})) ==
        "params_singular.json: key 'soft_iron' is singular (singular values 8.405125, 0.594875, "
        "0.000000): it cannot be a calibration");
  CHECK(params_error("params_scale.json", with("scale", {2, 1, 1})) ==
        "params_scale.json: key 'scale' disagrees with 'soft_iron': scale[0] must be "
        "1/soft_iron[0][0]");
  ParamsDoc d = full_doc();
  d.bias_uT.y() = std::numeric_limits<double>::quiet_NaN();
  try {
    params_to_json(d);
    FAIL("NaN written");
  } catch (const ParamsError& e) {
    CHECK(std::string(e.what()) == "refusing to write params: key 'bias' is not finite");
    CHECK(e.kind() == ParamsError::Kind::not_finite);
  }
}

TEST_CASE("params: a failed write leaves the old file", "[params]") {
  const std::string path = write_tmp("params_keep.json", "old");
  ParamsDoc d = full_doc();
  d.soft_iron(1, 1) = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(write_params(path, d), ParamsError);
  CHECK(slurp(path) == "old");
  // A destination that cannot be written: write_failed, and no temporary file left.
  d = full_doc();
  const std::string missing = (tmp_dir() / "no_such_dir" / "params.json").string();
  try {
    write_params(missing, d);
    FAIL("wrote into a missing directory");
  } catch (const ParamsError& e) {
    CHECK(e.kind() == ParamsError::Kind::write_failed);
    CHECK(std::string(e.what()).rfind("cannot write " + missing + ": ", 0) == 0);
  }
  write_params(path, d);
  CHECK(read_params(path).bias_uT == d.bias_uT);
  for (const auto& f : std::filesystem::directory_iterator(tmp_dir()))
    CHECK(f.path().filename().string().find("params_keep.json.magcal-tmp") == std::string::npos);
}

TEST_CASE("params: calibration in and out", "[params]") {
  magcal::Calibration<double> c;
  c.fit = magcal::FitKind::diagonal;
  c.soft_iron = Eigen::Vector3d(0.5, 2.0, 1.25).asDiagonal();
  c.bias_uT = Eigen::Vector3d(1, -2, 3);
  ParamsDoc d;
  set_calibration(d, c);
  CHECK(d.fit == "diagonal");
  REQUIRE(d.scale);
  CHECK(*d.scale == Eigen::Vector3d(2.0, 0.5, 0.8));
  const ParamsDoc r = params_from_json(params_to_json(d), "cal.json");
  const magcal::Calibration<double> back = calibration_of(r);
  CHECK(back.fit == magcal::FitKind::diagonal);
  CHECK(back.soft_iron == c.soft_iron);
  CHECK(back.bias_uT == c.bias_uT);
  c.fit = magcal::FitKind::affine;
  set_calibration(d, c);
  CHECK_FALSE(d.scale);
}

TEST_CASE("params: a subnormal soft iron and a huge format_version (found by fuzzing)", "[params]") {
  // Regression: 1e-310·I passed the relative singularity test but its inverse
  // (the scale) is infinite.
  CHECK(params_error("params_subnormal.json",
                     with("soft_iron", {{1e-310, 0, 0}, {0, 1e-310, 0}, {0, 0, 1e-310}})) ==
        "params_subnormal.json: key 'soft_iron' is singular (singular values 0.000000, 0.000000, "
        "0.000000): it cannot be a calibration");
  // Regression: 2^64 − 1 was reported as format_version -1.
  auto j = nlohmann::json::parse(params_to_json(full_doc()));
  j["format_version"] = std::uint64_t(18446744073709551615u);
  CHECK(params_error("params_version_huge.json", j.dump()) ==
        "params_version_huge.json: format_version 18446744073709551615 is not supported (this "
        "magcal reads 1 to 1)");
}

TEST_CASE("params: the envelope's heading sigma at a tilt", "[params]") {
  EnvelopeDoc e;
  CHECK(e.heading_sigma_at(10) == 0);  // no rings
  e.tilt_deg = {0, 20, 40, 60};
  e.heading_std_deg = {0.5, 0.8, 1.5, 2.5};
  e.per_sample_heading_sigma_deg = 2.0;
  CHECK(e.heading_sigma_at(0) == 0.5);
  CHECK(e.heading_sigma_at(-5) == 0.5);
  CHECK(e.heading_sigma_at(10) == Approx(0.65));  // linear between the rings
  CHECK(e.heading_sigma_at(40) == Approx(1.5));
  CHECK(e.heading_sigma_at(50) == Approx(2.0));
  CHECK(e.heading_sigma_at(90) == Approx(4.0));  // beyond the envelope: the last segment's slope
  CHECK(e.expected_sigma_at(50) == Approx(std::hypot(2.0, 2.0)));
  e.heading_std_deg = {0.5, 0.8, 1.5, 1.2};  // a last ring below the one before: not extrapolated downwards
  CHECK(e.heading_sigma_at(80) == Approx(1.2));
  e.tilt_deg = {0};
  e.heading_std_deg = {0.7};
  CHECK(e.heading_sigma_at(30) == 0.7);
}
