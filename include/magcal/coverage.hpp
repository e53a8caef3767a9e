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
#include "magcal/small_dense.hpp"
#include "magcal/status.hpp"

#include <algorithm>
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
/// O(1) memory (under 1 kB), no allocation. The circular spans are cached and
/// recomputed only after a bin became occupied (the online calibrator asks for
/// them on every sample; a scan of 360 bins costs about 1 µs). Because of that
/// cache, const accessors must not be called from several threads at once.
template <class Scalar> class CoverageAccumulator {
 public:
  static constexpr std::size_t kBins = 360;  ///< bins per circle (1° each) for heading and roll

  /// Adds one attitude (body→NED). Heading counts only when has_reference_heading;
  /// heading and roll are skipped beyond |pitch| > 85°, where they are not separable.
  ///
  /// Same result as binning euler_from_quaternion(q_nb), cheaper: an angle is
  /// only computed (atan2) when the attitude could change something. A pitch
  /// strictly inside the range seen so far and inside ±85° (by more than
  /// angle_margin_rad(), tested with cross products) cannot move the range, and a
  /// heading or roll strictly inside the bin of the previous sample falls in that
  /// already occupied bin. The margin is far above the rounding of atan2 and of
  /// the tests, so skipping never changes a bin or an extreme.
  void add(const Quaternion<Scalar>& q_nb, bool has_reference_heading = true) {
    using std::abs;
    using std::sqrt;
    const Matrix3<Scalar> R = q_nb.normalized().toRotationMatrix();
    // The pitch as a direction (cos, sin), as euler_from_rotation computes it.
    const Scalar pc = sqrt(R(2, 1) * R(2, 1) + R(2, 2) * R(2, 2)), ps = -R(2, 0);
    const Direction pv{pc, ps};
    const Direction& up = edge_pitch_85(false);
    const Direction& down = edge_pitch_85(true);
    if (n_ > 0 && strictly_left_of(pmin_dir_, pv) && strictly_left_of(pv, pmax_dir_) && strictly_left_of(pv, up) &&
        strictly_left_of(down, pv)) {
      ++n_;  // inside the pitch range and within ±85°: nothing to update but the bins
    } else {
      const EulerAngles<Scalar> e = euler_from_rotation<Scalar>(R);
      if (!std::isfinite(e.heading_rad) || !std::isfinite(e.pitch_rad) || !std::isfinite(e.roll_rad)) return;
      const Scalar p = rad_to_deg(e.pitch_rad);
      if (n_ == 0 || p < pmin_) { pmin_ = p; pmin_dir_ = pv; }
      if (n_ == 0 || pmax_ < p) { pmax_ = p; pmax_dir_ = pv; }
      ++n_;
      if (abs(p) > Scalar(85)) return;
    }
    if (has_reference_heading) add_to_bin(heading_, last_heading_bin_, R(0, 0), R(1, 0), heading_dirty_);
    add_to_bin(roll_, last_roll_bin_, R(2, 2), R(2, 1), roll_dirty_);
  }

  /// The margin (rad) by which add() needs an angle strictly inside a range or
  /// bin to skip computing it: 4096 ε (9e-13 rad for double, 5e-4 rad for float).
  static constexpr Scalar angle_margin_rad() { return Scalar(4096) * Eigen::NumTraits<Scalar>::epsilon(); }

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
  /// A direction in a plane, (x, y) = |v| (cos θ, sin θ); need not be unit.
  struct Direction {
    Scalar x{1}, y{0};
  };
  /// Is b counter-clockwise of a by more than angle_margin_rad() (and by less than
  /// π − margin)? sin Δθ = cross / (|a| |b|), bounded with |v| ≤ |x| + |y|.
  static bool strictly_left_of(const Direction& a, const Direction& b) {
    using std::abs;
    const Scalar cross = a.x * b.y - a.y * b.x;
    return cross > angle_margin_rad() * (abs(a.x) + abs(a.y)) * (abs(b.x) + abs(b.y));
  }
  /// The direction of bin edge k (k°, 0 ≤ k ≤ kBins), computed once.
  static const Direction& bin_edge(std::size_t k) {
    static const std::array<Direction, kBins + 1> edges = [] {
      std::array<Direction, kBins + 1> t{};
      for (std::size_t i = 0; i <= kBins; ++i) {
        const Scalar a = deg_to_rad(Scalar(static_cast<int>(i)));
        t[i] = Direction{std::cos(a), std::sin(a)};
      }
      return t;
    }();
    return edges[k];
  }
  /// Is v strictly inside bin k (by more than the margin from both edges)?
  static bool strictly_inside_bin(std::size_t k, const Direction& v) {
    return strictly_left_of(bin_edge(k), v) && strictly_left_of(v, bin_edge(k + 1));
  }
  /// atan2(y, x) in degrees within about 1e-5 rad (Abramowitz & Stegun 4.4.49 on
  /// the octant), NaN for (0, 0). Only a guess for the bin: add_to_bin checks it.
  static Scalar approx_angle_deg(Scalar x, Scalar y) {
    using std::abs;
    const Scalar ax = abs(x), ay = abs(y);
    const Scalar lo = ax < ay ? ax : ay, hi = ax < ay ? ay : ax;
    const Scalar z = lo / hi, z2 = z * z;
    Scalar a = z * (Scalar(0.99997726) +
                    z2 * (Scalar(-0.33262347) +
                          z2 * (Scalar(0.19354346) +
                                z2 * (Scalar(-0.11643287) + z2 * (Scalar(0.05265332) + z2 * Scalar(-0.01172120))))));
    const Scalar half_pi = Scalar(1.57079632679489661923), pi = Scalar(3.14159265358979323846);
    if (ay > ax) a = half_pi - a;
    if (x < 0) a = pi - a;
    if (y < 0) a = -a;
    return rad_to_deg(a);
  }
  /// The direction of pitch +85° (down = false) or −85° in the (cos, sin) plane.
  static const Direction& edge_pitch_85(bool down) {
    static const Direction up{std::cos(deg_to_rad(Scalar(85))), std::sin(deg_to_rad(Scalar(85)))};
    static const Direction dn{up.x, -up.y};
    return down ? dn : up;
  }
  /// Marks the bin of the angle atan2(y, x) as occupied. `last` is the bin of the
  /// previous call (kBins: none): strictly inside it, the bin is known and full.
  static void add_to_bin(std::array<std::uint8_t, kBins>& bins, std::size_t& last, Scalar x, Scalar y,
                         bool& dirty) {
    const Direction v{x, y};
    if (last < kBins && strictly_inside_bin(last, v)) return;
    // A guess from a cheap arctangent, accepted only if the exact test confirms it.
    const Scalar guess = approx_angle_deg(x, y);
    if (std::isfinite(guess) && strictly_inside_bin(bin(guess), v)) {
      last = bin(guess);
    } else {
      using std::atan2;
      const Scalar a = atan2(y, x);
      if (!std::isfinite(a)) return;
      last = bin(rad_to_deg(a));
    }
    if (!bins[last]) { bins[last] = 1; dirty = true; }
  }
  std::array<std::uint8_t, kBins> heading_{};
  std::array<std::uint8_t, kBins> roll_{};
  Scalar pmin_{0}, pmax_{0};
  Direction pmin_dir_, pmax_dir_;  // (cos, sin) of the attitudes that set pmin_ and pmax_
  std::size_t last_heading_bin_{kBins}, last_roll_bin_{kBins};  // bins of the previous add (kBins: none)
  long n_{0};
  // Span cache (see the class comment); an empty accumulator has span 0.
  mutable Scalar heading_span_{0}, roll_span_{0};
  mutable bool heading_dirty_{false}, roll_dirty_{false};
};

// ---- heading uncertainty from the parameter covariance -------------------------

/// The attitudes at which heading errors are evaluated: the envelope of *use* of a
/// hand-held phone or a vehicle compass, not the calibration walk. `headings`
/// equally spaced headings from 0°, each level and on `tilt_rings` rings of tilt
/// max_tilt_deg·r/tilt_rings (r = 1 … tilt_rings), each ring pitched up, down and
/// rolled left, right: 8 × (1 + 4·3) = 104 attitudes by default, tilts 0, 20, 40, 60°.
/// Why 60°: a phone held for texting or navigation stays within ±30°, one at the ear
/// or in a swinging hand reaches ±60° and more; vehicles stay far inside it.
template <class Scalar> struct EvaluationAttitudes {
  int headings{8};            ///< number of equally spaced headings (from 0°)
  Scalar max_tilt_deg{60};    ///< largest pitch and roll of the envelope (deg)
  int tilt_rings{3};          ///< rings of tilt between level and max_tilt_deg
  int per_heading() const { return 1 + 4 * std::max(0, tilt_rings); }  ///< attitudes per heading
  int count() const { return headings * per_heading(); }  ///< number of attitudes
  int rings() const { return 1 + std::max(0, tilt_rings); }  ///< tilt rings including level (ring 0)
  /// Tilt of ring r (deg; ring 0 is level).
  Scalar ring_tilt_deg(int r) const { return tilt_rings > 0 ? max_tilt_deg * Scalar(r) / Scalar(tilt_rings) : Scalar(0); }
  /// The ring of attitude j.
  int ring_of(int j) const {
    const int t = j % per_heading();
    return t == 0 ? 0 : 1 + (t - 1) / 4;
  }
  /// Attitude j (0 ≤ j < count()), body→NED.
  Quaternion<Scalar> attitude(int j) const {
    static const int tp[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    const int h = j / per_heading(), t = j % per_heading();
    const Scalar hd = Scalar(360) * Scalar(h) / Scalar(headings);
    Scalar pitch = 0, roll = 0;
    if (t > 0) {
      const Scalar tilt = ring_tilt_deg(ring_of(j));
      pitch = Scalar(tp[(t - 1) % 4][0]) * tilt;
      roll = Scalar(tp[(t - 1) % 4][1]) * tilt;
    }
    return quaternion_from_euler(EulerAngles<Scalar>{deg_to_rad(hd), deg_to_rad(pitch), deg_to_rad(roll)});
  }
};

/// Parameter vector θ of a calibration: soft_iron row-major (9), then bias (3).
template <class Scalar> using CalibrationCovariance = Eigen::Matrix<Scalar, 12, 12>;

/// Gradient of the heading error (radians) w.r.t. θ = (soft_iron row-major, bias)
/// at attitude q_nb in field field_ned_uT, evaluated at the raw reading the
/// calibrated sensor would give there (h' = soft_iron⁻¹ h + bias). From
/// heading_error(): ψ_err = D − atan2(n_y, n_x), n = R_b^l · soft_iron (h' − bias).
template <class Scalar>
Eigen::Matrix<Scalar, 12, 1> heading_gradient(const Calibration<Scalar>& cal, const Quaternion<Scalar>& q_nb,
                                              const Vector3<Scalar>& field_ned_uT) {
  // Coefficient loops (cheap to compile; docs/performance.md, compile time).
  const Matrix3<Scalar> Rnb = q_nb.normalized().toRotationMatrix();
  Matrix3<Scalar> Mi;
  detail::inverse3(cal.soft_iron.data(), Mi.data());
  Scalar h[3], u[3], g_b[3];
  for (int i = 0; i < 3; ++i) h[i] = Rnb(0, i) * field_ned_uT(0) + Rnb(1, i) * field_ned_uT(1) + Rnb(2, i) * field_ned_uT(2);
  for (int i = 0; i < 3; ++i) u[i] = Mi(i, 0) * h[0] + Mi(i, 1) * h[1] + Mi(i, 2) * h[2];  // raw − bias
  // n = Rnb·h: the field in NED.
  const Scalar nx = Rnb(0, 0) * h[0] + Rnb(0, 1) * h[1] + Rnb(0, 2) * h[2];
  const Scalar ny = Rnb(1, 0) * h[0] + Rnb(1, 1) * h[1] + Rnb(1, 2) * h[2];
  const Scalar H2 = nx * nx + ny * ny;
  Eigen::Matrix<Scalar, 12, 1> g;
  for (int i = 0; i < 12; ++i) g(i) = Scalar(0);
  if (!(H2 > 0)) return g;
  const Scalar gx = ny / H2, gy = -nx / H2;  // dψ/d(field, NED); down 0
  for (int i = 0; i < 3; ++i) g_b[i] = Rnb(0, i) * gx + Rnb(1, i) * gy;  // dψ/d(calibrated field), body
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) g(3 * i + k) = g_b[i] * u[k];
  for (int k = 0; k < 3; ++k)
    g(9 + k) = -(cal.soft_iron(0, k) * g_b[0] + cal.soft_iron(1, k) * g_b[1] + cal.soft_iron(2, k) * g_b[2]);
  return g;
}

/// Predicted heading error variances (rad²) at the evaluation attitudes:
/// var_j = ∇ψ_jᵀ Σ_θ ∇ψ_j. Writes them to var_out (size ev.count(), caller-owned,
/// may be null) and returns their mean. Σ_θ in (dimensionless, µT) units of θ.
template <class Scalar>
Scalar predicted_heading_variance(const Calibration<Scalar>& cal, const CalibrationCovariance<Scalar>& cov,
                                  const Vector3<Scalar>& field_ned_uT, const EvaluationAttitudes<Scalar>& ev,
                                  Scalar* var_out = nullptr) {
  Scalar sum = 0;
  const int n = ev.count();
  for (int j = 0; j < n; ++j) {
    const Eigen::Matrix<Scalar, 12, 1> g = heading_gradient(cal, ev.attitude(j), field_ned_uT);
    const Scalar v = std::max(Scalar(0), detail::quadratic_form(g.data(), cov.data(), 12));
    if (var_out) var_out[j] = v;
    sum += v;
  }
  return n ? sum / Scalar(n) : Scalar(0);
}

/// Predicted RMS heading error (degrees, 1σ) on each tilt ring of the evaluation
/// attitudes (ring 0 level, ring r at ev.ring_tilt_deg(r)); writes ev.rings()
/// values to sigma_out (caller-owned) from the parameter covariance.
template <class Scalar>
void predicted_heading_sigma_by_ring_deg(const Calibration<Scalar>& cal, const CalibrationCovariance<Scalar>& cov,
                                         const Vector3<Scalar>& field_ned_uT, const EvaluationAttitudes<Scalar>& ev,
                                         Scalar* sigma_out) {
  const int nr = ev.rings();
  for (int r = 0; r < nr; ++r) sigma_out[r] = 0;
  int counts[16] = {0};
  for (int j = 0; j < ev.count(); ++j) {
    const int r = ev.ring_of(j);
    if (r >= 16) continue;
    const Eigen::Matrix<Scalar, 12, 1> g = heading_gradient(cal, ev.attitude(j), field_ned_uT);
    sigma_out[r] += std::max(Scalar(0), detail::quadratic_form(g.data(), cov.data(), 12));
    ++counts[r];
  }
  for (int r = 0; r < nr && r < 16; ++r)
    sigma_out[r] = counts[r] ? rad_to_deg(std::sqrt(sigma_out[r] / Scalar(counts[r]))) : Scalar(0);
}

/// Predicted RMS heading error (degrees) at the evaluation attitudes from the
/// parameter covariance (1σ); see predicted_heading_variance.
template <class Scalar>
Scalar predicted_heading_sigma_deg(const Calibration<Scalar>& cal, const CalibrationCovariance<Scalar>& cov,
                                   const Vector3<Scalar>& field_ned_uT,
                                   const EvaluationAttitudes<Scalar>& ev = EvaluationAttitudes<Scalar>()) {
  return rad_to_deg(std::sqrt(predicted_heading_variance(cal, cov, field_ned_uT, ev)));
}

/// Predicted RMS error (µT, 1σ) of the calibrated field vector at the evaluation
/// attitudes from the parameter covariance: sqrt(mean_j tr(J_j Σ_θ J_jᵀ)), J_j
/// (3×12) the derivative of soft_iron·(h' − bias) w.r.t. θ at the raw reading h'
/// the calibrated sensor would give at attitude j. What a calibration's own
/// uncertainty makes the field deviate from the model at attitudes of use (the
/// environment monitor's allowance for it, online_calibrator.hpp).
template <class Scalar>
Scalar predicted_field_sigma_uT(const Calibration<Scalar>& cal, const CalibrationCovariance<Scalar>& cov,
                                const Vector3<Scalar>& field_ned_uT,
                                const EvaluationAttitudes<Scalar>& ev = EvaluationAttitudes<Scalar>()) {
  Matrix3<Scalar> Mi;
  detail::inverse3(cal.soft_iron.data(), Mi.data());
  Scalar sum = 0;
  const int n = ev.count();
  for (int j = 0; j < n; ++j) {
    const Vector3<Scalar> h = ev.attitude(j).normalized().toRotationMatrix().transpose() * field_ned_uT;
    const Vector3<Scalar> u = Mi * h;  // raw − bias
    Scalar J[3 * 12] = {};  // 3×12 column-major
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) J[i + 3 * (3 * i + k)] = u(k);
      for (int k = 0; k < 3; ++k) J[i + 3 * (9 + k)] = -cal.soft_iron(i, k);
    }
    Scalar JCJ[9];
    detail::sandwich(J, 3, 12, cov.data(), JCJ);
    sum += std::max(Scalar(0), JCJ[0] + JCJ[4] + JCJ[8]);
  }
  return n ? std::sqrt(sum / Scalar(n)) : Scalar(0);
}

/// Heading error (radians) of calibration `cal` at attitude q_nb when the sensor
/// truly follows `truth` (e.g. the affine fit): ψ_err of cal.apply(h'), with h'
/// the raw reading that `truth` maps onto the model field.
template <class Scalar>
Scalar heading_difference(const Calibration<Scalar>& cal, const Calibration<Scalar>& truth,
                          const Quaternion<Scalar>& q_nb, const Vector3<Scalar>& field_ned_uT) {
  const Vector3<Scalar> h = q_nb.normalized().conjugate() * field_ned_uT;
  Matrix3<Scalar> Ti;
  detail::inverse3(truth.soft_iron.data(), Ti.data());
  const Vector3<Scalar> raw = Ti * h + truth.bias_uT;
  const Scalar D = declination_of(field_ned_uT);
  return heading_error(cal.apply(raw), q_nb, D);
}

}  // namespace magcal
