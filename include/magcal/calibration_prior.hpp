#pragma once
/// @file calibration_prior.hpp
/// @brief Prior knowledge for the reference-aided fits (a MAP / ridge formulation):
/// what a real magnetometer and a real site are before any data is seen.
///
/// The fit solves soft_iron·(raw − bias) = R_b←NED·(F_model + δF) in least squares
/// with one extra row per unknown, (θ_j − μ_j)/σ_j, stacked into the same QR
/// (calibration_accumulator.hpp). Directions the walk does not observe (the z scale and
/// the cross terms under 5–15° of tilt, the z bias against the vertical field)
/// then stay at the prior with the prior's uncertainty instead of being invented.
/// δF is the local field's departure from the model (NED, µT), estimated with the
/// model as its prior: indoors and in vehicles the model is off by several µT, and
/// a fit that trusts the model absorbs that anomaly into the soft iron.
///
/// Defaults and why (design rationale and the measurements: docs/design/priors.md):
/// - scale_sigma 0.05: factory-trimmed consumer magnetometers (AK8963, BMM150,
///   LIS3MDL, the iPhone's) are specified to a few % sensitivity; the phones'
///   affine fits with the local field estimated give diagonal soft iron within
///   0.9–1.1 (docs/design/priors.md).
/// - cross_sigma 0.03: 1.7° of axis misalignment / non-orthogonality plus the
///   device's induced soft iron.
/// - bias_sigma_uT 1000: hard iron is unknown; phones carry 300–550 µT and the
///   sensors' ranges are ±1200–4900 µT, so the prior is only a weak regulariser.
/// - local field ± 3 µT horizontal, ± 5 µT down: indoor and vehicle anomalies of
///   several µT (the Inria hall's field is 35–46 µT against the model's 47 µT), far
///   above the global models' own error (WMM: ≈ 0.1 µT); the vertical is the less
///   certain (steel floors, reinforced concrete).
/// The data rows are weighted by the residual σ of the fit, inflated by the
/// residuals' correlation in time (an effective sample count from their
/// correlation at one sample and at 1 s), so that errors that follow the motion do
/// not count as thousands of independent observations against the prior.

#include <cmath>

namespace magcal {

/// Prior of the reference-aided calibration fits. Frames: body (frames.hpp) for
/// the soft iron and bias, NED for the local-field offset. Units: µT, dimensionless.
template <class Scalar> struct CalibrationPrior {
  /// false: plain least squares (the paper's method; no prior rows, model field fixed).
  bool enabled{true};
  Scalar scale_sigma{Scalar(0.05)};      ///< soft_iron diagonal: 1 ± σ (dimensionless)
  Scalar cross_sigma{Scalar(0.03)};      ///< soft_iron off-diagonal: 0 ± σ (dimensionless)
  Scalar bias_sigma_uT{Scalar(1000)};    ///< hard iron: 0 ± σ (µT), each axis
  /// true: the local field F_model + δF is estimated, δF with the prior below.
  bool estimate_local_field{true};
  Scalar local_horizontal_sigma_uT{Scalar(3)};  ///< δF north and east: 0 ± σ (µT)
  Scalar local_vertical_sigma_uT{Scalar(5)};    ///< δF down: 0 ± σ (µT)
  /// Floor of the data rows' σ (µT): the residual σ is never taken below it (a
  /// noise-free simulation would otherwise weigh the data infinitely).
  Scalar min_data_sigma_uT{Scalar(0.05)};
  /// At most one independent sample per this much time (s) when the residuals are
  /// correlated at 1 s at all, on top of the count measured from that correlation
  /// (≤ 0: only the measured count; white residuals keep theirs). Real references
  /// err by biases that follow the motion (marker misalignment, time lag, field
  /// gradients along the path) that averaging does not remove: on the Inria phones
  /// the measured count alone gives 5.6° on the other recordings, 2 s gives 4.9°
  /// with a stated σ that holds (docs/design/priors.md).
  Scalar correlation_time_s{Scalar(2)};
  /// White-noise σ of the reference heading (°; 0: no correction). The MAP rows
  /// regress the raw reading on the reference-rotated model field, so reference
  /// heading noise is noise in a regressor: it biases the gains low and the bias
  /// absorbs the rest (errors in variables; with a 70° turn at the equator, 1° of
  /// noise moves the bias by 2 µT). The fit subtracts its expected share from the
  /// normal equations (calibration_accumulator.hpp). The magcal CLI passes its
  /// --reference-heading-sigma, the σ the quality checks budget for.
  Scalar reference_heading_sigma_deg{Scalar(1)};
  /// White-noise σ of the reference tilt about north and about east (°; 0: not
  /// stated), corrected like the heading noise. Its effect grows with the
  /// vertical field; tilt from a phone's or a consumer AHRS's fusion is good to
  /// 0.5–1°, motion capture and navigation-grade INS to better than 0.1°.
  Scalar reference_tilt_sigma_deg{Scalar(0)};
  /// When reference_tilt_sigma_deg is not stated (0): estimate it from a first
  /// fit's residuals — attitude noise moves the field across itself, sensor noise
  /// in every direction (quality.hpp estimate_reference_tilt) — and fit again with
  /// it when it is significant (calibrate.hpp solve_and_judge). Guessing a σ
  /// over-corrects as much as ignoring it under-corrects; the data say which.
  bool estimate_reference_tilt{true};

  /// True when every σ is finite and positive (an invalid prior is refused by the
  /// fit); the reference σ finite and ≥ 0.
  bool valid() const {
    const auto pos = [](Scalar v) { return std::isfinite(v) && v > Scalar(0); };
    return pos(scale_sigma) && pos(cross_sigma) && pos(bias_sigma_uT) && pos(local_horizontal_sigma_uT) &&
           pos(local_vertical_sigma_uT) && pos(min_data_sigma_uT) && std::isfinite(reference_heading_sigma_deg) &&
           reference_heading_sigma_deg >= Scalar(0) && std::isfinite(reference_tilt_sigma_deg) &&
           reference_tilt_sigma_deg >= Scalar(0);
  }
};

}  // namespace magcal
