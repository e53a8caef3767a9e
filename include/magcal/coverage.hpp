#pragma once
/// @file coverage.hpp
/// @brief Attitude coverage of a calibration data set (heading, pitch and roll
/// spans, O(1) memory) and the heading uncertainty predicted from a parameter
/// covariance, so that "enough data" can be decided either by angle thresholds
/// (the paper: heading ≥ 70°, pitch ≥ 20°, roll ≥ 20°) or by observability.
///
/// Frames and angles: frames.hpp (ZYX heading/pitch/roll of q_nb, body→NED).
/// Spans: heading and roll are circular — the span is 360° minus the largest
/// empty gap of 1° bins, minus one bin (so 350°→10° is a 20° span and a single
/// sample has span 0); pitch is linear (max − min).

#include "magcal/calibration.hpp"
#include "magcal/frames.hpp"
#include "magcal/heading.hpp"
#include "magcal/status.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace magcal {

/// Coverage criteria (defaults from the paper; all configurable).
template <class Scalar> struct CoverageThresholds {
  Scalar min_heading_span_deg{70};  ///< required span of reference headings (deg; paper: 70–90° turn)
  Scalar min_pitch_span_deg{20};    ///< required max − min pitch (deg)
  Scalar min_roll_span_deg{20};     ///< required span of roll (deg)
  long min_samples{20};             ///< required number of samples
};

/// Which criteria pass and by how much.
template <class Scalar> struct CoverageReport {
  Status status{Status::insufficient_coverage};  ///< ok when every criterion passes
  std::string reason;  ///< e.g. "heading span 41° < 70° required"; empty when ok
  long n_samples{0};           ///< samples seen
  Scalar heading_span_deg{0};  ///< span of the occupied 1° heading bins on the circle (deg)
  Scalar pitch_span_deg{0};    ///< pitch_max_deg − pitch_min_deg (deg)
  Scalar roll_span_deg{0};     ///< span of the occupied 1° roll bins on the circle (deg)
  ///@{
  /// Smallest and largest pitch seen (deg).
  Scalar pitch_min_deg{0}, pitch_max_deg{0};
  ///@}
  ///@{
  /// Per criterion (samples, heading, pitch, roll): it meets its threshold (CoverageThresholds).
  bool samples_ok{false}, heading_ok{false}, pitch_ok{false}, roll_ok{false};
  ///@}
  /// True when status is Status::ok.
  bool ok() const { return status == Status::ok; }
};

namespace detail {
/// Span of occupied bins on a circle of n bins of width w (degrees).
template <class Scalar, std::size_t N> Scalar circular_span_deg(const std::array<std::uint8_t, N>& bins) {
  std::size_t occupied = 0, first = N;
  for (std::size_t i = 0; i < N; ++i)
    if (bins[i]) { ++occupied; if (first == N) first = i; }
  if (occupied == 0) return Scalar(0);
  // Largest run of empty bins, walking once around from an occupied bin.
  std::size_t gap = 0, run = 0;
  for (std::size_t k = 1; k <= N; ++k) {
    if (bins[(first + k) % N]) { gap = std::max(gap, run); run = 0; }
    else ++run;
  }
  const Scalar w = Scalar(360) / Scalar(N);
  const Scalar span = Scalar(360) - Scalar(gap + 1) * w;
  return span > Scalar(0) ? span : Scalar(0);
}
inline std::string fmt_deg(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.0f°", v);
  return b;
}
}  // namespace detail

/// Streams attitudes into 1° heading and roll bins and a pitch range.
/// O(1) memory (720 bytes), no allocation. The circular spans are cached and
/// recomputed only after a bin became occupied (the online calibrator asks for
/// them on every sample; a scan of 360 bins costs about 1 µs). Because of that
/// cache, const accessors must not be called from several threads at once.
template <class Scalar> class CoverageAccumulator {
 public:
  static constexpr std::size_t kBins = 360;  ///< bins per circle (1° each) for heading and roll

  /// Adds one attitude (body→NED). Heading counts only when has_reference_heading;
  /// heading and roll are skipped beyond |pitch| > 85°, where they are not separable.
  void add(const Quaternion<Scalar>& q_nb, bool has_reference_heading = true) {
    const EulerAngles<Scalar> e = euler_from_quaternion(q_nb);
    if (!std::isfinite(e.heading_rad) || !std::isfinite(e.pitch_rad) || !std::isfinite(e.roll_rad)) return;
    const Scalar p = rad_to_deg(e.pitch_rad);
    if (n_ == 0) { pmin_ = pmax_ = p; }
    pmin_ = std::min(pmin_, p);
    pmax_ = std::max(pmax_, p);
    ++n_;
    if (std::abs(p) > Scalar(85)) return;
    if (has_reference_heading) {
      std::uint8_t& h = heading_[bin(rad_to_deg(e.heading_rad))];
      if (!h) { h = 1; heading_dirty_ = true; }
    }
    std::uint8_t& r = roll_[bin(rad_to_deg(e.roll_rad))];
    if (!r) { r = 1; roll_dirty_ = true; }
  }

  long samples() const { return n_; }  ///< attitudes added (finite ones)
  /// Span of the occupied heading bins on the circle (deg): 360° minus the largest empty gap
  /// (cached: recomputed only after a bin first fills; not safe to call from several threads).
  Scalar heading_span_deg() const {
    if (heading_dirty_) { heading_span_ = detail::circular_span_deg<Scalar>(heading_); heading_dirty_ = false; }
    return heading_span_;
  }
  /// Span of the occupied roll bins on the circle (deg), as for heading.
  Scalar roll_span_deg() const {
    if (roll_dirty_) { roll_span_ = detail::circular_span_deg<Scalar>(roll_); roll_dirty_ = false; }
    return roll_span_;
  }
  /// Largest − smallest pitch seen (deg); 0 before the first sample.
  Scalar pitch_span_deg() const { return n_ ? pmax_ - pmin_ : Scalar(0); }

  /// Checks the spans against the thresholds; the reason names every failing
  /// criterion and by how much.
  CoverageReport<Scalar> report(const CoverageThresholds<Scalar>& t) const {
    CoverageReport<Scalar> r;
    r.n_samples = n_;
    r.heading_span_deg = heading_span_deg();
    r.pitch_span_deg = pitch_span_deg();
    r.roll_span_deg = roll_span_deg();
    r.pitch_min_deg = n_ ? pmin_ : Scalar(0);
    r.pitch_max_deg = n_ ? pmax_ : Scalar(0);
    r.samples_ok = n_ >= t.min_samples;
    r.heading_ok = r.heading_span_deg >= t.min_heading_span_deg;
    r.pitch_ok = r.pitch_span_deg >= t.min_pitch_span_deg;
    r.roll_ok = r.roll_span_deg >= t.min_roll_span_deg;
    auto add = [&r](const std::string& s) { r.reason += (r.reason.empty() ? "" : "; ") + s; };
    if (!r.samples_ok) add(std::to_string(n_) + " samples < " + std::to_string(t.min_samples) + " required");
    if (!r.heading_ok)
      add("heading span " + detail::fmt_deg(double(r.heading_span_deg)) + " < " +
          detail::fmt_deg(double(t.min_heading_span_deg)) + " required");
    if (!r.pitch_ok)
      add("pitch span " + detail::fmt_deg(double(r.pitch_span_deg)) + " < " +
          detail::fmt_deg(double(t.min_pitch_span_deg)) + " required");
    if (!r.roll_ok)
      add("roll span " + detail::fmt_deg(double(r.roll_span_deg)) + " < " +
          detail::fmt_deg(double(t.min_roll_span_deg)) + " required");
    r.status = r.reason.empty() ? Status::ok : (r.samples_ok ? Status::insufficient_coverage : Status::too_few_samples);
    return r;
  }

 private:
  static std::size_t bin(Scalar deg) {
    const Scalar w = wrap_360_deg(deg);
    std::size_t b = static_cast<std::size_t>(w);
    return b >= kBins ? kBins - 1 : b;
  }
  std::array<std::uint8_t, kBins> heading_{};
  std::array<std::uint8_t, kBins> roll_{};
  Scalar pmin_{0}, pmax_{0};
  long n_{0};
  // Span cache (see the class comment); an empty accumulator has span 0.
  mutable Scalar heading_span_{0}, roll_span_{0};
  mutable bool heading_dirty_{false}, roll_dirty_{false};
};

// ---- heading uncertainty from the parameter covariance -------------------------

/// The attitudes at which heading errors are evaluated ("standard evaluation
/// attitudes"): `headings` equally spaced headings from 0°, each level and tilted
/// by ±tilt_deg in pitch and ±tilt_deg in roll (5 tilts per heading; 40 by default).
/// This is the use domain of a hand-held or vehicle compass, not the calibration walk.
template <class Scalar> struct EvaluationAttitudes {
  int headings{8};      ///< number of equally spaced headings (from 0°)
  Scalar tilt_deg{10};  ///< pitch and roll tilt of the tilted attitudes (deg)
  int count() const { return headings * 5; }  ///< number of attitudes: headings × 5
  /// Attitude j (0 ≤ j < count()), body→NED.
  Quaternion<Scalar> attitude(int j) const {
    static const int tp[5][2] = {{0, 0}, {1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    const int h = j / 5, t = j % 5;
    const Scalar hd = Scalar(360) * Scalar(h) / Scalar(headings);
    return quaternion_from_euler(EulerAngles<Scalar>{deg_to_rad(hd), deg_to_rad(Scalar(tp[t][0]) * tilt_deg),
                                                     deg_to_rad(Scalar(tp[t][1]) * tilt_deg)});
  }
};

/// Parameter vector θ of a calibration: soft_iron row-major (9), then bias (3).
template <class Scalar> using CalibrationCovariance = Eigen::Matrix<Scalar, 12, 12>;

/// Gradient of the heading error (radians) w.r.t. θ = (soft_iron row-major, bias)
/// at attitude q_nb in field field_ned (µT), evaluated at the raw reading the
/// calibrated sensor would give there (h' = soft_iron⁻¹ h + bias). From
/// heading_error(): ψ_err = D − atan2(n_y, n_x), n = R_b^l · soft_iron (h' − bias).
template <class Scalar>
Eigen::Matrix<Scalar, 12, 1> heading_gradient(const Calibration<Scalar>& cal, const Quaternion<Scalar>& q_nb,
                                              const Vector3<Scalar>& field_ned) {
  const Matrix3<Scalar> Rnb = q_nb.normalized().toRotationMatrix();
  const Vector3<Scalar> h = Rnb.transpose() * field_ned;
  const Vector3<Scalar> u = cal.soft_iron.inverse() * h;  // raw − bias
  const Vector3<Scalar> n = Rnb * h;
  const Scalar H2 = n.x() * n.x() + n.y() * n.y();
  Eigen::Matrix<Scalar, 12, 1> g = Eigen::Matrix<Scalar, 12, 1>::Zero();
  if (!(H2 > 0)) return g;
  const Vector3<Scalar> g_ned(n.y() / H2, -n.x() / H2, Scalar(0));
  const Vector3<Scalar> g_b = Rnb.transpose() * g_ned;  // dψ/d(calibrated field)
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) g(3 * i + k) = g_b(i) * u(k);
  g.template tail<3>() = -cal.soft_iron.transpose() * g_b;
  return g;
}

/// Predicted heading error variances (rad²) at the evaluation attitudes:
/// var_j = ∇ψ_jᵀ Σ_θ ∇ψ_j. Writes them to var_out (size ev.count(), caller-owned,
/// may be null) and returns their mean. Σ_θ in (dimensionless, µT) units of θ.
template <class Scalar>
Scalar predicted_heading_variance(const Calibration<Scalar>& cal, const CalibrationCovariance<Scalar>& cov,
                                  const Vector3<Scalar>& field_ned, const EvaluationAttitudes<Scalar>& ev,
                                  Scalar* var_out = nullptr) {
  Scalar sum = 0;
  const int n = ev.count();
  for (int j = 0; j < n; ++j) {
    const Eigen::Matrix<Scalar, 12, 1> g = heading_gradient(cal, ev.attitude(j), field_ned);
    const Scalar v = std::max(Scalar(0), Scalar(g.dot(cov * g)));
    if (var_out) var_out[j] = v;
    sum += v;
  }
  return n ? sum / Scalar(n) : Scalar(0);
}

/// Predicted RMS heading error (degrees) at the evaluation attitudes from the
/// parameter covariance (1σ); see predicted_heading_variance.
template <class Scalar>
Scalar predicted_heading_sigma_deg(const Calibration<Scalar>& cal, const CalibrationCovariance<Scalar>& cov,
                                   const Vector3<Scalar>& field_ned,
                                   const EvaluationAttitudes<Scalar>& ev = EvaluationAttitudes<Scalar>()) {
  return rad_to_deg(std::sqrt(predicted_heading_variance(cal, cov, field_ned, ev)));
}

/// Heading error (radians) of calibration `cal` at attitude q_nb when the sensor
/// truly follows `truth` (e.g. the affine fit): ψ_err of cal.apply(h'), with h'
/// the raw reading that `truth` maps onto the model field.
template <class Scalar>
Scalar heading_difference(const Calibration<Scalar>& cal, const Calibration<Scalar>& truth,
                          const Quaternion<Scalar>& q_nb, const Vector3<Scalar>& field_ned) {
  const Vector3<Scalar> h = q_nb.normalized().conjugate() * field_ned;
  const Vector3<Scalar> raw = truth.soft_iron.inverse() * h + truth.bias;
  const Scalar D = declination_of(field_ned);
  return heading_error(cal.apply(raw), q_nb, D);
}

}  // namespace magcal
