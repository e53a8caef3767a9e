#pragma once
/// @file calibration.hpp
/// @brief Calibration parameters and their application:
///     calibrated = soft_iron · (raw − bias).
///
/// The paper's per-axis model h = (h' − b) / γ is soft_iron = diag(1/γ).
/// Frames: body (frames.hpp). Units: µT, as Sample::mag_raw_uT.

#include "magcal/frames.hpp"

namespace magcal {

/// Which error model a calibration uses.
enum class FitKind {
  bias,       ///< offsets only, unit scale (ArduPilot/PX4 known-yaw style), 3 unknowns
  diagonal,   ///< the paper: per-axis bias and scale, 6 unknowns
  affine,     ///< full 3×3 soft iron / misalignment + bias, 12 unknowns
  sphere,     ///< reference-free: hard iron only, radius from the model, 4 unknowns
  ellipsoid,  ///< reference-free: hard iron + symmetric soft iron, 9 unknowns
};

/// Stable lower-case name of a fit kind ("diagonal", ...).
inline const char* to_string(FitKind k) {
  switch (k) {
    case FitKind::bias: return "bias";
    case FitKind::diagonal: return "diagonal";
    case FitKind::affine: return "affine";
    case FitKind::sphere: return "sphere";
    case FitKind::ellipsoid: return "ellipsoid";
  }
  return "unknown";
}

/// Parses a fit kind name; returns false if the name is unknown.
inline bool parse_fit_kind(const char* name, FitKind& out) {
  for (FitKind k : {FitKind::bias, FitKind::diagonal, FitKind::affine, FitKind::sphere,
                    FitKind::ellipsoid}) {
    const char* n = to_string(k);
    const char* a = name;
    while (*a && *a == *n) { ++a; ++n; }
    if (*a == '\0' && *n == '\0') { out = k; return true; }
  }
  return false;
}

/// Calibration parameters: calibrated = soft_iron · (raw − bias).
template <class Scalar> struct Calibration {
  FitKind fit{FitKind::diagonal};  ///< the error model that produced it
  Matrix3<Scalar> soft_iron{Matrix3<Scalar>::Identity()};  ///< dimensionless
  Vector3<Scalar> bias_uT{Vector3<Scalar>::Zero()};        ///< hard iron b (µT), body frame

  /// Applies the calibration to a raw body-frame reading (µT, as bias_uT).
  Vector3<Scalar> apply(const Vector3<Scalar>& raw_uT) const { return soft_iron * (raw_uT - bias_uT); }

  /// Per-axis scale factors γ (paper eqs. 4–6): 1 / soft_iron diagonal. Meaningful
  /// for bias and diagonal fits; for others it is the diagonal's reciprocal.
  Vector3<Scalar> scale() const { return soft_iron.diagonal().cwiseInverse(); }

  /// The identity calibration (raw passes through).
  static Calibration identity() { return Calibration{FitKind::bias, Matrix3<Scalar>::Identity(), Vector3<Scalar>::Zero()}; }

  /// The same calibration in another scalar type (e.g. float for a device).
  template <class Other> Calibration<Other> cast() const {
    return Calibration<Other>{fit, soft_iron.template cast<Other>(), bias_uT.template cast<Other>()};
  }
};

}  // namespace magcal
