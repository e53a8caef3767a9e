#pragma once
/// @file quality.hpp
/// @brief Post-calibration quality check: run right after each calibration, on the
/// calibration samples themselves, to say whether the result is usable and, if not,
/// why and what to do about it.
///
/// Frames and units: frames.hpp (NED; body x fwd, y right, z down); fields in µT;
/// angles in the checks in degrees. The heading error is heading_error() of
/// heading.hpp (magnetometer heading − reference heading, well defined at any pitch);
/// the declination used is that of the sample's model field.
///
/// Design notes (how it works, defaults and their reasons): docs/design/quality.md.

#include "magcal/calibration.hpp"
#include "magcal/frames.hpp"
#include "magcal/heading.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/sample.hpp"
#include "magcal/small_dense.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace magcal {

/// Why a quality check passed or failed. Stable names via to_string().
enum class QualityReason {
  ok,                             ///< within the limit
  scale_too_small,                ///< a scale factor γ below QualityLimits::min_scale
  scale_too_large,                ///< a scale factor γ above QualityLimits::max_scale
  soft_iron_reflection,           ///< det(soft_iron) ≤ 0: the calibration mirrors an axis
  bias_too_large,                 ///< |bias| above QualityLimits::max_bias_uT
  heading_mean_too_large,         ///< mean |heading error| above the limit
  heading_p95_too_large,          ///< 95th percentile |heading error| above the limit
  intensity_mismatch,             ///< calibrated |h| vs model total intensity
  inclination_mismatch,           ///< calibrated vs model inclination (dip)
  horizontal_mismatch,            ///< NED north/east difference vs the model
  vertical_mismatch,              ///< NED down difference vs the model
  residual_too_large,             ///< the fit's residual RMS
  heading_uncertainty_too_large,  ///< the fit's predicted heading uncertainty
  too_few_samples,                ///< not enough valid samples to evaluate the data checks
  no_reference_heading,           ///< no sample had a reference heading (heading/horizontal checks)
  invalid_input,                  ///< a NaN/Inf value where a number was needed
  external,                       ///< a check computed outside this header (see QualityCheck::code)
};

/// Stable lower-case name of a reason, e.g. "heading_p95_too_large".
inline const char* to_string(QualityReason r) {
  switch (r) {
    case QualityReason::ok: return "ok";
    case QualityReason::scale_too_small: return "scale_too_small";
    case QualityReason::scale_too_large: return "scale_too_large";
    case QualityReason::soft_iron_reflection: return "soft_iron_reflection";
    case QualityReason::bias_too_large: return "bias_too_large";
    case QualityReason::heading_mean_too_large: return "heading_mean_too_large";
    case QualityReason::heading_p95_too_large: return "heading_p95_too_large";
    case QualityReason::intensity_mismatch: return "intensity_mismatch";
    case QualityReason::inclination_mismatch: return "inclination_mismatch";
    case QualityReason::horizontal_mismatch: return "horizontal_mismatch";
    case QualityReason::vertical_mismatch: return "vertical_mismatch";
    case QualityReason::residual_too_large: return "residual_too_large";
    case QualityReason::heading_uncertainty_too_large: return "heading_uncertainty_too_large";
    case QualityReason::too_few_samples: return "too_few_samples";
    case QualityReason::no_reference_heading: return "no_reference_heading";
    case QualityReason::invalid_input: return "invalid_input";
    case QualityReason::external: return "external";
  }
  return "unknown";
}

/// Whether a check's value must stay at most or at least its limit.
enum class CheckBound {
  maximum,  ///< passes when value ≤ limit
  minimum,  ///< passes when value ≥ limit
};

/// One named check. Values are double whatever the Scalar of the calibration, so
/// that reports from float and double code print the same way.
struct QualityCheck {
  std::string name;          ///< stable identifier, e.g. "heading_p95" (JSON key)
  double value{0};           ///< measured value, in `unit` (never NaN)
  double limit{0};           ///< the limit it is compared with, in `unit`
  CheckBound bound{CheckBound::maximum};  ///< maximum: passes when value ≤ limit; minimum: when value ≥ limit
  std::string unit;          ///< "deg", "uT", "" (dimensionless), "samples", ...
  bool passed{false};        ///< value is within limit (a NaN value never passes)
  QualityReason reason{QualityReason::ok};  ///< ok when passed
  /// For reason == external: the caller's stable code (e.g. "heading_span_too_small").
  std::string external_code;
  /// Plain words: the finding and, for a failure, the remedy (a setting that
  /// relaxes the limit is named by QualityLimits::setting_name).
  std::string message;

  /// The stable reason string: external_code for external checks, else to_string(reason).
  const char* code() const {
    return reason == QualityReason::external ? external_code.c_str() : to_string(reason);
  }
};

/// The outcome of the quality check: every check, passed or not, in a fixed order.
struct QualityReport {
  std::vector<QualityCheck> checks;  ///< every check, in evaluation order

  /// True when every check passed (an empty report passes).
  bool passed() const {
    for (const QualityCheck& c : checks)
      if (!c.passed) return false;
    return true;
  }
  /// Number of failed checks.
  std::size_t failed_count() const {
    std::size_t n = 0;
    for (const QualityCheck& c : checks) n += c.passed ? 0u : 1u;
    return n;
  }
  /// The check with this name, or nullptr.
  const QualityCheck* find(const std::string& check_name) const {
    for (const QualityCheck& c : checks)
      if (c.name == check_name) return &c;
    return nullptr;
  }
  /// Appends a check computed elsewhere (e.g. coverage by the solver); see make_external_check().
  void add(QualityCheck check) { checks.push_back(std::move(check)); }
};

/// Builds a check computed outside this header so that it prints like the others.
/// @param name stable check name, e.g. "heading_span"
/// @param value, limit the measured value and its limit, in `unit`; a NaN value
///        is replaced by 0 and the check fails (a report never holds NaN)
/// @param bound whether value must be at most or at least limit
/// @param unit unit of value and limit, printed after them: "deg", "uT", "samples", "" (dimensionless)
/// @param code stable reason code used when the check fails, e.g. "heading_span_too_small"
/// @param message plain words with the remedy, e.g. "heading span 41° < 70°; turn further"
/// The pass/fail is computed from value, limit and bound.
inline QualityCheck make_external_check(std::string name, double value, double limit, CheckBound bound,
                                        std::string unit, std::string code, std::string message) {
  QualityCheck c;
  const bool finite = std::isfinite(value) && std::isfinite(limit);
  c.name = std::move(name);
  c.value = std::isfinite(value) ? value : 0.0;
  c.limit = std::isfinite(limit) ? limit : 0.0;
  c.bound = bound;
  c.unit = std::move(unit);
  c.passed = finite && (bound == CheckBound::maximum ? value <= limit : value >= limit);
  c.reason = c.passed ? QualityReason::ok : QualityReason::external;
  c.external_code = std::move(code);
  c.message = std::move(message);
  return c;
}

/// A setting that a remedy may tell the user to change (coverage thresholds, the
/// fit model, the quality limits, the local-field allowance). Stable: a caller maps
/// each to its own name for it (QualityLimits::setting_name), e.g. a CLI to its flags.
enum class QualitySetting {
  min_samples,              ///< CoverageThresholds::min_samples
  min_heading_span,         ///< CoverageThresholds::min_heading_span_deg
  min_pitch_span,           ///< CoverageThresholds::min_pitch_span_deg
  min_roll_span,            ///< CoverageThresholds::min_roll_span_deg
  fit_kind,                 ///< FitOptions::kind (a simpler model)
  max_heading_sigma,        ///< QualityLimits::max_heading_sigma_deg
  min_scale,                ///< QualityLimits::min_scale
  max_scale,                ///< QualityLimits::max_scale
  max_bias,                 ///< QualityLimits::max_bias_uT
  reference_heading_sigma,  ///< QualityLimits::reference_heading_sigma_deg
  max_heading_mean,         ///< QualityLimits::max_heading_mean_deg
  max_heading_p95,          ///< QualityLimits::max_heading_p95_deg
  max_intensity_diff,       ///< QualityLimits::max_intensity_diff_uT
  max_inclination_diff,     ///< QualityLimits::max_inclination_diff_deg
  local_field_sigma,        ///< CalibrationPrior::local_horizontal_sigma_uT / local_vertical_sigma_uT
  max_horizontal_diff,      ///< QualityLimits::max_horizontal_diff_uT
  max_vertical_diff,        ///< QualityLimits::max_vertical_diff_uT
  max_residual_rms,         ///< QualityLimits::max_residual_rms_uT
};

/// The library's name of a setting: the C++ field it is, e.g. "QualityLimits::max_bias_uT".
inline const char* to_string(QualitySetting s) {
  switch (s) {
    case QualitySetting::min_samples: return "CoverageThresholds::min_samples";
    case QualitySetting::min_heading_span: return "CoverageThresholds::min_heading_span_deg";
    case QualitySetting::min_pitch_span: return "CoverageThresholds::min_pitch_span_deg";
    case QualitySetting::min_roll_span: return "CoverageThresholds::min_roll_span_deg";
    case QualitySetting::fit_kind: return "FitOptions::kind";
    case QualitySetting::max_heading_sigma: return "QualityLimits::max_heading_sigma_deg";
    case QualitySetting::min_scale: return "QualityLimits::min_scale";
    case QualitySetting::max_scale: return "QualityLimits::max_scale";
    case QualitySetting::max_bias: return "QualityLimits::max_bias_uT";
    case QualitySetting::reference_heading_sigma: return "QualityLimits::reference_heading_sigma_deg";
    case QualitySetting::max_heading_mean: return "QualityLimits::max_heading_mean_deg";
    case QualitySetting::max_heading_p95: return "QualityLimits::max_heading_p95_deg";
    case QualitySetting::max_intensity_diff: return "QualityLimits::max_intensity_diff_uT";
    case QualitySetting::max_inclination_diff: return "QualityLimits::max_inclination_diff_deg";
    case QualitySetting::local_field_sigma: return "CalibrationPrior::local_horizontal_sigma_uT/local_vertical_sigma_uT";
    case QualitySetting::max_horizontal_diff: return "QualityLimits::max_horizontal_diff_uT";
    case QualitySetting::max_vertical_diff: return "QualityLimits::max_vertical_diff_uT";
    case QualitySetting::max_residual_rms: return "QualityLimits::max_residual_rms_uT";
  }
  return "unknown";
}

/// Maps a setting to the caller's name for it (a plain function: no allocation, no state).
using SettingNamer = const char* (*)(QualitySetting);

/// Limits of the post-calibration check. Defaults and their justification: each
/// field's comment and docs/design/quality.md; the magcal CLI option that overrides each is named too.
template <class Scalar> struct QualityLimits {
  Scalar min_scale{Scalar(0.5)};             ///< smallest allowed scale factor γ (--min-scale)
  Scalar max_scale{Scalar(2)};               ///< largest allowed scale factor γ (--max-scale)
  /// Largest |bias| (µT) (--max-bias). 2500 µT: half the range of the widest common
  /// phone magnetometers (±4900 µT); phones carry 300–550 µT and more, and an offset
  /// beyond half the range leaves too little headroom before the sensor saturates.
  Scalar max_bias_uT{Scalar(2500)};
  /// Mean |heading error| limit (°) (--max-heading-mean); 0: from the error budget
  /// (heading_budget(): per-sample σ of the reference and of the field, plus
  /// calibration_heading_error_deg).
  Scalar max_heading_mean_deg{Scalar(0)};
  Scalar max_heading_p95_deg{Scalar(0)};     ///< p95 |heading error| limit (°) (--max-heading-p95); 0: from the budget
  /// Heading error a calibration may add to the per-sample noise (°) in the budget
  /// limits (--calibration-heading-error): a calibration wrong by more fails.
  Scalar calibration_heading_error_deg{Scalar(2)};
  /// |mean(|h| − F)| (µT) allowed outdoors (--max-intensity-diff); widened by the
  /// local-field allowance below.
  Scalar max_intensity_diff_uT{Scalar(5)};
  Scalar max_inclination_diff_deg{Scalar(5)};  ///< |mean(I − I_model)| (°) outdoors (--max-inclination-diff), widened likewise
  /// Local-field allowance (µT, 1σ, horizontal and down) of indoor and vehicle
  /// sites (calibration_prior.hpp; --local-field-sigma): the intensity and
  /// inclination limits become hypot(outdoor limit, 3σ of the allowance's
  /// intensity / inclination). 0: outdoors, the plain limits.
  Scalar local_horizontal_sigma_uT{Scalar(3)};
  Scalar local_vertical_sigma_uT{Scalar(5)};  ///< the allowance's down σ (µT)
  /// RMS north/east difference (µT) between the calibrated field and the local
  /// field (model + the fit's local-field offset) (--max-horizontal-diff).
  Scalar max_horizontal_diff_uT{Scalar(5)};
  Scalar max_vertical_diff_uT{Scalar(10)};   ///< RMS down difference (µT), same field (--max-vertical-diff)
  Scalar max_residual_rms_uT{Scalar(3)};     ///< fit residual RMS (µT) (--max-residual-rms)
  /// Predicted heading uncertainty of the calibration itself (°, 1σ) at tilts up
  /// to heading_sigma_tilt_deg (--max-heading-sigma).
  Scalar max_heading_sigma_deg{Scalar(2)};
  /// Tilt (°) up to which a calibration must be trustworthy: the hand-held core of
  /// the envelope of use (texting, navigating: within ±20°).
  Scalar heading_sigma_tilt_deg{Scalar(20)};
  /// Stated 1σ accuracy of the reference heading (°) (--reference-heading-sigma):
  /// a term of the heading budget; with explicit heading limits, a value above
  /// nominal_reference_heading_sigma_deg widens them
  /// (effective_heading_mean_limit_deg, effective_heading_p95_limit_deg). NaN or ≤ 0
  /// counts as the nominal 1°.
  Scalar reference_heading_sigma_deg{Scalar(1)};
  /// Magnetometer-to-reference time error left in the samples (s, ≥ 0; 0: none
  /// known): a reading that lags its attitude by τ turns the heading by τ × the yaw
  /// rate, a budget term τ·RMS(yaw rate) (heading_budget()). The magcal CLI sets it
  /// from its time-offset estimate (time_offset.hpp): the estimate when not applied,
  /// its standard error when applied.
  Scalar timing_error_s{Scalar(0)};
  /// The reference heading σ (°) explicit heading limits are meant for.
  static constexpr double nominal_reference_heading_sigma_deg = 1.0;
  std::size_t min_samples{1};                ///< fewest valid samples for the data checks
  /// How remedy texts name a setting (QualitySetting); nullptr: to_string(), the
  /// C++ field. The magcal CLI passes its option names ("--max-bias").
  SettingNamer setting_name{nullptr};

  /// The name of `s` in remedy texts (setting_name, else to_string(s)).
  const char* name_of(QualitySetting s) const {
    const char* n = setting_name ? setting_name(s) : nullptr;
    return n ? n : to_string(s);
  }
};

namespace detail {
/// Extra heading error variance (deg²) of a reference worse than the nominal 1°.
template <class Scalar> double excess_reference_variance_deg2(const QualityLimits<Scalar>& l) {
  const double s = static_cast<double>(l.reference_heading_sigma_deg);
  const double s0 = QualityLimits<Scalar>::nominal_reference_heading_sigma_deg;
  return (std::isfinite(s) && s > s0) ? s * s - s0 * s0 : 0.0;
}
}  // namespace detail

/// Mean |heading error| limit (°) actually applied: for normal errors the mean
/// |error| is √(2/π)·σ, so the excess reference variance Δ = σ_ref² − 1°² adds
/// (2/π)·Δ to the squared limit: sqrt(max_heading_mean_deg² + (2/π)·Δ).
/// Equals max_heading_mean_deg when reference_heading_sigma_deg ≤ 1°.
template <class Scalar> double effective_heading_mean_limit_deg(const QualityLimits<Scalar>& l) {
  const double L = static_cast<double>(l.max_heading_mean_deg);
  const double d = detail::excess_reference_variance_deg2(l);
  return d > 0 ? std::sqrt(L * L + (2.0 / 3.14159265358979323846) * d) : L;
}

/// p95 |heading error| limit (°) actually applied: the 95th percentile of |error|
/// is 1.96·σ for normal errors, so sqrt(max_heading_p95_deg² + 1.96²·Δ) with Δ as
/// in effective_heading_mean_limit_deg. Equals max_heading_p95_deg when
/// reference_heading_sigma_deg ≤ 1°.
template <class Scalar> double effective_heading_p95_limit_deg(const QualityLimits<Scalar>& l) {
  const double L = static_cast<double>(l.max_heading_p95_deg);
  const double d = detail::excess_reference_variance_deg2(l);
  return d > 0 ? std::sqrt(L * L + 1.96 * 1.96 * d) : L;
}

/// Figures the fit itself reports (the solver computes them; they are passed in).
template <class Scalar> struct FitSummary {
  /// RMS of the fit residuals (µT); empty: not reported, the check is left out.
  std::optional<Scalar> residual_rms_uT;
  /// Predicted 1σ heading uncertainty from the calibration (°); empty: left out.
  std::optional<Scalar> heading_sigma_deg;
};

/// Histogram of |heading error| for percentiles in O(1) memory. Resolution: bins of
/// 0.02° on [0°, 20°) and of 1° on [20°, 180°]; a percentile is reported as the
/// upper edge of the bin holding it (clamped to the largest value seen), so it
/// overestimates by at most one bin width (0.02° below 20°) and never underestimates.
class HeadingErrorHistogram {
 public:
  static constexpr int fine_bins = 1000;       ///< 0.02° bins below 20°
  static constexpr double fine_width_deg = 0.02;  ///< width of a fine bin (deg)
  static constexpr double fine_limit_deg = 20.0;  ///< upper edge of the fine bins (deg)
  static constexpr int coarse_bins = 160;      ///< 1° bins on [20°, 180°]

  /// Adds one |error| (degrees, ≥ 0; values above 180° count in the last bin).
  void add(double abs_error_deg) {
    if (!(abs_error_deg >= 0.0)) return;  // NaN or negative: ignored
    int bin;
    if (abs_error_deg < fine_limit_deg) {
      bin = static_cast<int>(abs_error_deg / fine_width_deg);
      if (bin >= fine_bins) bin = fine_bins - 1;
    } else {
      int c = static_cast<int>(abs_error_deg - fine_limit_deg);
      if (c >= coarse_bins) c = coarse_bins - 1;
      bin = fine_bins + c;
    }
    ++counts_[static_cast<std::size_t>(bin)];
    ++total_;
    if (abs_error_deg > max_) max_ = abs_error_deg;
  }
  /// Number of values added.
  std::uint64_t count() const { return total_; }
  /// The p-th percentile (p in [0, 1]) in degrees; 0 when empty.
  double percentile(double p) const {
    if (total_ == 0) return 0.0;
    if (p < 0.0) p = 0.0;
    if (p > 1.0) p = 1.0;
    // Smallest bin whose cumulative count reaches ceil(p·n) (at least one value).
    std::uint64_t need = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(total_)));
    if (need == 0) need = 1;
    std::uint64_t cum = 0;
    for (std::size_t i = 0; i < counts_.size(); ++i) {
      cum += counts_[i];
      if (cum >= need) {
        const double upper = i < static_cast<std::size_t>(fine_bins)
                                 ? static_cast<double>(i + 1) * fine_width_deg
                                 : fine_limit_deg + static_cast<double>(i - fine_bins + 1);
        return upper < max_ ? upper : max_;
      }
    }
    return max_;
  }
  /// Largest value added (degrees); 0 when empty.
  double max() const { return max_; }
  /// Adds every value of `other`, as if they had been added here (exact: counts and max).
  void merge(const HeadingErrorHistogram& other) {
    for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
    total_ += other.total_;
    if (other.max_ > max_) max_ = other.max_;
  }

 private:
  std::array<std::uint32_t, fine_bins + coarse_bins> counts_{};
  std::uint64_t total_{0};
  double max_{0.0};
};

/// Statistics of a calibration over its calibration samples (what the data checks
/// compare with their limits). Angles in degrees, fields in µT.
struct QualityStats {
  std::size_t samples{0};          ///< valid samples used
  std::size_t rejected{0};         ///< samples skipped for NaN/Inf or a zero model field
  std::size_t heading_samples{0};  ///< valid samples with a reference heading
  double heading_mean_abs_deg{0};  ///< mean |heading error|
  double heading_mean_deg{0};      ///< mean signed heading error (magnetometer − reference)
  double heading_p95_deg{0};       ///< 95th percentile |heading error| (histogram, see above)
  double heading_max_abs_deg{0};   ///< largest |heading error|
  double intensity_diff_uT{0};     ///< mean(|h_cal| − |h_model|)
  double inclination_diff_deg{0};  ///< mean(I(h_cal in NED) − I_model)
  double horizontal_diff_rms_uT{0};  ///< RMS |(N, E) of R_b^l·h_cal − h_local| (heading samples; h_local = model + offset)
  double vertical_diff_rms_uT{0};    ///< RMS (D of R_b^l·h_cal − h_local) (all samples)
  /// σ (µT) of the calibrated field's component perpendicular to the local field
  /// in its magnetic meridian plane (the dip direction), about its mean (heading
  /// samples): a field error that does not turn the heading. Sensor noise, field
  /// direction variations and an attitude error (× F, about east) enter it as they
  /// enter the east component (× H about down, × the vertical field about north),
  /// so for errors alike in every direction it predicts the heading noise these
  /// cause (heading_budget(); docs/design/quality.md). Field *intensity*
  /// variations, which do not turn the heading, stay out of it.
  double dip_residual_sigma_uT{0};
  /// Variance (µT²) of the calibrated field's difference from the local field
  /// along the local field, about its mean (heading samples): sensor noise and
  /// intensity variations, no attitude error (a rotation moves the field across
  /// itself). estimate_reference_tilt() compares it with the across variance.
  double along_residual_var_uT2{0};
  /// Variance (µT²) of that difference across the local field (its two
  /// perpendicular components, summed), about its mean (heading samples).
  double across_residual_var_uT2{0};
  /// Standard error (µT²) of across − 2 × along from its per-sample spread, the
  /// samples taken as independent (a lower bound for correlated residuals).
  double across_excess_stderr_uT2{0};
  /// RMS rotation rate of the reference attitude about the down axis (°/s), over
  /// baselines of QualityAccumulator::rate_baseline_s: what a time error turns into
  /// heading error.
  double yaw_rate_rms_deg_s{0};
  /// Declination of the local field (model + the fit's local-field offset) minus
  /// the model's (°): the site's turn of north, which the heading error against
  /// the model declination carries as a bias.
  double local_declination_shift_deg{0};
  Vector3<double> model_field_ned_uT{Vector3<double>::Zero()};  ///< mean model field (µT, NED)
};

/// Streaming accumulator of the data checks: feed each calibration sample once.
/// O(1) memory (a fixed histogram), no heap allocation; sums are kept in double
/// for float too, so that long logs do not lose precision.
template <class Scalar> class QualityAccumulator {
 public:
  /// The yaw rate is taken over baselines of at least rate_baseline_s (s)
  /// between heading samples (white reference noise σ adds √2·σ/baseline to it:
  /// 7°/s for 1°), and not across a gap longer than max_rate_gap_s.
  static constexpr double rate_baseline_s = 0.2;
  static constexpr double max_rate_gap_s = 0.5;  ///< see rate_baseline_s

  /// @param calibration the calibration under test (copied)
  /// @param local_field_offset_ned_uT the fit's local-field estimate minus the model
  ///        (µT, NED; FitResult::local_field_offset_ned_uT): the horizontal and
  ///        vertical differences are taken against model + offset
  explicit QualityAccumulator(const Calibration<Scalar>& calibration,
                              const Vector3<Scalar>& local_field_offset_ned_uT = Vector3<Scalar>::Zero())
      : cal_(calibration), offset_(local_field_offset_ned_uT.template cast<double>()) {
    if (!detail::all_finite(offset_)) offset_.setZero();
  }

  /// Adds one calibration sample: applies the calibration to mag_raw_uT (µT, body),
  /// rotates it into NED with q_nb and compares with field_ned_uT (µT). Samples with a
  /// NaN/Inf value or a zero model field are counted in QualityStats::rejected and
  /// otherwise ignored. Heading and horizontal statistics use only samples with
  /// has_reference_heading.
  void add(const Sample<Scalar>& s);

  /// The calibration under test.
  const Calibration<Scalar>& calibration() const { return cal_; }

  /// Adds the samples of `later`, an accumulator of the same calibration fed with
  /// the samples that follow this one's (e.g. the second half of a log on another
  /// thread). Counts and the histogram merge exactly; each sum becomes this part's
  /// sum plus the later part's, so a split at a fixed sample gives the same stats
  /// whichever thread fed each part (not bit-identical to one unsplit pass; the
  /// yaw rate across the split is not counted).
  void merge(const QualityAccumulator& later) {
    n_ += later.n_;
    n_heading_ += later.n_heading_;
    rejected_ += later.rejected_;
    sum_intensity_ += later.sum_intensity_;
    sum_inclination_deg_ += later.sum_inclination_deg_;
    sum_vertical_sq_ += later.sum_vertical_sq_;
    sum_heading_ += later.sum_heading_;
    sum_abs_heading_ += later.sum_abs_heading_;
    sum_horizontal_sq_ += later.sum_horizontal_sq_;
    sum_dip_ += later.sum_dip_;
    sum_dip_sq_ += later.sum_dip_sq_;
    sum_diff_ += later.sum_diff_;
    sum_diff_sq_ += later.sum_diff_sq_;
    sum_along_ += later.sum_along_;
    sum_along_sq_ += later.sum_along_sq_;
    sum_excess_ += later.sum_excess_;
    sum_excess_sq_ += later.sum_excess_sq_;
    sum_model_ += later.sum_model_;
    sum_yaw_rate_sq_ += later.sum_yaw_rate_sq_;
    n_yaw_rate_ += later.n_yaw_rate_;
    if (later.have_prev_) {
      have_prev_ = true;
      prev_t_ = later.prev_t_;
      prev_q_ = later.prev_q_;
    }
    hist_.merge(later.hist_);
  }

  /// Statistics so far (all zero when no valid sample was added; never NaN).
  QualityStats stats() const {
    QualityStats st;
    st.samples = n_;
    st.rejected = rejected_;
    st.heading_samples = n_heading_;
    if (n_ > 0) {
      const double n = static_cast<double>(n_);
      st.intensity_diff_uT = sum_intensity_ / n;
      st.inclination_diff_deg = sum_inclination_deg_ / n;
      st.vertical_diff_rms_uT = std::sqrt(sum_vertical_sq_ / n);
      st.model_field_ned_uT = sum_model_ / n;
      const Vector3<double> m = st.model_field_ned_uT, l = m + offset_;
      if (std::hypot(m.x(), m.y()) > 0 && std::hypot(l.x(), l.y()) > 0)
        st.local_declination_shift_deg = rad_to_deg(std::remainder(declination_of(l) - declination_of(m), 2 * pi<double>()));
    }
    if (n_yaw_rate_ > 0) st.yaw_rate_rms_deg_s = std::sqrt(sum_yaw_rate_sq_ / static_cast<double>(n_yaw_rate_));
    if (n_heading_ > 0) {
      const double n = static_cast<double>(n_heading_);
      st.heading_mean_deg = sum_heading_ / n;
      st.heading_mean_abs_deg = sum_abs_heading_ / n;
      st.heading_p95_deg = hist_.percentile(0.95);
      st.heading_max_abs_deg = hist_.max();
      st.horizontal_diff_rms_uT = std::sqrt(sum_horizontal_sq_ / n);
      const double md = sum_dip_ / n;
      st.dip_residual_sigma_uT = std::sqrt(std::max(0.0, sum_dip_sq_ / n - md * md));
      const double ma = sum_along_ / n, mx = sum_excess_ / n;
      st.along_residual_var_uT2 = std::max(0.0, sum_along_sq_ / n - ma * ma);
      st.across_residual_var_uT2 =
          std::max(0.0, sum_diff_sq_ / n - (sum_diff_ / n).squaredNorm() - st.along_residual_var_uT2);
      st.across_excess_stderr_uT2 = std::sqrt(std::max(0.0, sum_excess_sq_ / n - mx * mx) / n);
    }
    return st;
  }

 private:
  Calibration<Scalar> cal_;
  // The last model field and its derived values (recomputed when it changes).
  bool have_model_{false};
  Vector3<Scalar> model_ned_{Vector3<Scalar>::Zero()};
  double model_norm_{0}, model_inclination_rad_{0};
  Scalar model_declination_rad_{0};
  std::size_t n_{0}, n_heading_{0}, rejected_{0};
  double sum_intensity_{0}, sum_inclination_deg_{0}, sum_vertical_sq_{0};
  double sum_heading_{0}, sum_abs_heading_{0}, sum_horizontal_sq_{0};
  double sum_dip_{0}, sum_dip_sq_{0};
  // The difference from the local field: its sum and squared norm, its component
  // along the local field, and across² − 2·along² (estimate_reference_tilt()).
  Vector3<double> sum_diff_{Vector3<double>::Zero()};
  double sum_diff_sq_{0}, sum_along_{0}, sum_along_sq_{0}, sum_excess_{0}, sum_excess_sq_{0};
  // The start of the current yaw-rate baseline and the sum of squared yaw rates.
  bool have_prev_{false};
  double prev_t_{0};
  Quaternion<double> prev_q_{Quaternion<double>::Identity()};
  double sum_yaw_rate_sq_{0};
  std::size_t n_yaw_rate_{0};
  Vector3<double> offset_{Vector3<double>::Zero()}, sum_model_{Vector3<double>::Zero()};
  HeadingErrorHistogram hist_;
};

template <class Scalar> void QualityAccumulator<Scalar>::add(const Sample<Scalar>& s) {
  if (!detail::all_finite(s.mag_raw_uT) || !detail::all_finite(s.field_ned_uT) || !detail::all_finite(s.q_nb.coeffs()) ||
      s.q_nb.coeffs().squaredNorm() == Scalar(0) || s.field_ned_uT.squaredNorm() == Scalar(0)) {
    ++rejected_;
    return;
  }
  const Vector3<Scalar> h_body = cal_.apply(s.mag_raw_uT);
  if (!detail::all_finite(h_body)) {
    ++rejected_;
    return;
  }
  const Vector3<Scalar> h_ned_s = s.q_nb.normalized() * h_body;
  const Vector3<double> h_ned = h_ned_s.template cast<double>();
  if (!have_model_ || s.field_ned_uT != model_ned_) {  // the model field changes with distance, not per sample
    have_model_ = true;
    model_ned_ = s.field_ned_uT;
    model_norm_ = model_ned_.template cast<double>().norm();
    model_inclination_rad_ = inclination_of(Vector3<double>(model_ned_.template cast<double>()));
    model_declination_rad_ = declination_of(model_ned_);
  }
  const Vector3<double> m_ned = s.field_ned_uT.template cast<double>();
  ++n_;
  sum_intensity_ += h_ned.norm() - model_norm_;
  sum_inclination_deg_ += rad_to_deg(inclination_of(h_ned) - model_inclination_rad_);
  const Vector3<double> d = h_ned - m_ned - offset_;
  sum_vertical_sq_ += d.z() * d.z();
  sum_model_ += m_ned;
  if (s.has_reference_heading) {
    const Vector3<double> l = m_ned + offset_;
    const double hl = std::hypot(l.x(), l.y()), fl = l.norm();
    if (hl > 0) {  // dip direction: (sin I · horizontal unit, −cos I), ⟂ l in its meridian plane
      const double dip = (l.z() * (d.x() * l.x() + d.y() * l.y()) / hl - hl * d.z()) / fl;
      sum_dip_ += dip;
      sum_dip_sq_ += dip * dip;
    }
    if (fl > 0) {
      const double along = d.dot(l) / fl, d2 = d.squaredNorm();
      const double excess = (d2 - along * along) - 2 * along * along;
      sum_diff_ += d;
      sum_diff_sq_ += d2;
      sum_along_ += along;
      sum_along_sq_ += along * along;
      sum_excess_ += excess;
      sum_excess_sq_ += excess * excess;
    }
    const double err_deg =
        rad_to_deg(static_cast<double>(heading_error_of_ned(h_ned_s, model_declination_rad_)));
    ++n_heading_;
    sum_heading_ += err_deg;
    sum_abs_heading_ += std::abs(err_deg);
    hist_.add(std::abs(err_deg));
    sum_horizontal_sq_ += d.x() * d.x() + d.y() * d.y();
    // Yaw rate: the NED-frame rotation q·q_prev* over a baseline, its down component.
    const Quaternion<double> q = s.q_nb.template cast<double>().normalized();
    const double t = static_cast<double>(s.time_s), dt = t - prev_t_;
    const bool within_baseline = have_prev_ && dt >= 0 && dt < rate_baseline_s;
    if (!within_baseline) {  // a baseline ends here (or a gap / the start: a new one begins)
      if (have_prev_ && dt >= rate_baseline_s && dt <= max_rate_gap_s) {
        Quaternion<double> dq = q * prev_q_.conjugate();
        if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
        const double vn = dq.vec().norm();
        const double rate_z = vn > 0 ? 2 * std::atan2(vn, dq.w()) * dq.z() / vn / dt : 0.0;
        sum_yaw_rate_sq_ += rad_to_deg(rate_z) * rad_to_deg(rate_z);
        ++n_yaw_rate_;
      }
      have_prev_ = true;
      prev_t_ = t;
      prev_q_ = q;
    }
  }
}

/// The heading-error budget of the data checks (degrees): what a correct
/// calibration's per-sample heading error is expected to be, from the data and
/// the site, and the limits derived from it.
struct HeadingBudget {
  double reference_sigma_deg{0};  ///< the stated reference heading σ
  /// The field's part: dip_residual_sigma_uT / H, the heading noise that sensor
  /// noise, attitude noise and local-field direction variations cause.
  double field_sigma_deg{0};
  /// The timing part: QualityLimits::timing_error_s × the reference's RMS yaw rate.
  /// A lag turns the reading about the rotation axis; its tilt part enters the
  /// dip residual like tilt noise, its yaw part turns only the heading.
  double timing_sigma_deg{0};
  double per_sample_sigma_deg{0};  ///< hypot of the three: σ_ψ of one sample
  /// The site's bias: QualityStats::local_declination_shift_deg (north as the fitted
  /// local field has it against the model's; 0 without a local-field estimate),
  /// allowed up to ± 1.96 × reference_sigma_deg. A constant offset between the
  /// reference heading and the field is either the reference's (its stated σ
  /// bounds its bias too: lab-north alignment, a GNSS heading bias) or the site's
  /// (steel): within the reference's 95 % bound it may be the reference's, beyond it
  /// the heading at this site is wrong and the checks must say so.
  double site_bias_deg{0};
  double calibration_allowance_deg{0};  ///< QualityLimits::calibration_heading_error_deg
  /// mean |e| limit: sqrt(m² + T²), m = E|N(site_bias, σ_ψ)| (the folded normal's
  /// mean, √(2/π)·σ_ψ without a bias); a calibration error T adds about in quadrature.
  double mean_limit_deg{0};
  /// p95 |e| limit: |site_bias| + 1.96·σ_ψ + T (the p95 of |N(b, σ)| is ≤ |b| + 1.96σ).
  double p95_limit_deg{0};
  /// RMS heading error per sample expected of a correct calibration (°):
  /// sqrt(σ_ψ² + site_bias²), the calibration's own σ not included.
  double rms_deg() const { return std::hypot(per_sample_sigma_deg, site_bias_deg); }
};

/// Mean of |x| for x ~ N(mu, sigma) (the folded normal), sigma ≥ 0.
inline double folded_normal_mean(double mu, double sigma) {
  const double a = std::abs(mu);
  if (!(sigma > 0)) return a;
  const double z = a / sigma;
  return sigma * std::sqrt(2.0 / pi<double>()) * std::exp(-0.5 * z * z) + a * std::erf(z / std::sqrt(2.0));
}

/// The heading budget of `st` under `limits` (a reference σ NaN or ≤ 0 counts as 1°).
template <class Scalar> HeadingBudget heading_budget(const QualityStats& st, const QualityLimits<Scalar>& limits) {
  HeadingBudget b;
  const double ref = static_cast<double>(limits.reference_heading_sigma_deg);
  b.reference_sigma_deg = std::isfinite(ref) && ref > 0 ? ref : QualityLimits<Scalar>::nominal_reference_heading_sigma_deg;
  const Vector3<double>& m = st.model_field_ned_uT;
  const double H = std::hypot(m.x(), m.y());
  b.field_sigma_deg = H > 0 ? rad_to_deg(std::atan(st.dip_residual_sigma_uT / H)) : 0.0;
  const double tau = static_cast<double>(limits.timing_error_s);
  b.timing_sigma_deg = std::isfinite(tau) ? std::abs(tau) * st.yaw_rate_rms_deg_s : 0.0;
  b.per_sample_sigma_deg = std::hypot(std::hypot(b.reference_sigma_deg, b.field_sigma_deg), b.timing_sigma_deg);
  const double shift = std::isfinite(st.local_declination_shift_deg) ? st.local_declination_shift_deg : 0.0;
  const double bound = 1.96 * b.reference_sigma_deg;
  b.site_bias_deg = std::max(-bound, std::min(bound, shift));
  const double T = static_cast<double>(limits.calibration_heading_error_deg);
  b.calibration_allowance_deg = std::isfinite(T) && T > 0 ? T : 0.0;
  const double s = b.per_sample_sigma_deg, fm = folded_normal_mean(b.site_bias_deg, s);
  b.mean_limit_deg = std::hypot(fm, b.calibration_allowance_deg);
  b.p95_limit_deg = std::abs(b.site_bias_deg) + 1.96 * s + b.calibration_allowance_deg;
  return b;
}

/// The reference tilt noise that a fit's residuals show (estimate_reference_tilt()).
struct ReferenceTiltEstimate {
  double sigma_deg{0};  ///< white-noise σ of the reference pitch/roll (°); 0 when none shows
  /// across − 2 × along − (σ_ψ·H)² (µT²): the across-field variance left to the tilt
  double excess_uT2{0};
  double stderr_uT2{0};     ///< its standard error (µT², samples taken as independent)
  bool significant{false};  ///< excess above 2 standard errors and the noise anisotropy bound, σ ≤ the largest allowed
};

/// Estimates the reference tilt noise from the residual statistics of a fit.
/// An attitude error rotates the field: about north or east by σ each, it moves
/// the field across itself with variance σ²·(F² + Z²) (|e_N × F|² + |e_E × F|²);
/// about down by σ_ψ (the stated reference heading σ), σ_ψ²·H². Sensor noise is
/// alike in every direction, so the two across components get twice the along
/// variance. Hence σ² = (across − 2·along − σ_ψ²·H²)/(F² + Z²) (F the mean model
/// field). Whatever else turns the field across itself (a time lag during rotation,
/// direction variations of the local field) counts too: it is noise in the
/// regressor as well. Intensity variations enter only the along part and make the
/// estimate smaller.
///
/// Significant when the excess is above both 2 standard errors and what unequal
/// sensor noise on the three axes can fake: with per-axis noise variances within
/// a factor noise_variance_ratio (default 2: σ within √2, as the gains and noise
/// floors of one chip's axes differ), across − 2 × along reaches
/// 2·(ratio − 1) × the along variance for the worst alignment of the field with
/// the axes. And up to max_sigma_deg (5°: the correction is first order in the
/// angle; a larger excess is a disturbance or a lag, which the checks and the
/// time-offset estimate judge instead).
inline ReferenceTiltEstimate estimate_reference_tilt(const QualityStats& st, double reference_heading_sigma_deg,
                                                     double noise_variance_ratio = 2.0, double max_sigma_deg = 5.0) {
  ReferenceTiltEstimate e;
  const Vector3<double>& m = st.model_field_ned_uT;
  const double F2 = m.squaredNorm(), Z2 = m.z() * m.z(), H2 = F2 - Z2;
  const double sh = std::isfinite(reference_heading_sigma_deg) ? deg_to_rad(std::max(0.0, reference_heading_sigma_deg)) : 0.0;
  if (st.heading_samples < 2 || !(F2 > 0)) return e;
  e.excess_uT2 = st.across_residual_var_uT2 - 2 * st.along_residual_var_uT2 - sh * sh * H2;
  e.stderr_uT2 = st.across_excess_stderr_uT2;
  if (!(e.excess_uT2 > 0) || !std::isfinite(e.excess_uT2)) return e;
  e.sigma_deg = rad_to_deg(std::sqrt(e.excess_uT2 / (F2 + Z2)));
  const double anisotropy_uT2 = 2 * std::max(0.0, noise_variance_ratio - 1) * st.along_residual_var_uT2;
  e.significant = e.excess_uT2 > std::max(2 * e.stderr_uT2, anisotropy_uT2) && e.sigma_deg <= max_sigma_deg;
  return e;
}

/// The local-field allowance's 1σ in intensity (µT) and inclination (°) for the
/// model field m (NED, µT): σ_F² = (σ_h·H/F)² + (σ_d·Z/F)², σ_I = sqrt((σ_h·Z/F)² + (σ_d·H/F)²)/F.
template <class Scalar>
void local_field_allowance(const Vector3<double>& m, const QualityLimits<Scalar>& l, double& sigma_F_uT,
                           double& sigma_I_deg) {
  const double F = m.norm(), H = std::hypot(m.x(), m.y()), Z = std::abs(m.z());
  const double sh = std::max(0.0, static_cast<double>(l.local_horizontal_sigma_uT));
  const double sd = std::max(0.0, static_cast<double>(l.local_vertical_sigma_uT));
  sigma_F_uT = sigma_I_deg = 0;
  if (!(F > 0) || !std::isfinite(sh) || !std::isfinite(sd)) return;
  sigma_F_uT = std::hypot(sh * H / F, sd * Z / F);
  sigma_I_deg = rad_to_deg(std::hypot(sh * Z / F, sd * H / F) / F);
}

namespace detail {

/// printf into a std::string (C locale: the library never calls setlocale).
template <class... Args> std::string format(const char* fmt, Args... args) {
  char buf[512];
  const int n = std::snprintf(buf, sizeof buf, fmt, args...);
  if (n < 0) return std::string();
  return std::string(buf, static_cast<std::size_t>(n) < sizeof buf ? static_cast<std::size_t>(n) : sizeof buf - 1);
}

/// A check from value/limit; `what` and `remedy` form the message. `fmt_value` is the
/// printf format of the value (e.g. "%.1f"); the limit is printed with %g.
inline QualityCheck make_check(const char* name, double value, double limit, CheckBound bound,
                               const char* unit, const char* unit_sym, QualityReason fail_reason,
                               const char* what, const char* fmt_value, const std::string& remedy) {
  QualityCheck c;
  c.name = name;
  const bool finite = std::isfinite(value) && std::isfinite(limit);
  c.value = std::isfinite(value) ? value : 0.0;
  c.limit = std::isfinite(limit) ? limit : 0.0;
  c.bound = bound;
  c.unit = unit;
  c.passed = finite && (bound == CheckBound::maximum ? value <= limit : value >= limit);
  c.reason = c.passed ? QualityReason::ok : (finite ? fail_reason : QualityReason::invalid_input);
  const char* ok_op = bound == CheckBound::maximum ? "\xE2\x89\xA4" : "\xE2\x89\xA5";  // ≤ ≥
  const char* bad_op = bound == CheckBound::maximum ? ">" : "<";
  char vbuf[64];
  std::snprintf(vbuf, sizeof vbuf, fmt_value, c.value);
  if (!finite) {
    c.message = format("%s is not a number; check the input for NaN/Inf values", what);
  } else if (c.passed) {
    c.message = format("%s %s%s %s %g%s", what, vbuf, unit_sym, ok_op, c.limit, unit_sym);
  } else {
    c.message = format("%s %s%s %s %g%s allowed; %s", what, vbuf, unit_sym, bad_op, c.limit, unit_sym, remedy.c_str());
  }
  return c;
}

/// A failed data check that could not be evaluated (no samples / no heading).
inline QualityCheck missing_check(const char* name, double limit, const char* unit, QualityReason reason,
                                  const char* message) {
  QualityCheck c;
  c.name = name;
  c.value = 0.0;
  c.limit = std::isfinite(limit) ? limit : 0.0;
  c.unit = unit;
  c.passed = false;
  c.reason = reason;
  c.message = message;
  return c;
}

}  // namespace detail

/// Limit (°) on the calibration's own heading σ at tilts up to
/// heading_sigma_tilt_deg: max_heading_sigma_deg, raised to the data's per-sample
/// heading noise (heading_budget()) where that is larger — a calibration σ at the
/// noise adds at most 41 % to a heading's error. One limit for the heading_sigma
/// check, the coverage rescue of a short tilt span and the envelope's trusted tilt
/// (calibrate.hpp). Without valid heading samples: max_heading_sigma_deg.
/// @param st the statistics of the calibration samples (QualityAccumulator::stats())
/// @param limits max_heading_sigma_deg and the budget's terms
template <class Scalar> double heading_sigma_limit_deg(const QualityStats& st, const QualityLimits<Scalar>& limits) {
  const double base = static_cast<double>(limits.max_heading_sigma_deg);
  const bool have = st.samples >= limits.min_samples && st.samples > 0 && st.heading_samples > 0;
  return have ? std::max(base, heading_budget(st, limits).per_sample_sigma_deg) : base;
}

/// Runs every check on a calibration: its parameters, the statistics accumulated
/// over the calibration samples, and the fit's own figures.
/// @param acc the accumulator that saw the calibration samples (its calibration is checked)
/// @param fit residual RMS (µT) and predicted heading uncertainty (°) from the solver;
///        a missing figure leaves its check out
/// @param limits the limits (defaults: docs/design/quality.md)
/// @return the report; checks in this order: samples, scale_min, scale_max,
///         soft_iron_handedness, bias, heading_mean_abs, heading_p95, intensity_diff,
///         inclination_diff, horizontal_diff_rms, vertical_diff_rms, [residual_rms],
///         [heading_sigma]. Never throws; no value is NaN.
template <class Scalar>
QualityReport evaluate_quality(const QualityAccumulator<Scalar>& acc, const FitSummary<Scalar>& fit = {},
                               const QualityLimits<Scalar>& limits = {}) {
  using detail::make_check;
  using detail::missing_check;
  QualityReport r;
  r.checks.reserve(13);
  const QualityStats st = acc.stats();
  const Calibration<Scalar>& cal = acc.calibration();
  const auto L = [](Scalar v) { return static_cast<double>(v); };

  {
    QualityCheck c = make_check("samples", static_cast<double>(st.samples), static_cast<double>(limits.min_samples),
                                CheckBound::minimum, "samples", "", QualityReason::too_few_samples,
                                "valid calibration samples", "%.0f",
                                "record a longer walk and check the log for NaN values or a zero model field");
    r.checks.push_back(std::move(c));
  }

  // Scale factors γ: the reciprocals of the soft-iron singular values (for a
  // diagonal soft iron exactly |1/diag|; for affine the principal scale factors).
  const Matrix3<double> W = cal.soft_iron.template cast<double>();
  const char* singular_msg =
      "the soft-iron matrix is singular (an axis has zero gain): the fit is degenerate; record more attitude "
      "variation and check the magnetometer columns";
  if (!detail::all_finite(W)) {
    const char* msg = "the soft-iron matrix has NaN/Inf entries; the fit failed";
    r.checks.push_back(missing_check("scale_min", L(limits.min_scale), "", QualityReason::invalid_input, msg));
    r.checks.push_back(missing_check("scale_max", L(limits.max_scale), "", QualityReason::invalid_input, msg));
    r.checks.push_back(missing_check("soft_iron_handedness", 0.0, "", QualityReason::invalid_input, msg));
  } else {
    Matrix3<double> U, V;
    Vector3<double> sv;  // descending
    detail::svd_jacobi(W.data(), 3, U.data(), sv.data(), V.data());  // W is finite
    const double det = W.determinant();
    if (!(sv(2) > 0.0) || det == 0.0) {
      r.checks.push_back(missing_check("scale_min", L(limits.min_scale), "", QualityReason::scale_too_small,
                                       singular_msg));
      r.checks.push_back(missing_check("scale_max", L(limits.max_scale), "", QualityReason::scale_too_large,
                                       singular_msg));
      r.checks.push_back(missing_check("soft_iron_handedness", 0.0, "", QualityReason::soft_iron_reflection,
                                       singular_msg));
    } else {
      r.checks.push_back(make_check("scale_min", 1.0 / sv(0), L(limits.min_scale), CheckBound::minimum, "", "",
                                    QualityReason::scale_too_small, "smallest scale factor", "%.3f",
                                    std::string("check the unit of the magnetometer column (µT, not mG or nT) or raise ") +
                                        limits.name_of(QualitySetting::min_scale)));
      r.checks.push_back(make_check("scale_max", 1.0 / sv(2), L(limits.max_scale), CheckBound::maximum, "", "",
                                    QualityReason::scale_too_large, "largest scale factor", "%.3f",
                                    std::string("check the unit of the magnetometer column (µT, not mG or nT) or raise ") +
                                        limits.name_of(QualitySetting::max_scale)));
      // det > 0 required (a proper rotation-like map); the limit is 0 and det ≠ 0 here.
      r.checks.push_back(make_check("soft_iron_handedness", det, 0.0, CheckBound::minimum, "", "",
                                    QualityReason::soft_iron_reflection, "soft-iron determinant", "%.3f",
                                    "the calibration mirrors an axis: check the magnetometer axis mapping "
                                    "(body x forward, y right, z down)"));
    }
  }
  r.checks.push_back(make_check("bias", static_cast<double>(cal.bias_uT.template cast<double>().norm()),
                                L(limits.max_bias_uT), CheckBound::maximum, "uT", " µT",
                                QualityReason::bias_too_large, "hard-iron bias magnitude", "%.1f",
                                std::string("check the magnetometer unit, move the sensor away from magnets or steel "
                                            "on the device, or raise ") +
                                    limits.name_of(QualitySetting::max_bias)));

  const bool have = st.samples >= limits.min_samples && st.samples > 0;
  const bool have_heading = st.heading_samples > 0;
  const char* no_samples = "not evaluated: no valid calibration samples";
  const char* no_heading = "not evaluated: no sample has a reference heading; the heading checks need one";
  if (have && have_heading) {
    // Explicit limits as given (widened for a worse reference); else the budget.
    const HeadingBudget hb = heading_budget(st, limits);
    const bool mean_given = limits.max_heading_mean_deg > 0, p95_given = limits.max_heading_p95_deg > 0;
    const double mean_limit = mean_given ? effective_heading_mean_limit_deg(limits) : hb.mean_limit_deg;
    const double p95_limit = p95_given ? effective_heading_p95_limit_deg(limits) : hb.p95_limit_deg;
    r.checks.push_back(make_check("heading_mean_abs", st.heading_mean_abs_deg, mean_limit,
                                  CheckBound::maximum, "deg", "°", QualityReason::heading_mean_too_large,
                                  "calibrated heading mean error", "%.1f",
                                  std::string("check the reference heading for a bias, recalibrate away from steel "
                                              "structures, state a noisier reference with ") +
                                      limits.name_of(QualitySetting::reference_heading_sigma) + ", or raise " +
                                      limits.name_of(QualitySetting::max_heading_mean)));
    r.checks.push_back(make_check("heading_p95", st.heading_p95_deg, p95_limit,
                                  CheckBound::maximum, "deg", "°", QualityReason::heading_p95_too_large,
                                  "calibrated heading p95 error", "%.1f",
                                  std::string("recalibrate away from steel structures, state a noisier reference with ") +
                                      limits.name_of(QualitySetting::reference_heading_sigma) + ", or raise " +
                                      limits.name_of(QualitySetting::max_heading_p95)));
    std::string budget = detail::format(
        " (error budget: per-sample sigma %.2f° = reference %.2f° (+) field %.2f° [dip-direction residual %.2f uT "
        "over H %.1f uT]",
        hb.per_sample_sigma_deg, hb.reference_sigma_deg, hb.field_sigma_deg, st.dip_residual_sigma_uT,
        std::hypot(st.model_field_ned_uT.x(), st.model_field_ned_uT.y()));
    if (hb.timing_sigma_deg > 0)
      budget += detail::format(" (+) timing %.2f° [%.0f ms × yaw rate %.0f°/s RMS]", hb.timing_sigma_deg,
                               1000 * std::abs(L(limits.timing_error_s)), st.yaw_rate_rms_deg_s);
    if (st.local_declination_shift_deg != 0)
      budget += detail::format(", site bias %+.2f° [the fitted local field turns north by %+.2f° against the model; "
                               "up to 1.96 x the reference sigma is allowed]",
                               hb.site_bias_deg, st.local_declination_shift_deg);
    budget += detail::format(", plus %.1f° allowed for the calibration)", hb.calibration_allowance_deg);
    if (!mean_given) r.checks[r.checks.size() - 2].message += budget;
    if (!p95_given) r.checks[r.checks.size() - 1].message += budget;
    if (detail::excess_reference_variance_deg2(limits) > 0 && (mean_given || p95_given)) {
      const std::string note = detail::format(" (limits %g° and %g° widened for a reference heading sigma of %g°)",
                                              L(limits.max_heading_mean_deg), L(limits.max_heading_p95_deg),
                                              L(limits.reference_heading_sigma_deg));
      if (mean_given) r.checks[r.checks.size() - 2].message += note;
      if (p95_given) r.checks[r.checks.size() - 1].message += note;
    }
  } else {
    const QualityReason why = have ? QualityReason::no_reference_heading : QualityReason::too_few_samples;
    const char* msg = have ? no_heading : no_samples;
    r.checks.push_back(missing_check("heading_mean_abs", L(limits.max_heading_mean_deg), "deg", why, msg));
    r.checks.push_back(missing_check("heading_p95", L(limits.max_heading_p95_deg), "deg", why, msg));
  }
  if (have) {
    double sF = 0, sI = 0;
    local_field_allowance(st.model_field_ned_uT, limits, sF, sI);
    const double il = std::hypot(L(limits.max_intensity_diff_uT), 3 * sF);
    const double nl = std::hypot(L(limits.max_inclination_diff_deg), 3 * sI);
    r.checks.push_back(make_check("intensity_diff", std::abs(st.intensity_diff_uT), il,
                                  CheckBound::maximum, "uT", " µT", QualityReason::intensity_mismatch,
                                  "calibrated field intensity differs from the model by", "%.1f",
                                  std::string("check the model date and location and the magnetometer unit, recalibrate "
                                              "away from steel structures, or raise ") +
                                      limits.name_of(QualitySetting::max_intensity_diff) + " or " +
                                      limits.name_of(QualitySetting::local_field_sigma)));
    r.checks.push_back(make_check("inclination_diff", std::abs(st.inclination_diff_deg), nl,
                                  CheckBound::maximum, "deg", "°", QualityReason::inclination_mismatch,
                                  "calibrated field inclination differs from the model by", "%.1f",
                                  std::string("check pitch/roll (axis mapping, accelerometer alignment), recalibrate away "
                                              "from steel structures, or raise ") +
                                      limits.name_of(QualitySetting::max_inclination_diff) + " or " +
                                      limits.name_of(QualitySetting::local_field_sigma)));
    if (sF > 0) {
      const std::string note = detail::format(
          " (limits %g µT and %g° widened for a local field allowance of %g µT horizontal, %g µT down: 3 sigma "
          "%.1f µT in intensity, %.1f° in inclination)",
          L(limits.max_intensity_diff_uT), L(limits.max_inclination_diff_deg), L(limits.local_horizontal_sigma_uT),
          L(limits.local_vertical_sigma_uT), 3 * sF, 3 * sI);
      r.checks[r.checks.size() - 2].message += note;
      r.checks[r.checks.size() - 1].message += note;
    }
  } else {
    r.checks.push_back(missing_check("intensity_diff", L(limits.max_intensity_diff_uT), "uT",
                                     QualityReason::too_few_samples, no_samples));
    r.checks.push_back(missing_check("inclination_diff", L(limits.max_inclination_diff_deg), "deg",
                                     QualityReason::too_few_samples, no_samples));
  }
  if (have && have_heading) {
    r.checks.push_back(make_check("horizontal_diff_rms", st.horizontal_diff_rms_uT, L(limits.max_horizontal_diff_uT),
                                  CheckBound::maximum, "uT", " µT", QualityReason::horizontal_mismatch,
                                  "RMS north/east difference between the calibrated field and the model", "%.1f",
                                  std::string("check the reference heading and the model's declination, recalibrate away "
                                              "from steel structures, or raise ") +
                                      limits.name_of(QualitySetting::max_horizontal_diff)));
  } else {
    r.checks.push_back(missing_check("horizontal_diff_rms", L(limits.max_horizontal_diff_uT), "uT",
                                     have ? QualityReason::no_reference_heading : QualityReason::too_few_samples,
                                     have ? no_heading : no_samples));
  }
  if (have) {
    r.checks.push_back(make_check("vertical_diff_rms", st.vertical_diff_rms_uT, L(limits.max_vertical_diff_uT),
                                  CheckBound::maximum, "uT", " µT", QualityReason::vertical_mismatch,
                                  "RMS down difference between the calibrated field and the model", "%.1f",
                                  std::string("check pitch/roll and the model date and location, recalibrate away from "
                                              "steel structures, or raise ") +
                                      limits.name_of(QualitySetting::max_vertical_diff)));
  } else {
    r.checks.push_back(missing_check("vertical_diff_rms", L(limits.max_vertical_diff_uT), "uT",
                                     QualityReason::too_few_samples, no_samples));
  }
  if (fit.residual_rms_uT) {
    r.checks.push_back(make_check("residual_rms", L(*fit.residual_rms_uT), L(limits.max_residual_rms_uT),
                                  CheckBound::maximum, "uT", " µT", QualityReason::residual_too_large,
                                  "fit residual RMS", "%.2f",
                                  std::string("the error model does not explain the data: try the affine fit, recalibrate "
                                              "away from steel structures, or raise ") +
                                      limits.name_of(QualitySetting::max_residual_rms)));
  }
  if (fit.heading_sigma_deg) {
    const double lim = heading_sigma_limit_deg(st, limits);
    r.checks.push_back(make_check("heading_sigma", L(*fit.heading_sigma_deg), lim, CheckBound::maximum, "deg", "°",
                                  QualityReason::heading_uncertainty_too_large,
                                  "predicted heading uncertainty of the calibration at tilts up to 20°", "%.2f",
                                  std::string("turn through a wider heading range and tilt more while calibrating, or raise ") +
                                      limits.name_of(QualitySetting::max_heading_sigma)));
    if (lim > L(limits.max_heading_sigma_deg))
      r.checks.back().message += detail::format(" (limit %g° raised to the per-sample heading noise %.2f° of these data)",
                                                L(limits.max_heading_sigma_deg), lim);
  }
  return r;
}

/// Batch form: accumulates `samples` with `calibration` and runs evaluate_quality().
/// @param calibration the calibration under test
/// @param samples the calibration samples (mag_raw_uT µT body, q_nb, field_ned_uT µT)
/// @param fit, limits as for evaluate_quality()
template <class Scalar>
QualityReport check_quality(const Calibration<Scalar>& calibration, const std::vector<Sample<Scalar>>& samples,
                            const FitSummary<Scalar>& fit = {}, const QualityLimits<Scalar>& limits = {}) {
  QualityAccumulator<Scalar> acc(calibration);
  for (const Sample<Scalar>& s : samples) acc.add(s);
  return evaluate_quality(acc, fit, limits);
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty; precompiled.hpp).
#define MAGCAL_QUALITY_INSTANCES(EXTERN, S) \
  EXTERN template class QualityAccumulator<S>; \
  EXTERN template QualityReport evaluate_quality(const QualityAccumulator<S>&, const FitSummary<S>&, const QualityLimits<S>&); \
  EXTERN template QualityReport check_quality(const Calibration<S>&, const std::vector<Sample<S>>&, const FitSummary<S>&, const QualityLimits<S>&);
MAGCAL_EXTERN_INSTANCES(MAGCAL_QUALITY_INSTANCES)

}  // namespace magcal
