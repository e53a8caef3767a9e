#pragma once
/// @file params_json.hpp
/// @brief The calibration parameters file (params.json) that `magcal calibrate`
/// writes and `heading` and `monitor` read: reading with validation, writing.
///
/// The optional JSON component of magcal: CMake target magcal::json
/// (`find_package(magcal CONFIG REQUIRED COMPONENTS json)`), which adds the
/// nlohmann_json (≥ 3.11) dependency. The umbrella header magcal.hpp does not
/// include it: the core stays free of JSON.
///
/// The layout is docs/params.schema.json (format_version 1). A calibrated reading
/// is soft_iron · (raw_uT − bias) in the body frame (frames.hpp), µT.
///
/// Errors: like the reference-field wrapper (and unlike the core math), this I/O
/// header throws, and only one type: ParamsError, which carries the file, the
/// 1-based line and column where known (malformed JSON) and a kind that tells a
/// bad input file from a failed write and from a document holding a NaN.
///
/// Example:
/// @code
/// const magcal::ParamsDoc doc = magcal::read_params("params.json");  // throws ParamsError
/// const magcal::Calibration<double> cal = magcal::calibration_of(doc);
/// const Eigen::Vector3d h_body_uT = cal.apply(raw_uT);
/// @endcode

#include "magcal/calibration.hpp"
#include "magcal/quality.hpp"
#include "magcal/small_dense.hpp"
#include "magcal/version.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace magcal {

/// The one exception type of params_json.hpp.
class ParamsError : public std::runtime_error {
 public:
  /// What went wrong.
  enum class Kind {
    invalid_input,  ///< the file or text is not a valid params document (malformed JSON, a bad key, unreadable)
    not_finite,     ///< refusing to write a document that holds a NaN or Inf (a bug upstream)
    write_failed,   ///< the file could not be written (the destination is left as it was)
  };
  /// @param kind what went wrong
  /// @param file the file concerned (may be empty: text without a name, a document being written)
  /// @param line 1-based line of the error, 0 when not applicable
  /// @param column 1-based column (in characters), 0 when not applicable
  /// @param what the message, without the location
  ParamsError(Kind kind, std::string file, long line, long column, const std::string& what)
      : std::runtime_error(what), kind_(kind), file_(std::move(file)), line_(line), column_(column) {}
  Kind kind() const { return kind_; }                ///< what went wrong
  const std::string& file() const { return file_; }  ///< the file concerned (may be empty)
  long line() const { return line_; }                ///< 1-based line, 0 if not applicable
  long column() const { return column_; }            ///< 1-based column, 0 if not applicable
  /// "FILE:LINE:COLUMN: what", leaving out the parts that are empty or 0.
  std::string located() const {
    std::string s = file_;
    if (line_ > 0) s += ":" + std::to_string(line_);
    if (line_ > 0 && column_ > 0) s += ":" + std::to_string(column_);
    return (s.empty() ? std::string() : s + ": ") + what();
  }

 private:
  Kind kind_;
  std::string file_;
  long line_;
  long column_;
};

/// Version of the params file layout written by this magcal; read_params()
/// accepts files with format_version 1..params_format_version.
constexpr int params_format_version = 1;

/// The reference (model) field the calibration was computed against.
struct ReferenceFieldDoc {
  std::string model;        ///< e.g. "WMM2025"
  double decimal_year{0};   ///< date used (decimal year)
  std::string date;         ///< the date as given (ISO), may be empty
  double lat_deg{0};        ///< WGS84 latitude (deg)
  double lon_deg{0};        ///< longitude (deg)
  double alt_m{0};          ///< height above the ellipsoid (m)
  Eigen::Vector3d field_ned_uT{Eigen::Vector3d::Zero()};  ///< [hN, hE, hD] (µT)
  double declination_deg{0};  ///< model declination (deg, east positive)
  double inclination_deg{0};  ///< model inclination (deg, down positive)
  double total_uT{0};         ///< model total intensity (µT)
};

/// How much of the attitude space the log covered.
struct CoverageDoc {
  double heading_span_deg{0};  ///< span of the reference heading (deg)
  double pitch_span_deg{0};    ///< span of the pitch (deg)
  double roll_span_deg{0};     ///< span of the roll (deg)
  long samples{0};             ///< samples the coverage was measured on
};

/// Standard deviations of the fitted parameters (0 for parameters the fit holds fixed).
struct UncertaintyDoc {
  Eigen::Vector3d bias_std_uT{Eigen::Vector3d::Zero()};   ///< of the bias (µT)
  Eigen::Vector3d scale_std{Eigen::Vector3d::Zero()};      ///< of γ (dimensionless)
  Eigen::Matrix3d soft_iron_std{Eigen::Matrix3d::Zero()};  ///< element-wise (dimensionless)
};

/// Where the calibration can be trusted: the predicted heading σ of the
/// calibration itself on each tilt ring of the envelope of use, and the expected
/// per-sample heading accuracy in use.
struct EnvelopeDoc {
  std::vector<double> tilt_deg;         ///< ring tilts (deg), ascending from 0
  std::vector<double> heading_std_deg;  ///< calibration-only heading σ on each ring (deg, 1σ)
  double trusted_tilt_deg{-1};          ///< largest ring tilt up to which every ring's σ is within the limit (deg); -1: not even level
  /// Expected per-sample heading error in use (deg, 1σ): the calibration's σ up to
  /// the hand-held tilt (±20°) combined with the per-sample noise of the
  /// calibration data (reference and field, quality.hpp heading_budget()).
  double expected_heading_accuracy_deg{0};
  /// RMS deviation (µT, 1σ) of the calibrated field from its local field that the
  /// calibration's own uncertainty predicts in use (FitResult::predicted_deviation_sigma_uT);
  /// optional in the file (0 when absent: files written before it existed).
  double predicted_deviation_uT{0};
  /// The per-sample part of the expected accuracy (deg, 1σ: reference, field, timing
  /// and site terms of the calibration data, quality.hpp HeadingBudget::rms_deg());
  /// optional in the file (-1 when absent: files written before it existed).
  double per_sample_heading_sigma_deg{-1};

  /// The calibration's own heading σ (deg, 1σ) at a device tilt `tilt` (deg from
  /// level): linear between the rings; beyond the last ring (outside the envelope)
  /// extrapolated linearly from the last two, never below the last; 0 without rings.
  double heading_sigma_at(double tilt) const {
    const std::size_t n = std::min(tilt_deg.size(), heading_std_deg.size());
    if (n == 0) return 0.0;
    if (n == 1 || !(tilt > tilt_deg[0])) return heading_std_deg[0];
    std::size_t i = 1;
    while (i + 1 < n && tilt > tilt_deg[i]) ++i;  // the segment [i-1, i], or the last one beyond it
    const double a = tilt_deg[i - 1], b = tilt_deg[i];
    const double w = b > a ? (tilt - a) / (b - a) : 1.0;
    const double v = heading_std_deg[i - 1] + w * (heading_std_deg[i] - heading_std_deg[i - 1]);
    return tilt > b ? std::max(v, heading_std_deg[i]) : v;
  }
  /// The expected per-sample heading error (deg, 1σ) at a device tilt: the
  /// calibration's σ there (heading_sigma_at()) with the per-sample terms; -1 when
  /// the file does not hold them (per_sample_heading_sigma_deg absent).
  double expected_sigma_at(double tilt) const {
    return per_sample_heading_sigma_deg < 0 ? -1.0 : std::hypot(heading_sigma_at(tilt), per_sample_heading_sigma_deg);
  }
};

/// The magnetometer-to-reference time offset (include/magcal/time_offset.hpp: a
/// reading stamped t reflects the attitude at t + offset; negative = lag).
struct TimeOffsetDoc {
  std::string mode{"estimate"};  ///< estimate (report only), auto, or given (--time-offset)
  double applied_s{0};     ///< offset applied when pairing readings with the attitude (s)
  bool estimated{false};   ///< an estimate exists (estimated_s, stddev_s valid)
  double estimated_s{0};   ///< offset of the log as recorded: applied_s + the offset left after it (s)
  double stddev_s{0};      ///< its standard error (s), 0 when not available
  bool determined{false};  ///< the estimate is precise enough to apply
  long rows_dropped{0};    ///< rows dropped by the re-pairing (no bracketing attitude)
  std::string note;        ///< why not determined or not applied (empty otherwise)
};

/// The noise of the reference attitude that the fit assumed (CalibrationPrior;
/// calibrate.hpp solve_and_judge()).
struct ReferenceNoiseDoc {
  double heading_sigma_deg{0};  ///< stated reference heading σ (deg, 1σ; --reference-heading-sigma)
  double tilt_sigma_deg{0};     ///< reference pitch/roll σ the fit corrected for (deg, 1σ; 0: none)
  /// Where tilt_sigma_deg comes from: "stated" (--reference-tilt-sigma DEG), "estimated"
  /// (from the residuals, significant, refitted) or "none" (nothing corrected for).
  std::string tilt_source{"none"};
  /// The residuals' tilt-noise estimate (deg, 1σ; quality.hpp estimate_reference_tilt());
  /// 0 when it was not computed (a stated σ, --reference-tilt-sigma 0, no prior).
  double tilt_estimate_deg{0};
  bool tilt_estimate_significant{false};  ///< the estimate cleared its significance gate
  /// The refit with a significant estimate was refused (its residual grew beyond the
  /// noise's share): the first fit was kept and tilt_source is "none".
  bool tilt_refit_unstable{false};
};

/// One quality check's outcome.
struct CheckDoc {
  std::string name;     ///< e.g. "residual_rms"
  double value{0};      ///< measured value (unit in `message`/docs)
  double limit{0};      ///< threshold it was compared with
  bool passed{false};   ///< the check passed
  std::string code;     ///< stable machine code, e.g. "ok", "insufficient_coverage"
  std::string message;  ///< human-readable
};

/// Everything `magcal calibrate` writes. Optional sections are left out of the
/// file when absent (a hand-made file may hold only fit, bias and soft_iron).
/// Calibrated reading (µT, body frame) = soft_iron · (raw_uT − bias_uT).
struct ParamsDoc {
  int format_version{params_format_version};  ///< layout version (1)
  std::string magcal_version;   ///< of the writer; params_to_json() writes MAGCAL_VERSION if empty
  std::string fit;              ///< FitKind name (calibration.hpp): bias, diagonal, affine, sphere, ellipsoid
  std::string unit{"uT"};       ///< unit of bias and residuals; always "uT"
  Eigen::Vector3d bias_uT{Eigen::Vector3d::Zero()};             ///< hard iron b (µT)
  Eigen::Matrix3d soft_iron{Eigen::Matrix3d::Identity()};       ///< dimensionless, invertible
  /// Per-axis scale γ = 1/soft_iron(i,i); written for bias and diagonal fits only.
  std::optional<Eigen::Vector3d> scale;
  std::optional<ReferenceFieldDoc> reference_field;  ///< the model field of the calibration
  std::optional<CoverageDoc> coverage;               ///< the attitude coverage of the calibration data
  std::optional<Eigen::Vector3d> residual_rms_uT;  ///< per axis (µT)
  std::optional<UncertaintyDoc> uncertainty;       ///< parameter standard deviations (reference-aided fits)
  /// Predicted heading uncertainty of the calibration itself (deg, 1σ) over the
  /// envelope of use (tilts up to 60°); per tilt in envelope.
  std::optional<double> heading_std_deg;
  std::optional<EnvelopeDoc> envelope;             ///< heading σ per tilt ring
  /// The fit's local field minus the model field (µT, NED), when it was estimated.
  std::optional<Eigen::Vector3d> local_field_offset_ned_uT;
  bool passed{false};                              ///< all quality checks passed
  std::vector<CheckDoc> checks;                    ///< every quality check, in order
  std::string auto_reason;  ///< why --fit auto chose `fit` (empty otherwise)
  std::optional<TimeOffsetDoc> time_offset;  ///< the time offset (calibrate --time-offset)
  std::optional<ReferenceNoiseDoc> reference_noise;  ///< the reference noise the fit assumed
};

/// The calibration held by a (validated) document: fit, soft_iron, bias_uT.
/// Precondition: doc.fit is a valid FitKind name (read_params guarantees it);
/// an unknown name gives FitKind::affine, the most general model.
inline Calibration<double> calibration_of(const ParamsDoc& doc) {
  Calibration<double> c;
  if (!parse_fit_kind(doc.fit.c_str(), c.fit)) c.fit = FitKind::affine;
  c.soft_iron = doc.soft_iron;
  c.bias_uT = doc.bias_uT;
  return c;
}

/// Stores a calibration into a document: fit, bias_uT, soft_iron, and scale
/// (1/diagonal) for bias and diagonal fits, none otherwise.
/// @param doc the document to change (its other fields are kept)
/// @param cal the calibration (bias in µT)
inline void set_calibration(ParamsDoc& doc, const Calibration<double>& cal) {
  doc.fit = to_string(cal.fit);
  doc.bias_uT = cal.bias_uT;
  doc.soft_iron = cal.soft_iron;
  if (cal.fit == FitKind::bias || cal.fit == FitKind::diagonal) doc.scale = cal.scale();
  else doc.scale.reset();
}

/// A check as the params file holds it: name, value, limit, passed, code ("ok"
/// when passed, else the check's reason code) and message.
inline CheckDoc check_doc_of(const QualityCheck& c) {
  CheckDoc d;
  d.name = c.name;
  d.value = c.value;
  d.limit = c.limit;
  d.passed = c.passed;
  d.code = c.passed ? "ok" : c.code();
  d.message = c.message;
  return d;
}

template <class Scalar> struct CalibrationVerdict;  // calibrate.hpp (included by the caller)

/// The params document of a batch verdict (calibrate.hpp), as `magcal calibrate`
/// writes it: the calibration, `field` (the model field of the calibration data),
/// the coverage, residual RMS, parameter σ, heading σ and envelope (the expected
/// accuracy from the verdict's heading budget), the local-field offset when it was
/// estimated, the reference noise the fit assumed, the auto choice's reason,
/// passed and every check. Left to the
/// caller: magcal_version (params_to_json fills it) and time_offset.
/// @param v the verdict (CalibrationVerdict<double>; include magcal/calibrate.hpp)
/// @param field the reference field section
template <class Scalar> ParamsDoc params_doc_of(const CalibrationVerdict<Scalar>& v, const ReferenceFieldDoc& field) {
  const auto& r = v.fit;
  ParamsDoc doc;
  const Calibration<double> cal = r.calibration.template cast<double>();
  set_calibration(doc, cal);
  doc.reference_field = field;
  doc.coverage = CoverageDoc{double(r.coverage.heading_span_deg), double(r.coverage.pitch_span_deg),
                             double(r.coverage.roll_span_deg), static_cast<long>(r.coverage.n_samples)};
  doc.residual_rms_uT = r.residual_rms_uT.template cast<double>();
  if (r.has_covariance) {
    UncertaintyDoc u;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) u.soft_iron_std(i, j) = double(r.stddev(3 * i + j));
      u.bias_std_uT(i) = double(r.stddev(9 + i));
      const double a = cal.soft_iron(i, i);
      u.scale_std(i) = a != 0.0 ? double(r.stddev(4 * i)) / (a * a) : 0.0;  // γ = 1/A, σγ = σA/A²
    }
    doc.uncertainty = u;
    doc.heading_std_deg = double(r.predicted_heading_sigma_deg);
    EnvelopeDoc e;
    e.tilt_deg = v.envelope.tilt_deg;
    for (const auto& s : r.heading_sigma_by_ring_deg) e.heading_std_deg.push_back(double(s));
    e.trusted_tilt_deg = v.envelope.trusted_tilt_deg;
    e.expected_heading_accuracy_deg = v.expected_heading_accuracy_deg();
    e.predicted_deviation_uT = double(r.predicted_deviation_sigma_uT);
    e.per_sample_heading_sigma_deg = v.budget.rms_deg();
    doc.envelope = e;
  }
  if (r.local_field_estimated)
    doc.local_field_offset_ned_uT = r.local_field_offset_ned_uT.template cast<double>();
  ReferenceNoiseDoc n;
  n.heading_sigma_deg = v.budget.reference_sigma_deg;
  n.tilt_sigma_deg = v.reference_tilt_sigma_deg;
  n.tilt_source = v.reference_tilt_estimated ? "estimated" : v.reference_tilt_sigma_deg > 0 ? "stated" : "none";
  n.tilt_estimate_deg = v.reference_tilt.sigma_deg;
  n.tilt_estimate_significant = v.reference_tilt.significant;
  n.tilt_refit_unstable = v.reference_tilt_unstable;
  doc.reference_noise = n;
  doc.auto_reason = r.auto_reason;
  doc.passed = v.passed();
  for (const QualityCheck& c : v.checks().checks) doc.checks.push_back(check_doc_of(c));
  return doc;
}

namespace detail {

using params_ojson = nlohmann::ordered_json;
using params_json = nlohmann::json;

inline double params_finite(double v, const char* key) {
  if (!std::isfinite(v))
    throw ParamsError(ParamsError::Kind::not_finite, "", 0, 0,
                      std::string("refusing to write params: key '") + key + "' is not finite");
  return v;
}

inline params_ojson params_vec(const Eigen::Vector3d& v, const char* key) {
  return params_ojson::array({params_finite(v.x(), key), params_finite(v.y(), key), params_finite(v.z(), key)});
}

inline params_ojson params_mat(const Eigen::Matrix3d& m, const char* key) {
  params_ojson a = params_ojson::array();
  for (int i = 0; i < 3; ++i) a.push_back(params_vec(m.row(i).transpose(), key));
  return a;
}

/// The checks of a key's type and range; every failure names the key path.
struct ParamsReader {
  const std::string& file;
  [[noreturn]] void fail(const std::string& what) const {
    throw ParamsError(ParamsError::Kind::invalid_input, file, 0, 0, what);
  }
  const params_json& need(const params_json& obj, const std::string& key, const std::string& path) const {
    const auto it = obj.find(key);
    if (it == obj.end()) fail("missing key '" + path + "'");
    return *it;
  }
  /// The required key `key` of `obj` as a number, string, boolean, 3-vector or
  /// 3×3 matrix; errors name it `prefix + key`.
  double need_number(const params_json& obj, const std::string& key, const std::string& prefix) const {
    return number(need(obj, key, prefix + key), prefix + key);
  }
  std::string need_string(const params_json& obj, const std::string& key, const std::string& prefix) const {
    return string(need(obj, key, prefix + key), prefix + key);
  }
  bool need_boolean(const params_json& obj, const std::string& key, const std::string& prefix) const {
    return boolean(need(obj, key, prefix + key), prefix + key);
  }
  Eigen::Vector3d need_vec3(const params_json& obj, const std::string& key, const std::string& prefix) const {
    return vec3(need(obj, key, prefix + key), prefix + key);
  }
  Eigen::Matrix3d need_mat3(const params_json& obj, const std::string& key, const std::string& prefix) const {
    return mat3(need(obj, key, prefix + key), prefix + key);
  }
  double number(const params_json& v, const std::string& path) const {
    if (!v.is_number()) fail("key '" + path + "' must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail("key '" + path + "' must be a finite number");
    return d;
  }
  std::string string(const params_json& v, const std::string& path) const {
    if (!v.is_string()) fail("key '" + path + "' must be a string");
    return v.get<std::string>();
  }
  bool boolean(const params_json& v, const std::string& path) const {
    if (!v.is_boolean()) fail("key '" + path + "' must be true or false");
    return v.get<bool>();
  }
  Eigen::Vector3d vec3(const params_json& v, const std::string& path) const {
    if (!v.is_array() || v.size() != 3) fail("key '" + path + "' must be an array of 3 numbers");
    Eigen::Vector3d out;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number()) fail("key '" + path + "' must be an array of 3 numbers");
      out[i] = number(v[i], path + "[" + std::to_string(i) + "]");
    }
    return out;
  }
  Eigen::Matrix3d mat3(const params_json& v, const std::string& path) const {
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
  const params_json& object(const params_json& v, const std::string& path) const {
    if (!v.is_object()) fail("key '" + path + "' must be an object");
    return v;
  }
  long count(const params_json& v, const std::string& path) const {
    if (!v.is_number_integer() || v.get<long long>() < 0) fail("key '" + path + "' must be a non-negative integer");
    return static_cast<long>(v.get<long long>());
  }
};

}  // namespace detail

/// The document as a JSON object, keys in the order of docs/params.schema.json
/// (for embedding, e.g. in `magcal monitor`'s event lines). An empty
/// magcal_version is written as this library's MAGCAL_VERSION.
/// @throws ParamsError(Kind::not_finite, "refusing to write params: key 'K' is not finite")
///   if any number is NaN/Inf (a bug upstream: a result must never hold NaN).
inline nlohmann::ordered_json params_to_json_object(const ParamsDoc& d) {
  using detail::params_finite;
  using detail::params_mat;
  using detail::params_vec;
  nlohmann::ordered_json j;
  j["format_version"] = d.format_version;
  j["magcal_version"] = d.magcal_version.empty() ? std::string(MAGCAL_VERSION) : d.magcal_version;
  j["fit"] = d.fit;
  j["unit"] = d.unit;
  j["bias"] = params_vec(d.bias_uT, "bias");
  if (d.scale) j["scale"] = params_vec(*d.scale, "scale");
  j["soft_iron"] = params_mat(d.soft_iron, "soft_iron");
  if (d.reference_field) {
    const ReferenceFieldDoc& r = *d.reference_field;
    nlohmann::ordered_json o;
    o["model"] = r.model;
    o["decimal_year"] = params_finite(r.decimal_year, "reference_field.decimal_year");
    o["date"] = r.date;
    o["lat_deg"] = params_finite(r.lat_deg, "reference_field.lat_deg");
    o["lon_deg"] = params_finite(r.lon_deg, "reference_field.lon_deg");
    o["alt_m"] = params_finite(r.alt_m, "reference_field.alt_m");
    o["field_ned_uT"] = params_vec(r.field_ned_uT, "reference_field.field_ned_uT");
    o["declination_deg"] = params_finite(r.declination_deg, "reference_field.declination_deg");
    o["inclination_deg"] = params_finite(r.inclination_deg, "reference_field.inclination_deg");
    o["total_uT"] = params_finite(r.total_uT, "reference_field.total_uT");
    j["reference_field"] = o;
  }
  if (d.coverage) {
    nlohmann::ordered_json o;
    o["heading_span_deg"] = params_finite(d.coverage->heading_span_deg, "coverage.heading_span_deg");
    o["pitch_span_deg"] = params_finite(d.coverage->pitch_span_deg, "coverage.pitch_span_deg");
    o["roll_span_deg"] = params_finite(d.coverage->roll_span_deg, "coverage.roll_span_deg");
    o["samples"] = d.coverage->samples;
    j["coverage"] = o;
  }
  if (d.residual_rms_uT) j["residual_rms_uT"] = params_vec(*d.residual_rms_uT, "residual_rms_uT");
  if (d.uncertainty) {
    nlohmann::ordered_json o;
    o["bias_std_uT"] = params_vec(d.uncertainty->bias_std_uT, "uncertainty.bias_std_uT");
    o["scale_std"] = params_vec(d.uncertainty->scale_std, "uncertainty.scale_std");
    o["soft_iron_std"] = params_mat(d.uncertainty->soft_iron_std, "uncertainty.soft_iron_std");
    j["uncertainty"] = o;
  }
  if (d.heading_std_deg) j["heading_std_deg"] = params_finite(*d.heading_std_deg, "heading_std_deg");
  if (d.envelope) {
    nlohmann::ordered_json o;
    nlohmann::ordered_json t = nlohmann::ordered_json::array(), sd = nlohmann::ordered_json::array();
    for (double v : d.envelope->tilt_deg) t.push_back(params_finite(v, "envelope.tilt_deg"));
    for (double v : d.envelope->heading_std_deg) sd.push_back(params_finite(v, "envelope.heading_std_deg"));
    o["tilt_deg"] = t;
    o["heading_std_deg"] = sd;
    o["trusted_tilt_deg"] = params_finite(d.envelope->trusted_tilt_deg, "envelope.trusted_tilt_deg");
    o["expected_heading_accuracy_deg"] =
        params_finite(d.envelope->expected_heading_accuracy_deg, "envelope.expected_heading_accuracy_deg");
    o["predicted_deviation_uT"] = params_finite(d.envelope->predicted_deviation_uT, "envelope.predicted_deviation_uT");
    if (d.envelope->per_sample_heading_sigma_deg >= 0)
      o["per_sample_heading_sigma_deg"] =
          params_finite(d.envelope->per_sample_heading_sigma_deg, "envelope.per_sample_heading_sigma_deg");
    j["envelope"] = o;
  }
  if (d.local_field_offset_ned_uT)
    j["local_field_offset_ned_uT"] = params_vec(*d.local_field_offset_ned_uT, "local_field_offset_ned_uT");
  j["passed"] = d.passed;
  nlohmann::ordered_json checks = nlohmann::ordered_json::array();
  for (const CheckDoc& c : d.checks) {
    nlohmann::ordered_json o;
    o["name"] = c.name;
    o["value"] = params_finite(c.value, "checks[].value");
    o["limit"] = params_finite(c.limit, "checks[].limit");
    o["passed"] = c.passed;
    o["code"] = c.code;
    o["message"] = c.message;
    checks.push_back(o);
  }
  j["checks"] = checks;
  j["auto_reason"] = d.auto_reason;
  if (d.time_offset) {
    const TimeOffsetDoc& t = *d.time_offset;
    nlohmann::ordered_json o;
    o["mode"] = t.mode;
    o["applied_s"] = params_finite(t.applied_s, "time_offset.applied_s");
    o["estimated"] = t.estimated;
    o["estimated_s"] = params_finite(t.estimated_s, "time_offset.estimated_s");
    o["stddev_s"] = params_finite(t.stddev_s, "time_offset.stddev_s");
    o["determined"] = t.determined;
    o["rows_dropped"] = t.rows_dropped;
    o["note"] = t.note;
    j["time_offset"] = o;
  }
  if (d.reference_noise) {
    const ReferenceNoiseDoc& n = *d.reference_noise;
    nlohmann::ordered_json o;
    o["heading_sigma_deg"] = params_finite(n.heading_sigma_deg, "reference_noise.heading_sigma_deg");
    o["tilt_sigma_deg"] = params_finite(n.tilt_sigma_deg, "reference_noise.tilt_sigma_deg");
    o["tilt_source"] = n.tilt_source;
    o["tilt_estimate_deg"] = params_finite(n.tilt_estimate_deg, "reference_noise.tilt_estimate_deg");
    o["tilt_estimate_significant"] = n.tilt_estimate_significant;
    o["tilt_refit_unstable"] = n.tilt_refit_unstable;
    j["reference_noise"] = o;
  }
  return j;
}

/// The document as JSON text: params_to_json_object() with a 2-space indent and a
/// trailing newline; numbers round-trip exactly (17 significant digits).
/// @throws ParamsError(Kind::not_finite, ...) as params_to_json_object().
inline std::string params_to_json(const ParamsDoc& doc) { return params_to_json_object(doc).dump(2) + "\n"; }

/// Parses and validates a params document.
/// @param text the JSON text
/// @param file names the source in errors (e.g. the path)
/// @throws ParamsError(Kind::invalid_input, file, line, column, ...) for malformed
///   JSON (nlohmann's byte offset turned into a 1-based line and column in
///   characters), and with line = column = 0 for a missing or ill-typed key
///   ("key 'soft_iron' must be a 3×3 array of numbers"), a non-finite number, an
///   unknown fit, a unit other than "uT", a format_version newer than
///   params_format_version, a singular soft_iron, or a scale that disagrees with
///   the soft_iron diagonal. Unknown keys are ignored (a newer minor layout).
inline ParamsDoc params_from_json(const std::string& text, const std::string& file) {
  using json = detail::params_json;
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
      throw ParamsError(ParamsError::Kind::invalid_input, file, 0, 0,
                        "file is empty, expected a JSON calibration parameters object");
    throw ParamsError(ParamsError::Kind::invalid_input, file, line, col, "malformed JSON: " + detail);
  } catch (const json::exception& e) {
    // e.g. out_of_range.406 "number overflow parsing '1e999'": no position given.
    std::string detail = e.what();
    const std::size_t p = detail.find("] ");
    if (p != std::string::npos) detail = detail.substr(p + 2);
    throw ParamsError(ParamsError::Kind::invalid_input, file, 0, 0, "malformed JSON: " + detail);
  }
  const detail::ParamsReader r{file};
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

  d.fit = r.need_string(j, "fit", "");
  FitKind kind{};
  if (!parse_fit_kind(d.fit.c_str(), kind))
    r.fail("key 'fit' must be one of bias, diagonal, affine, sphere, ellipsoid, got '" + d.fit + "'");
  d.unit = r.need_string(j, "unit", "");
  if (d.unit != "uT") r.fail("key 'unit' must be \"uT\", got \"" + d.unit + "\"");
  d.bias_uT = r.need_vec3(j, "bias", "");
  d.soft_iron = r.need_mat3(j, "soft_iron", "");
  Eigen::Matrix3d u_vectors, v_vectors;
  Eigen::Vector3d sv = Eigen::Vector3d::Zero();  // descending; zero (singular) if not finite
  detail::svd_jacobi(d.soft_iron.data(), 3, u_vectors.data(), sv.data(), v_vectors.data());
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
    f.model = r.need_string(o, "model", p);
    f.decimal_year = r.need_number(o, "decimal_year", p);
    if (o.contains("date")) f.date = r.string(o["date"], p + "date");
    f.lat_deg = r.need_number(o, "lat_deg", p);
    f.lon_deg = r.need_number(o, "lon_deg", p);
    f.alt_m = r.need_number(o, "alt_m", p);
    f.field_ned_uT = r.need_vec3(o, "field_ned_uT", p);
    f.declination_deg = r.need_number(o, "declination_deg", p);
    f.inclination_deg = r.need_number(o, "inclination_deg", p);
    f.total_uT = r.need_number(o, "total_uT", p);
    if (f.lat_deg < -90.0 || f.lat_deg > 90.0) r.fail("key 'reference_field.lat_deg' must be in [-90, 90]");
    d.reference_field = f;
  }
  if (j.contains("coverage")) {
    const json& o = r.object(j["coverage"], "coverage");
    CoverageDoc c;
    c.heading_span_deg = r.need_number(o, "heading_span_deg", "coverage.");
    c.pitch_span_deg = r.need_number(o, "pitch_span_deg", "coverage.");
    c.roll_span_deg = r.need_number(o, "roll_span_deg", "coverage.");
    c.samples = r.count(r.need(o, "samples", "coverage.samples"), "coverage.samples");
    d.coverage = c;
  }
  if (j.contains("residual_rms_uT")) d.residual_rms_uT = r.vec3(j["residual_rms_uT"], "residual_rms_uT");
  if (j.contains("uncertainty")) {
    const json& o = r.object(j["uncertainty"], "uncertainty");
    UncertaintyDoc u;
    u.bias_std_uT = r.need_vec3(o, "bias_std_uT", "uncertainty.");
    u.scale_std = r.need_vec3(o, "scale_std", "uncertainty.");
    u.soft_iron_std = r.need_mat3(o, "soft_iron_std", "uncertainty.");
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
    e.trusted_tilt_deg = r.need_number(o, "trusted_tilt_deg", "envelope.");
    e.expected_heading_accuracy_deg =
        r.need_number(o, "expected_heading_accuracy_deg", "envelope.");
    if (o.contains("predicted_deviation_uT"))
      e.predicted_deviation_uT = r.number(o["predicted_deviation_uT"], "envelope.predicted_deviation_uT");
    if (o.contains("per_sample_heading_sigma_deg")) {
      e.per_sample_heading_sigma_deg = r.number(o["per_sample_heading_sigma_deg"], "envelope.per_sample_heading_sigma_deg");
      if (e.per_sample_heading_sigma_deg < 0) r.fail("key 'envelope.per_sample_heading_sigma_deg' must be >= 0");
    }
    d.envelope = e;
  }
  if (j.contains("local_field_offset_ned_uT"))
    d.local_field_offset_ned_uT = r.vec3(j["local_field_offset_ned_uT"], "local_field_offset_ned_uT");
  d.passed = r.need_boolean(j, "passed", "");
  if (j.contains("checks")) {
    const json& a = j["checks"];
    if (!a.is_array()) r.fail("key 'checks' must be an array");
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string p = "checks[" + std::to_string(i) + "]";
      const json& o = r.object(a[i], p);
      CheckDoc c;
      c.name = r.need_string(o, "name", p + ".");
      c.value = r.need_number(o, "value", p + ".");
      c.limit = r.need_number(o, "limit", p + ".");
      c.passed = r.need_boolean(o, "passed", p + ".");
      c.code = r.need_string(o, "code", p + ".");
      c.message = r.need_string(o, "message", p + ".");
      d.checks.push_back(c);
    }
  }
  if (j.contains("auto_reason")) d.auto_reason = r.string(j["auto_reason"], "auto_reason");
  if (j.contains("time_offset")) {
    const json& o = r.object(j["time_offset"], "time_offset");
    TimeOffsetDoc t;
    const std::string p = "time_offset.";
    t.mode = r.need_string(o, "mode", p);
    t.applied_s = r.need_number(o, "applied_s", p);
    t.estimated = r.need_boolean(o, "estimated", p);
    t.estimated_s = r.need_number(o, "estimated_s", p);
    t.stddev_s = r.need_number(o, "stddev_s", p);
    t.determined = r.need_boolean(o, "determined", p);
    t.rows_dropped = r.count(r.need(o, "rows_dropped", p + "rows_dropped"), p + "rows_dropped");
    if (o.contains("note")) t.note = r.string(o["note"], p + "note");
    d.time_offset = t;
  }
  if (j.contains("reference_noise")) {
    const json& o = r.object(j["reference_noise"], "reference_noise");
    ReferenceNoiseDoc n;
    const std::string p = "reference_noise.";
    n.heading_sigma_deg = r.need_number(o, "heading_sigma_deg", p);
    n.tilt_sigma_deg = r.need_number(o, "tilt_sigma_deg", p);
    n.tilt_source = r.need_string(o, "tilt_source", p);
    if (n.tilt_source != "stated" && n.tilt_source != "estimated" && n.tilt_source != "none")
      r.fail("key 'reference_noise.tilt_source' must be \"stated\", \"estimated\" or \"none\", got \"" +
             n.tilt_source + "\"");
    if (n.heading_sigma_deg < 0 || n.tilt_sigma_deg < 0)
      r.fail("keys 'reference_noise.heading_sigma_deg' and 'reference_noise.tilt_sigma_deg' must be >= 0");
    n.tilt_estimate_deg = r.need_number(o, "tilt_estimate_deg", p);
    n.tilt_estimate_significant = r.need_boolean(o, "tilt_estimate_significant", p);
    n.tilt_refit_unstable = r.need_boolean(o, "tilt_refit_unstable", p);
    d.reference_noise = n;
  }
  return d;
}

/// Reads and validates a params file (at most 16 MiB).
/// @param path the file
/// @throws ParamsError(Kind::invalid_input, path, ...) as params_from_json(), or
///   if the file cannot be read, is a directory or is larger than 16 MiB.
inline ParamsDoc read_params(const std::string& path) {
  const auto fail = [&](const std::string& what) {
    return ParamsError(ParamsError::Kind::invalid_input, path, 0, 0, what);
  };
  constexpr std::uintmax_t max_bytes = std::uintmax_t(16) << 20;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw fail("is a directory, expected a JSON parameters file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw fail(std::string("cannot open: ") + std::strerror(errno));
  std::string text;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes) throw fail("file is larger than 16 MiB: not a calibration parameters file");
  }
  if (in.bad()) throw fail("read error");
  return params_from_json(text, path);
}

/// Writes the document to a file, all or nothing: the text is built (and checked
/// for NaN) first, written to a temporary file next to the destination and then
/// renamed over it, so a failure leaves an existing file as it was. No fsync
/// (durability across a power cut is the caller's business; the CLI adds it).
/// @param path the destination
/// @param doc the document
/// @throws ParamsError(Kind::not_finite, ...) as params_to_json(), or
///   ParamsError(Kind::write_failed, path, 0, 0, "cannot write PATH: reason").
inline void write_params(const std::string& path, const ParamsDoc& doc) {
  namespace fs = std::filesystem;
  const std::string text = params_to_json(doc);  // validate before touching the file
  const auto fail = [&](const std::string& reason) {
    return ParamsError(ParamsError::Kind::write_failed, path, 0, 0, "cannot write " + path + ": " + reason);
  };
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw fail("is a directory");
  static std::atomic<unsigned> counter{0};
  const fs::path dest(path);
  const fs::path tmp = dest.parent_path() / ("." + dest.filename().string() + ".magcal-tmp-" +
                                            std::to_string(counter++) + "-" +
                                            std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw fail("cannot create a file in its directory");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      fs::remove(tmp, ec);
      throw fail("write error (disk full?)");
    }
  }
  fs::rename(tmp, dest, ec);
  if (ec) {
    const std::string reason = ec.message();
    fs::remove(tmp, ec);
    throw fail(reason);
  }
}

}  // namespace magcal
