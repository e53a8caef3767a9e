#pragma once
/// @file mounting.hpp
/// @brief Is the magnetometer mounted rotated? Tests the 24 axis-aligned proper
/// rotations (named as ArduPilot's `Rotation` enum, AP_Math/rotations.h) against
/// the model field rotated by the reference attitude, from streaming sufficient
/// statistics (O(1) memory; all 24 candidates are scored at the end).
///
/// Design notes (how it works, defaults and their reasons): docs/design/mounting.md.

#include "magcal/frames.hpp"
#include "magcal/lsq_solver.hpp"
#include "magcal/sample.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <string>

namespace magcal {

/// One axis-aligned mounting rotation: its ArduPilot name (without the
/// "ROTATION_" prefix) and the signed permutation matrix Rm, row-major.
struct AxisRotation {
  const char* name;  ///< e.g. "ROLL_180"
  int m[9];          ///< Rm row-major: body_i = Σ_j m[3i+j]·sensor_j
};

/// The 24 proper axis-aligned rotations, identity (NONE) first, in the order of
/// ArduPilot's enum (its duplicates PITCH_180_YAW_90 = ROLL_180_YAW_270 and
/// PITCH_180_YAW_270 = ROLL_180_YAW_90 are listed under the earlier name).
inline const std::array<AxisRotation, 24>& axis_rotations() {
  static const std::array<AxisRotation, 24> table = {{
      {"NONE", {1, 0, 0, 0, 1, 0, 0, 0, 1}},
      {"YAW_90", {0, -1, 0, 1, 0, 0, 0, 0, 1}},
      {"YAW_180", {-1, 0, 0, 0, -1, 0, 0, 0, 1}},
      {"YAW_270", {0, 1, 0, -1, 0, 0, 0, 0, 1}},
      {"ROLL_180", {1, 0, 0, 0, -1, 0, 0, 0, -1}},
      {"ROLL_180_YAW_90", {0, 1, 0, 1, 0, 0, 0, 0, -1}},
      {"PITCH_180", {-1, 0, 0, 0, 1, 0, 0, 0, -1}},
      {"ROLL_180_YAW_270", {0, -1, 0, -1, 0, 0, 0, 0, -1}},
      {"ROLL_90", {1, 0, 0, 0, 0, -1, 0, 1, 0}},
      {"ROLL_90_YAW_90", {0, 0, 1, 1, 0, 0, 0, 1, 0}},
      {"ROLL_270", {1, 0, 0, 0, 0, 1, 0, -1, 0}},
      {"ROLL_270_YAW_90", {0, 0, -1, 1, 0, 0, 0, -1, 0}},
      {"PITCH_90", {0, 0, 1, 0, 1, 0, -1, 0, 0}},
      {"PITCH_270", {0, 0, -1, 0, 1, 0, 1, 0, 0}},
      {"ROLL_90_PITCH_90", {0, 1, 0, 0, 0, -1, -1, 0, 0}},
      {"ROLL_180_PITCH_90", {0, 0, -1, 0, -1, 0, -1, 0, 0}},
      {"ROLL_270_PITCH_90", {0, -1, 0, 0, 0, 1, -1, 0, 0}},
      {"ROLL_90_PITCH_180", {-1, 0, 0, 0, 0, -1, 0, -1, 0}},
      {"ROLL_270_PITCH_180", {-1, 0, 0, 0, 0, 1, 0, 1, 0}},
      {"ROLL_90_PITCH_270", {0, -1, 0, 0, 0, -1, 1, 0, 0}},
      {"ROLL_180_PITCH_270", {0, 0, 1, 0, -1, 0, 1, 0, 0}},
      {"ROLL_270_PITCH_270", {0, 1, 0, 0, 0, 1, 1, 0, 0}},
      {"ROLL_90_PITCH_180_YAW_90", {0, 0, 1, -1, 0, 0, 0, -1, 0}},
      {"ROLL_90_YAW_270", {0, 0, -1, -1, 0, 0, 0, 1, 0}},
  }};
  return table;
}

/// Rm of `r` as a matrix.
template <class Scalar> Matrix3<Scalar> rotation_matrix(const AxisRotation& r) {
  Matrix3<Scalar> m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = Scalar(r.m[3 * i + j]);
  return m;
}

/// `r` as a `magcal import --axis-map` value (body axes from the file's axes),
/// e.g. ROLL_180 → "x=x,y=-y,z=-z".
inline std::string axis_map_text(const AxisRotation& r) {
  std::string s;
  const char* axes = "xyz";
  for (int i = 0; i < 3; ++i) {
    if (i) s += ',';
    s += axes[i];
    s += '=';
    for (int j = 0; j < 3; ++j)
      if (r.m[3 * i + j] != 0) {
        if (r.m[3 * i + j] < 0) s += '-';
        s += axes[j];
      }
  }
  return s;
}

/// Thresholds of the mounting diagnosis (docs/design/mounting.md).
template <class Scalar> struct MountingConfig {
  Scalar max_fit_rms{Scalar(0.15)};       ///< the named rotation: RMS ≤ this × |F|
  Scalar min_identity_rms{Scalar(0.2)};   ///< the identity: RMS ≥ this × |F|
  Scalar min_improvement{Scalar(3)};      ///< RMS(NONE) ≥ this × RMS(R*)
  Scalar min_separation{Scalar(1.5)};     ///< second best RMS ≥ this × RMS(R*)
  Scalar min_scale{Scalar(0.5)};          ///< scale s of R*: at least
  Scalar max_scale{Scalar(2)};            ///< … at most
  Scalar max_contradiction{Scalar(1.5)};  ///< without-bias R*: RMS_bias(R*) ≤ this × RMS_bias(NONE)
  long min_samples{10};           ///< fewer samples (with reference heading): undetermined
};

/// Which fit named the rotation.
enum class MountingFit { none, with_bias, without_bias };

/// Scores of one candidate rotation.
template <class Scalar> struct MountingScore {
  Scalar rms_bias_uT{0};     ///< residual RMS per axis, fit h ≈ s·Rm·x − b (µT)
  Scalar scale_bias{Scalar(0)};      ///< its s
  Scalar rms_nobias_uT{0};   ///< residual RMS per axis, fit h ≈ s·Rm·x (µT)
  Scalar scale_nobias{Scalar(0)};    ///< its s
};

/// Result of MountingCheck::evaluate().
template <class Scalar> struct MountingResult {
  bool determined{false};  ///< enough samples with a reference heading
  /// Index into axis_rotations() of the rotation that fits clearly better than
  /// the identity, −1 if none (then the mounting looks right or is undecidable).
  int rotation{-1};
  MountingFit fit{MountingFit::none};  ///< which fit decided
  Scalar rms_uT{0};           ///< RMS of the named rotation in that fit (µT)
  Scalar identity_rms_uT{0};  ///< RMS of NONE in that fit (µT)
  Scalar second_rms_uT{0};    ///< RMS of the second best in that fit (µT)
  Scalar model_field_uT{0};   ///< mean model |F| (µT)
  long samples{0};            ///< samples used
  std::array<MountingScore<Scalar>, 24> scores{};  ///< per candidate, in axis_rotations() order
  /// The named rotation, or nullptr.
  const AxisRotation* named() const { return rotation >= 0 ? &axis_rotations()[static_cast<std::size_t>(rotation)] : nullptr; }
};

/// Streaming sufficient statistics for the mounting diagnosis: add() every
/// sample, then evaluate(). Uses only samples with a reference heading; ignores
/// non-finite ones.
template <class Scalar> class MountingCheck {
 public:
  /// Adds one sample (mag_raw_uT and field_ned_uT in µT).
  void add(const Sample<Scalar>& s) {
    if (!s.has_reference_heading || !detail::all_finite(s.mag_raw_uT) || !detail::all_finite(s.field_ned_uT) ||
        !detail::all_finite(s.q_nb.coeffs()) || !(s.q_nb.squaredNorm() > Scalar(1e-12)))
      return;
    const Vector3<Scalar> h = s.field_body_uT();
    const Vector3<Scalar>& x = s.mag_raw_uT;
    ++n_;
    fsum_ += s.field_ned_uT.norm();
    // Welford: means and co-moments, stable for large offsets (hard iron).
    const Vector3<Scalar> dx = x - mx_;
    const Vector3<Scalar> dh = h - mh_;
    mx_ += dx / Scalar(n_);
    mh_ += dh / Scalar(n_);
    const Vector3<Scalar> dx2 = x - mx_, dh2 = h - mh_;
    C_ += dx * dh2.transpose();
    sxx_ += dx.dot(dx2);
    shh_ += dh.dot(dh2);
  }

  /// Scores the 24 rotations and applies the criterion of docs/design/mounting.md.
  MountingResult<Scalar> evaluate(const MountingConfig<Scalar>& cfg = MountingConfig<Scalar>()) const {
    MountingResult<Scalar> r;
    r.samples = n_;
    r.model_field_uT = n_ > 0 ? fsum_ / Scalar(n_) : Scalar(0);
    if (n_ < cfg.min_samples || !(r.model_field_uT > 0)) return r;
    r.determined = true;
    const Scalar n = Scalar(n_);
    const Matrix3<Scalar> Cu = C_ + n * mx_ * mh_.transpose();
    const Scalar sxxu = sxx_ + n * mx_.squaredNorm(), shhu = shh_ + n * mh_.squaredNorm();
    const auto fit = [n](const Matrix3<Scalar>& R, const Matrix3<Scalar>& C, Scalar sxx, Scalar shh, Scalar& s) {
      const Scalar t = (R.array() * C.transpose().array()).sum();  // Σ_ij R_ij C_ji
      s = sxx > 0 ? std::max(Scalar(0), t / sxx) : Scalar(0);
      return std::sqrt(std::max(Scalar(0), shh - s * t) / (3 * n));
    };
    const auto& rots = axis_rotations();
    for (std::size_t k = 0; k < rots.size(); ++k) {
      const Matrix3<Scalar> R = rotation_matrix<Scalar>(rots[k]);
      MountingScore<Scalar>& sc = r.scores[k];
      sc.rms_bias_uT = fit(R, C_, sxx_, shh_, sc.scale_bias);
      sc.rms_nobias_uT = fit(R, Cu, sxxu, shhu, sc.scale_nobias);
    }
    const Scalar F = r.model_field_uT;
    for (MountingFit which : {MountingFit::with_bias, MountingFit::without_bias}) {
      const bool bias = which == MountingFit::with_bias;
      const auto rms = [&](std::size_t k) { return bias ? r.scores[k].rms_bias_uT : r.scores[k].rms_nobias_uT; };
      std::size_t best = 0, second = 1;
      if (rms(second) < rms(best)) std::swap(best, second);
      for (std::size_t k = 2; k < rots.size(); ++k) {
        if (rms(k) < rms(best)) {
          second = best;
          best = k;
        } else if (rms(k) < rms(second)) {
          second = k;
        }
      }
      if (best == 0) continue;
      const Scalar rb = rms(best), r0 = rms(0), r2 = rms(second);
      const Scalar s = bias ? r.scores[best].scale_bias : r.scores[best].scale_nobias;
      const bool named = rb <= cfg.max_fit_rms * F && r0 >= cfg.min_identity_rms * F &&
                         r0 >= cfg.min_improvement * rb && r2 >= cfg.min_separation * rb && s >= cfg.min_scale &&
                         s <= cfg.max_scale &&
                         (bias || r.scores[best].rms_bias_uT <= cfg.max_contradiction * r.scores[0].rms_bias_uT);
      if (!named) continue;
      r.rotation = static_cast<int>(best);
      r.fit = which;
      r.rms_uT = rb;
      r.identity_rms_uT = r0;
      r.second_rms_uT = r2;
      break;
    }
    return r;
  }

  long samples() const { return n_; }  ///< samples used so far

 private:
  long n_{0};
  Scalar fsum_{Scalar(0)};
  Vector3<Scalar> mx_{Vector3<Scalar>::Zero()}, mh_{Vector3<Scalar>::Zero()};
  Matrix3<Scalar> C_{Matrix3<Scalar>::Zero()};  // Σ (x − x̄)(h − h̄)ᵀ
  Scalar sxx_{0}, shh_{0};
};

}  // namespace magcal
