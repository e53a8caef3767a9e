#pragma once
// The calibration parameters file that `magcal calibrate` writes and `heading`,
// `monitor` and `apply` read (JSON; schema: docs/params.schema.json).
#include "magcal/calibration.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace magcal::cli {

/// Version of the params file layout written by this magcal; read_params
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
  double declination_deg{0};
  double inclination_deg{0};
  double total_uT{0};
};

/// How much of the attitude space the log covered.
struct CoverageDoc {
  double heading_span_deg{0};
  double pitch_span_deg{0};
  double roll_span_deg{0};
  long samples{0};
};

/// Standard deviations of the fitted parameters (0 for parameters the fit holds fixed).
struct UncertaintyDoc {
  Eigen::Vector3d bias_std_uT{Eigen::Vector3d::Zero()};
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

/// One quality check's outcome.
struct CheckDoc {
  std::string name;     ///< e.g. "residual_rms"
  double value{0};      ///< measured value (unit in `message`/docs)
  double limit{0};      ///< threshold it was compared with
  bool passed{false};
  std::string code;     ///< stable machine code, e.g. "ok", "insufficient_coverage"
  std::string message;  ///< human-readable
};

/// Everything `magcal calibrate` writes. Optional sections are left out of the
/// file when absent (a hand-made file may hold only fit, bias and soft_iron).
/// Calibrated reading (µT, body frame) = soft_iron · (raw_uT − bias_uT).
struct ParamsDoc {
  int format_version{params_format_version};
  std::string magcal_version;   ///< of the writer; write_params fills it if empty
  std::string fit;              ///< FitKind name (calibration.hpp): bias, diagonal, affine, sphere, ellipsoid
  std::string unit{"uT"};       ///< unit of bias and residuals; always "uT"
  Eigen::Vector3d bias_uT{Eigen::Vector3d::Zero()};             ///< hard iron b (µT)
  Eigen::Matrix3d soft_iron{Eigen::Matrix3d::Identity()};       ///< dimensionless, invertible
  /// Per-axis scale γ = 1/soft_iron(i,i); written for bias and diagonal fits only.
  std::optional<Eigen::Vector3d> scale;
  std::optional<ReferenceFieldDoc> reference_field;
  std::optional<CoverageDoc> coverage;
  std::optional<Eigen::Vector3d> residual_rms_uT;  ///< per axis (µT)
  std::optional<UncertaintyDoc> uncertainty;
  /// Predicted heading uncertainty of the calibration itself (deg, 1σ) over the
  /// envelope of use (tilts up to 60°); per tilt in envelope.
  std::optional<double> heading_std_deg;
  std::optional<EnvelopeDoc> envelope;
  /// The fit's local field minus the model field (µT, NED), when it was estimated.
  std::optional<Eigen::Vector3d> local_field_offset_ned_uT;
  bool passed{false};                              ///< all quality checks passed
  std::vector<CheckDoc> checks;
  std::string auto_reason;  ///< why --fit auto chose `fit` (empty otherwise)
  std::optional<TimeOffsetDoc> time_offset;  ///< the time offset (calibrate --time-offset)
};

/// The calibration held by a (validated) document: fit, soft_iron, bias_uT.
/// Precondition: doc.fit is a valid FitKind name (read_params guarantees it);
/// an unknown name gives FitKind::affine, the most general model.
Calibration<double> calibration_of(const ParamsDoc& doc);

/// Stores a calibration into a document: fit, bias_uT, soft_iron, and scale
/// (1/diagonal) for bias and diagonal fits, none otherwise.
void set_calibration(ParamsDoc& doc, const Calibration<double>& cal);

/// The document as JSON text (2-space indent, trailing newline).
/// @throws CliError(exit_internal, "refusing to write params: key 'K' is not finite")
///   if any number is NaN/Inf (a bug upstream: a result must never hold NaN).
std::string params_to_json(const ParamsDoc& doc);

/// Writes the document atomically (atomic_output.hpp).
/// @throws CliError(exit_io, "cannot write FILE: reason"), or as params_to_json.
void write_params(const std::string& path, const ParamsDoc& doc);

/// Parses a params document from text; `file` names it in errors.
/// @throws InputError(file, line, column, ...) for malformed JSON (nlohmann's
///   byte offset turned into line:column), and InputError(file, 0, 0, ...) for
///   a missing or ill-typed key ("key 'soft_iron' must be a 3×3 array of
///   numbers"), a non-finite number, an unknown fit, a unit other than "uT",
///   a newer format_version, a singular soft_iron, or a scale that disagrees
///   with the soft_iron diagonal.
ParamsDoc params_from_json(const std::string& text, const std::string& file);

/// Refuses to apply a calibration whose quality checks failed ("passed": false,
/// e.g. written by `calibrate --force`) unless @p force: heading and monitor.
/// @throws InputError(path, 0, 0, ...) naming the failed checks and --force.
void require_passed(const ParamsDoc& doc, const std::string& path, bool force);

/// Reads and validates a params file (at most 16 MiB).
/// @throws InputError as params_from_json, or if the file cannot be read.
ParamsDoc read_params(const std::string& path);

}  // namespace magcal::cli
