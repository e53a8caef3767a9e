#pragma once
/// @file fit_result.hpp
/// @brief What a calibration fit takes and gives: FitOptions (model, coverage rule,
/// robust re-weighting, prior), FitResult (calibration, covariance, predicted
/// heading σ, coverage, local field, the automatic choice's candidates).

#include "magcal/calibration.hpp"
#include "magcal/calibration_prior.hpp"
#include "magcal/coverage.hpp"
#include "magcal/lsq_solver.hpp"
#include "magcal/robust_statistics.hpp"
#include "magcal/status.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace magcal {

/// Options of a calibration fit.
template <class Scalar> struct FitOptions {
  /// Model to fit; empty = automatic choice among affine, diagonal, bias.
  std::optional<FitKind> kind{};
  /// Angle/sample thresholds (used unless coverage_by_uncertainty).
  CoverageThresholds<Scalar> coverage{};
  /// false: coverage is reported but never fails the fit.
  bool enforce_coverage{true};
  /// true: "enough data" = predicted heading σ ≤ max_predicted_heading_sigma_deg
  /// (and min_samples) instead of the angle thresholds.
  bool coverage_by_uncertainty{false};
  Scalar max_predicted_heading_sigma_deg{Scalar(0.5)};  ///< limit (deg, 1σ) when coverage_by_uncertainty
  /// Huber IRLS on the batch path (fit_calibration); ignored by the accumulator.
  bool robust{false};
  HuberOptions<Scalar> huber{};  ///< Huber threshold, hard cut-off and iteration limits when robust
  EvaluationAttitudes<Scalar> evaluation{};  ///< attitudes at which heading σ and the auto choice are evaluated
  Scalar rank_tolerance{default_rank_tolerance<Scalar>()};  ///< relative rank tolerance of the solver (lsq_solver.hpp)
  /// Errors-in-variables correction of the affine and diagonal fits: the raw
  /// reading h' is a regressor with noise σ_n, which biases plain least squares
  /// towards smaller gains by σ_n²/spread² (large under small swing). The normal
  /// equations are corrected, (AᵀWA − W·diag(σ_n², 0))x = AᵀWy, when the result
  /// stays positive definite.
  bool errors_in_variables{true};
  /// Magnetometer white-noise σ_n per axis (µT); < 0: estimated from second
  /// differences of consecutive raw readings (var(Δ²h') = 6σ_n², valid when the
  /// sample rate is high compared with the motion).
  Scalar mag_noise_uT{-1};
  /// Prior knowledge (calibration_prior.hpp): with prior.enabled (the default) the
  /// reference-aided models are solved as MAP fits with the local field estimated;
  /// the errors-in-variables correction is then not applied (the prior on the
  /// gains already bounds their attenuation).
  CalibrationPrior<Scalar> prior{};
};

/// One candidate considered by the automatic choice.
template <class Scalar> struct FitCandidate {
  FitKind kind{FitKind::affine};         ///< the model considered
  Status status{Status::invalid_input};  ///< its fit status (only ok candidates can be chosen)
  Scalar variance_deg2{0};     ///< mean predicted heading variance (deg²)
  Scalar model_bias2_deg2{0};  ///< estimated model-error bias² (deg²)
  Scalar score_deg2{0};        ///< expected squared heading error = variance + bias²
};

/// Result of a calibration fit.
template <class Scalar> struct FitResult {
  Status status{Status::invalid_input};  ///< ok, or why the fit failed or was refused
  std::string reason;       ///< why not ok (empty when ok)
  FitKind kind{FitKind::diagonal};  ///< the model fitted (chosen by auto, or the requested one)
  std::string auto_reason;  ///< why auto chose `kind` (empty when the kind was given)
  /// The fitted calibration. Always finite; identity when no fit was possible.
  /// Filled also when only coverage failed, but then status is not ok.
  Calibration<Scalar> calibration{Calibration<Scalar>::identity()};
  Vector3<Scalar> residual_rms_uT{Vector3<Scalar>::Zero()};  ///< per body axis (sphere/ellipsoid: radial, all 3 equal)
  /// Covariance of θ = (soft_iron row-major, bias µT); zero for sphere/ellipsoid.
  CalibrationCovariance<Scalar> covariance{CalibrationCovariance<Scalar>::Zero()};
  Eigen::Matrix<Scalar, 12, 1> stddev{Eigen::Matrix<Scalar, 12, 1>::Zero()};  ///< sqrt(diag(covariance))
  bool has_covariance{false};  ///< covariance and stddev are valid (reference-aided fits)
  int rank{0};          ///< numerical rank (sum over sub-problems)
  int unknowns{0};      ///< number of unknowns of the model
  Scalar condition{0};  ///< worst condition number of the (equilibrated) sub-problems
  long n_samples{0};    ///< samples used (reference-aided: with reference heading)
  /// Predicted RMS heading error (deg, 1σ) from the parameter uncertainty, over the
  /// evaluation attitudes (the envelope of use, FitOptions::evaluation); 0 if !has_covariance.
  Scalar predicted_heading_sigma_deg{0};
  /// The same on each tilt ring of the envelope (deg, 1σ; index r at
  /// FitOptions::evaluation.ring_tilt_deg(r), 0 = level); empty if !has_covariance.
  std::vector<Scalar> heading_sigma_by_ring_deg;
  CoverageReport<Scalar> coverage{};  ///< attitude coverage of the samples and its verdict
  RobustInfo robust{};  ///< what Huber re-weighting did (FitOptions::robust)
  std::vector<FitCandidate<Scalar>> candidates;  ///< auto only
  /// Raw-noise σ (µT) used for the errors-in-variables correction (0: none).
  Scalar mag_noise_uT{0};
  /// The MAP fit with priors was used (FitOptions::prior.enabled, reference-aided model).
  bool prior_used{false};
  /// The MAP fit estimated the local field (CalibrationPrior::estimate_local_field).
  bool local_field_estimated{false};
  /// Estimated local field minus the model field, NED (µT); zero unless the local
  /// field was estimated (CalibrationPrior::estimate_local_field).
  Vector3<Scalar> local_field_offset_ned_uT{Vector3<Scalar>::Zero()};
  Vector3<Scalar> local_field_stddev_uT{Vector3<Scalar>::Zero()};  ///< its posterior σ (µT)
  /// σ of one data row (µT) the MAP fit weighted the data with: the residual σ
  /// inflated by sqrt(N / N_eff) for correlated residuals.
  Scalar data_sigma_uT{0};
  Scalar effective_samples{0};  ///< N_eff, the independent samples the data count as
  /// RMS deviation (µT, 1σ) of the calibrated field from the fitted local field
  /// (model + local_field_offset_ned_uT) that the parameter uncertainty alone
  /// predicts at the evaluation attitudes (FitOptions::evaluation): the MAP fit's
  /// joint posterior of calibration and local field, or, without a local field, the
  /// calibration's covariance against the model. 0 if !has_covariance. What a
  /// correct calibration makes the environment monitor see (online_calibrator.hpp).
  Scalar predicted_deviation_sigma_uT{0};
  bool ok() const { return status == Status::ok; }  ///< status is Status::ok
};

namespace detail {

/// One solved model, before the choice.
template <class Scalar> struct ModelFit {
  Status status{Status::invalid_input};
  std::string reason;
  Calibration<Scalar> cal{Calibration<Scalar>::identity()};
  CalibrationCovariance<Scalar> cov{CalibrationCovariance<Scalar>::Zero()};
  bool has_cov{false};
  Vector3<Scalar> rms{Vector3<Scalar>::Zero()};
  int rank{0}, unknowns{0};
  Scalar condition{0};
  long n{0};
  bool prior{false};  // a MAP fit (the fields below are set)
  Vector3<Scalar> dF{Vector3<Scalar>::Zero()}, dF_std{Vector3<Scalar>::Zero()};
  Scalar data_sigma{0}, neff{0};
  // MAP: posterior covariance of (A = soft_iron⁻¹ row-major, b̃, g = δF/s0), zero
  // rows/columns for unknowns held at the prior; 15×15 column-major (a plain array:
  // copying fits around instantiates nothing).
  std::array<Scalar, 15 * 15> cov_map{};
};

template <class Scalar> bool finite_cal(const Calibration<Scalar>& c) {
  return all_finite(c.soft_iron) && all_finite(c.bias_uT);
}

inline std::string fmt(double v, const char* f = "%.3g") {
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace detail

/// The calibration's own heading σ (deg, 1σ) where it is used hand-held: the RMS
/// of FitResult::heading_sigma_by_ring_deg over the evaluation attitudes with tilt
/// up to max_tilt_deg (level counts once per heading, each other ring four times).
/// predicted_heading_sigma_deg when the fit has no per-ring figures.
template <class Scalar>
Scalar heading_sigma_up_to_tilt_deg(const FitResult<Scalar>& r, const EvaluationAttitudes<Scalar>& ev,
                                    Scalar max_tilt_deg) {
  Scalar sum = 0, count = 0;
  for (std::size_t i = 0; i < r.heading_sigma_by_ring_deg.size(); ++i) {
    if (ev.ring_tilt_deg(static_cast<int>(i)) > max_tilt_deg + Scalar(1e-6)) break;
    const Scalar w = i == 0 ? Scalar(1) : Scalar(4), s = r.heading_sigma_by_ring_deg[i];
    sum += w * s * s;
    count += w;
  }
  return count > 0 ? std::sqrt(sum / count) : r.predicted_heading_sigma_deg;
}

}  // namespace magcal
