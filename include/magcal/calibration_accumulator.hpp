#pragma once
/// @file calibration_accumulator.hpp
/// @brief The streaming calibration fit: CalibrationAccumulator takes samples one
/// at a time (O(1) memory, no allocation per sample) and solves a Calibration
/// (calibrated = soft_iron·(raw − bias)): reference-aided models (bias, diagonal =
/// the paper, affine) against the model field rotated into the body frame,
/// h = R_l^b·h_ned = Sample::field_body_uT(), as plain least squares or as MAP fits
/// with priors and the local field (calibration_prior.hpp), and reference-free
/// baselines (sphere, ellipsoid). The automatic choice among them: model_choice.hpp;
/// the batch and robust fit of a vector of samples: robust_fit.hpp.
///
/// Models (h' raw reading, h reference, both body frame, µT):
///   - bias:     h_i = h'_i − b_i                         (3 unknowns)
///   - diagonal: h_i = A_i h'_i − B_i, per axis i          (3 × 2 unknowns; A = 1/γ, B = b/γ,
///               paper eqs. 7–9 with z given its own pair); soft_iron = diag(A), bias = B/A
///   - affine:   h = M h' − c, one N×4 design [h'ᵀ −1], 3 RHS (12 unknowns);
///               soft_iron = M, bias = M⁻¹c
///   - sphere:   |h' − b|² = r², linear in (b, r² − |b|²); soft_iron = (|F|/r) I
///   - ellipsoid: algebraic quadric uᵀQu + 2gᵀu = 1; bias = centre, soft_iron =
///               |F|·sqrtm(Q/s) (s = 1 + cᵀQc), Q/s must be positive definite.
/// |F| is the mean model total field of the samples.
///
/// Numerics: all models are fitted in normalised coordinates u = (h' − o)/s0,
/// v = h/s0 with o = h'_0 − h_0 (first sample: a hard-iron guess, so the quadric
/// does not pass through the origin) and s0 = |h_ned,0|; results are mapped back.
/// Batch and streaming use the same o, s0 and the same solver finish, so they agree.

#include "magcal/calibration.hpp"
#include "magcal/calibration_prior.hpp"
#include "magcal/coverage.hpp"
#include "magcal/fit_result.hpp"
#include "magcal/heading.hpp"
#include "magcal/lsq_solver.hpp"
#include "magcal/model_choice.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/sample.hpp"
#include "magcal/small_dense.hpp"
#include "magcal/status.hpp"


#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace magcal {

/// A set of models (bit mask over FitKind) that a CalibrationAccumulator updates.
using ModelSet = unsigned;

namespace detail {
/// The errors-in-variables correction of a plain fit R·x ≈ z (R n×n, z n×K, n ≤ 4):
/// x = N⁻¹·Rᵀz with N = RᵀR − diag(sub) (sub: the raw noise's share of each
/// column's sum of squares), and the sandwich covariance cu = N⁻¹·RᵀR·N⁻¹, which
/// grows as the correction gets strong. False (outputs untouched) when N is not
/// positive definite.
template <class Scalar>
bool eiv_corrected(const Scalar* R, const Scalar* z, int n, int K, const Scalar* sub, Scalar* x, Scalar* cu) {
  Scalar N0[16] = {}, N[16] = {}, Ni[16] = {}, Rt[16] = {}, rz[16] = {}, xc[16] = {}, cc[16] = {};
  gram(R, n, n, N0);
  for (int i = 0; i < n * n; ++i) N[i] = N0[i];
  for (int i = 0; i < n; ++i) N[i + i * n] -= sub[i];
  if (!spd_inverse(N, n, Ni)) return false;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) Rt[i + j * n] = R[j + i * n];
  multiply(Rt, n, n, z, K, rz);  // Rᵀz
  multiply(Ni, n, n, rz, K, xc);
  sandwich(Ni, n, n, N0, cc);
  for (int i = 0; i < n * K; ++i)
    if (!std::isfinite(xc[i])) return false;
  for (int i = 0; i < n * n; ++i)
    if (!std::isfinite(cc[i])) return false;
  // Element loops: GCC 12's -Wstringop-overflow misreads std::copy's bound here.
  for (int i = 0; i < n * K; ++i) x[i] = xc[i];
  for (int i = 0; i < n * n; ++i) cu[i] = cc[i];
  return true;
}
}  // namespace detail

/// The bit of model k in a ModelSet.
constexpr ModelSet model_bit(FitKind k) { return ModelSet(1) << static_cast<unsigned>(k); }

/// Not a model: the sums of the MAP fits with priors and the local field
/// (FitOptions::prior), which solve bias, diagonal and affine.
constexpr ModelSet prior_rows = ModelSet(1) << 8;

/// Every model (the default of CalibrationAccumulator).
constexpr ModelSet all_models = model_bit(FitKind::bias) | model_bit(FitKind::diagonal) | model_bit(FitKind::affine) |
                                model_bit(FitKind::sphere) | model_bit(FitKind::ellipsoid) | prior_rows;

/// Whether a model is fitted against the reference (bias, diagonal, affine).
constexpr bool reference_aided(FitKind k) {
  return k == FitKind::bias || k == FitKind::diagonal || k == FitKind::affine;
}

/// The models CalibrationAccumulator::solve(opt) reads: the automatic choice
/// reads affine, diagonal and bias; a given kind reads that model; the estimate of
/// the raw noise for the errors-in-variables correction (errors_in_variables with
/// mag_noise_uT < 0) also reads the uncorrected affine and diagonal fits; with
/// opt.prior.enabled a reference-aided or automatic fit reads only prior_rows. An
/// accumulator restricted to this set gives the same solve(opt) as a full one.
template <class Scalar> ModelSet models_needed(const FitOptions<Scalar>& opt) {
  const bool map = opt.prior.enabled && (!opt.kind || reference_aided(*opt.kind));
  if (map) return prior_rows;
  ModelSet m = opt.kind ? model_bit(*opt.kind)
                        : model_bit(FitKind::affine) | model_bit(FitKind::diagonal) | model_bit(FitKind::bias);
  if (opt.errors_in_variables && opt.mag_noise_uT < 0) m |= model_bit(FitKind::affine) | model_bit(FitKind::diagonal);
  return m;
}

/// Streaming calibration: feed samples one at a time; the incremental QR of
/// every model in models() is updated at once, plus coverage. O(1) memory, no
/// allocation in add(). Restricting the models (models_needed(opt)) saves most
/// of the per-sample cost when sphere and ellipsoid are not wanted.
template <class Scalar> class CalibrationAccumulator {
 public:
  /// An empty accumulator that updates the models in `models` (default: all).
  /// solve_model() of a model not in the set returns Status::invalid_input.
  explicit CalibrationAccumulator(ModelSet models = all_models) : models_(models & all_models) {}

  /// The models this accumulator updates.
  ModelSet models() const { return models_; }

  /// Adds one sample with weight w (default 1). Samples with non-finite values,
  /// a zero quaternion, or w ≤ 0 are ignored (counted in rejected()). Samples
  /// without a reference heading feed only sphere/ellipsoid and tilt coverage.
  void add(const Sample<Scalar>& s, Scalar weight = Scalar(1));

  /// MAP fit of a reference-aided model k (bias, diagonal, affine) with the prior
  /// `p`: the data rows of prior_rows stacked with one prior row per unknown, the
  /// data weighted by their residual σ inflated for correlation (calibration_prior.hpp).
  /// Status invalid_input if prior_rows were not accumulated or p is invalid.
  /// The residual is in raw units (the raw noise is in the observation); the reference
  /// heading noise, a regressor's, is corrected (docs/design/priors.md).
  detail::ModelFit<Scalar> solve_map(FitKind k, const CalibrationPrior<Scalar>& p,
                                     Scalar rank_tolerance = default_rank_tolerance<Scalar>()) const;

  /// Solves with options `opt` (opt.robust is ignored here; see fit_calibration).
  FitResult<Scalar> solve(const FitOptions<Scalar>& opt = FitOptions<Scalar>()) const;


  /// Solves one model (no choice, no coverage decision). eiv_noise_uT > 0 applies
  /// the errors-in-variables correction with that raw-noise σ (affine, diagonal).
  detail::ModelFit<Scalar> solve_model(FitKind k, Scalar rank_tolerance = default_rank_tolerance<Scalar>(),
                                       Scalar eiv_noise_uT = Scalar(0)) const;

  /// Raw-noise σ per axis (µT) from second differences of consecutive samples
  /// (0 if < 3 samples): the smaller of var(Δ²h')/6 (contains the motion) and
  /// var(Δ²h' − T Δ²h)/6 with T = soft_iron⁻¹ of `cal` (motion removed, contains
  /// the reference noise); both are upper bounds of σ_n².
  Vector3<Scalar> estimated_mag_noise_uT(const Calibration<Scalar>* cal = nullptr) const {
    if (!(d2w_ > 0)) return Vector3<Scalar>::Zero();
    Vector3<Scalar> v = d2sum_ / (Scalar(6) * d2w_);
    if (cal && sw_ > 0) {
      Matrix3<Scalar> T;
      detail::inverse3(cal->soft_iron.data(), T.data());
      if (detail::all_finite(T)) {
        // diag(E), E = spp − T·sphᵀ − sph·Tᵀ + T·shh·Tᵀ, in coefficient loops.
        for (int i = 0; i < 3; ++i) {
          Scalar e = spp_(i, i);
          for (int k = 0; k < 3; ++k) {
            e -= 2 * T(i, k) * sph_(i, k);
            for (int l = 0; l < 3; ++l) e += T(i, k) * shh_(k, l) * T(i, l);
          }
          v(i) = std::min(v(i), std::max(Scalar(0), e / (Scalar(6) * sw_)));
        }
      }
    }
    return v.cwiseSqrt();
  }

  long samples() const { return n_; }                 ///< accepted samples
  long reference_samples() const { return n_ref_; }   ///< with reference heading
  long rejected() const { return rejected_; }  ///< samples ignored (non-finite values or zero quaternion/field)
  const CoverageAccumulator<Scalar>& coverage() const { return coverage_; }  ///< attitude coverage of the accepted samples
  /// Weighted mean model field (NED, µT).
  Vector3<Scalar> mean_field_ned() const { return wsum_ > 0 ? Vector3<Scalar>(fsum_ / wsum_) : Vector3<Scalar>::Zero(); }
  /// Weighted mean model total intensity |F| (µT).
  Scalar mean_field_norm() const { return wsum_ > 0 ? fnorm_sum_ / wsum_ : Scalar(0); }
  /// Normalisation offset o (µT) and scale s0 (µT) fixed by the first sample.
  const Vector3<Scalar>& offset() const { return o_; }
  Scalar scale() const { return s0_; }  ///< normalisation scale s0 (µT)
  /// Use the normalisation of another accumulator (needed for identical batch re-fits).
  /// Precondition: called before the first add().
  void set_normalization(const Vector3<Scalar>& o, Scalar s0) { o_ = o; s0_ = s0; fixed_norm_ = true; }

 private:
  /// FitResult::predicted_deviation_sigma_uT of a MAP fit `f` in the local field
  /// `field_ned_uT` (model + δF): the deviation d = M·(raw − bias) − B·(F + δF) at
  /// each evaluation attitude (B = body←NED) moves by J·δ(A, b̃, g) with
  /// ∂d/∂A_ij = −M_{:,i}·(B·F)_j, ∂d/∂b̃ = −s0·M, ∂d/∂g = −s0·B; RMS of tr(J Σ Jᵀ).
  Scalar map_deviation_sigma_uT(const detail::ModelFit<Scalar>& f, const Vector3<Scalar>& field_ned_uT,
                                const EvaluationAttitudes<Scalar>& ev) const {
    const Matrix3<Scalar>& M = f.cal.soft_iron;
    Scalar sum = 0;
    const int n = ev.count();
    for (int j = 0; j < n; ++j) {
      const Matrix3<Scalar> B = ev.attitude(j).normalized().toRotationMatrix().transpose();
      const Vector3<Scalar> w = B * field_ned_uT;
      Scalar J[3 * 15];  // 3×15 column-major
      for (int r = 0; r < 3; ++r) {
        for (int i = 0; i < 3; ++i) {
          for (int c = 0; c < 3; ++c) J[r + 3 * (3 * i + c)] = -M(r, i) * w(c);
          J[r + 3 * (9 + i)] = -s0_ * M(r, i);
          J[r + 3 * (12 + i)] = -s0_ * B(r, i);
        }
      }
      Scalar JCJ[9];
      detail::sandwich(J, 3, 15, f.cov_map.data(), JCJ);
      sum += std::max(Scalar(0), JCJ[0] + JCJ[4] + JCJ[8]);
    }
    return n ? std::sqrt(sum / Scalar(n)) : Scalar(0);
  }

  detail::ModelFit<Scalar> from_affine_form(FitKind k, const Matrix3<Scalar>& M, const Vector3<Scalar>& c,
                                            const Eigen::Matrix<Scalar, 12, 12>& cov_phi) const;

  // The MAP data, in raw units: the residual of body axis i is
  //   e_i = u_i − b̃_i − A(i,:)·(v + B·g),
  // with u, v normalised (see the file comment), B = R_b←NED, A = soft_iron⁻¹,
  // b̃ = (bias − o)/s0 and g = δF/s0. It is linear in the per-sample vector
  // z = [B row-major (9), v (3), 1, u (3)], e_i = c_i(θ)ᵀz, so the QR of the rows z
  // (R with RᵀR = Σ w zzᵀ) gives Σe_i² = |R c_i(θ)|² at any θ: the fit iterates
  // Gauss-Newton over these 16 columns. The same for the differences of z to the
  // previous sample and over about kCorrelationLag_s (residual correlation).
  static Eigen::Matrix<Scalar, 16, 1> map_row(const Matrix3<Scalar>& B, const Vector3<Scalar>& u,
                                               const Vector3<Scalar>& v, Scalar one) {
    // Element by element: GCC 12 -Warray-bounds misfires on Eigen's comma initialiser of float vectors.
    Eigen::Matrix<Scalar, 16, 1> z;
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) z(3 * j + k) = B(j, k);
      z(9 + j) = v(j);
      z(13 + j) = u(j);
    }
    z(12) = one;
    return z;
  }
  void add_prior_rows(const Sample<Scalar>& s, const Vector3<Scalar>& u, const Vector3<Scalar>& v, Scalar weight) {
    const Matrix3<Scalar> B = s.q_nb.normalized().conjugate().toRotationMatrix();
    const Eigen::Matrix<Scalar, 1, 1> zero = Eigen::Matrix<Scalar, 1, 1>::Zero();
    local_.add_row(map_row(B, u, v, Scalar(1)), zero, weight);
    const Scalar dt = s.time_s - prev_map_t_;
    if (have_prev_map_ && dt > Scalar(0) && dt < Scalar(1)) {
      dlocal_.add_row(map_row(B - prev_map_B_, u - prev_map_u_, v - prev_map_v_, Scalar(0)), zero, weight);
      map_duration_s_ += dt;
    }
    // Differences over about kCorrelationLag_s: the residuals' correlation at that
    // lag tells motion-following errors from white noise. kLagAnchors anchors,
    // staggered by lag/kLagAnchors, each pair the sample with the one about a lag
    // earlier: kLagAnchors pairs per lag, for a correlation estimate that is not
    // noise on short logs.
    if (!have_prev_map_ || !(dt >= Scalar(0)) || dt > kCorrelationLag_s) {  // start, or after a gap
      lag_origin_t_ = s.time_s;
      for (LagAnchor& an : lag_) an.set = false;
    }
    for (int k = 0; k < kLagAnchors; ++k) {
      LagAnchor& an = lag_[k];
      const Scalar dl = s.time_s - an.t;
      if (!an.set) {
        if (!(s.time_s - lag_origin_t_ >= kCorrelationLag_s * Scalar(k) / Scalar(kLagAnchors))) continue;
      } else if (dl >= kCorrelationLag_s && dl <= Scalar(3) * kCorrelationLag_s) {
        llocal_.add_row(map_row(B - an.B, u - an.u, v - an.v, Scalar(0)), zero, weight);
      } else if (dl < kCorrelationLag_s) {
        continue;  // not a lag yet
      }
      an.set = true;
      an.t = s.time_s;
      an.B = B;
      an.u = u;
      an.v = v;
    }
    have_prev_map_ = true;
    prev_map_t_ = s.time_s;
    prev_map_B_ = B;
    prev_map_u_ = u;
    prev_map_v_ = v;
  }

  ModelSet models_{all_models};
  IncrementalQR<Scalar, 4, 3> affine_;
  IncrementalQR<Scalar, 2, 1> diagonal_[3];
  IncrementalQR<Scalar, 1, 3> bias_;
  IncrementalQR<Scalar, 4, 1> sphere_;
  IncrementalQR<Scalar, 9, 1> ellipsoid_;
  // MAP data rows, their differences to the previous sample and over ~kCorrelationLag_s.
  IncrementalQR<Scalar, 16, 1> local_, dlocal_, llocal_;
  static constexpr Scalar kCorrelationLag_s = Scalar(1);
  static constexpr int kLagAnchors = 8;
  struct LagAnchor {
    bool set{false};
    Scalar t{0};
    Matrix3<Scalar> B{Matrix3<Scalar>::Identity()};
    Vector3<Scalar> u{Vector3<Scalar>::Zero()}, v{Vector3<Scalar>::Zero()};
  };
  LagAnchor lag_[kLagAnchors];
  bool have_prev_map_{false};
  Scalar prev_map_t_{0}, map_duration_s_{0}, lag_origin_t_{0};
  Matrix3<Scalar> prev_map_B_{Matrix3<Scalar>::Identity()};
  Vector3<Scalar> prev_map_u_{Vector3<Scalar>::Zero()}, prev_map_v_{Vector3<Scalar>::Zero()};
  CoverageAccumulator<Scalar> coverage_;
  Vector3<Scalar> o_{Vector3<Scalar>::Zero()};
  Scalar s0_{1};
  Vector3<Scalar> fsum_{Vector3<Scalar>::Zero()};
  Scalar fnorm_sum_{0}, wsum_{0};
  Vector3<Scalar> last_field_ned_{Vector3<Scalar>::Zero()};  // cache of |field_ned_uT| for consecutive equal fields
  Scalar last_field_norm_{0};
  long n_{0}, n_ref_{0}, rejected_{0};
  bool fixed_norm_{false};
  Vector3<Scalar> prev1_{Vector3<Scalar>::Zero()}, prev2_{Vector3<Scalar>::Zero()};
  Vector3<Scalar> d2sum_{Vector3<Scalar>::Zero()};
  Scalar d2w_{0};
  Vector3<Scalar> prevh1_{Vector3<Scalar>::Zero()}, prevh2_{Vector3<Scalar>::Zero()};
  bool prev_ref1_{false}, prev_ref2_{false};
  Matrix3<Scalar> spp_{Matrix3<Scalar>::Zero()}, sph_{Matrix3<Scalar>::Zero()}, shh_{Matrix3<Scalar>::Zero()};
  Scalar sw_{0};
  int n_prev_{0};
};

template <class Scalar> void CalibrationAccumulator<Scalar>::add(const Sample<Scalar>& s, Scalar weight) {
  // |q| > 1e-6 without the square root when |q|² is clearly above 1e-12.
  const Scalar qn2 = s.q_nb.squaredNorm();
  const bool q_ok = qn2 > Scalar(2e-12) || s.q_nb.norm() > Scalar(1e-6);
  if (!(weight > 0) || !detail::all_finite(s.mag_raw_uT) || !detail::all_finite(s.field_ned_uT) ||
      !detail::all_finite(s.q_nb.coeffs()) || !q_ok || !std::isfinite(weight)) {
    ++rejected_;
    return;
  }
  const Vector3<Scalar> h = s.field_body_uT();
  if (n_ == 0 && !fixed_norm_) {
    o_ = s.mag_raw_uT - h;
    const Scalar f = s.field_ned_uT.norm();
    s0_ = f > 0 ? f : std::max(s.mag_raw_uT.norm(), Scalar(1));
  }
  ++n_;
  // Second differences of consecutive raw readings (noise estimate).
  const bool ref = s.has_reference_heading;
  if (n_prev_ >= 2) {
    // Coefficient loops: each Eigen outer product is a template family of its own.
    Scalar d2[3], e2[3];
    for (int i = 0; i < 3; ++i) {
      d2[i] = s.mag_raw_uT(i) - Scalar(2) * prev1_(i) + prev2_(i);
      d2sum_(i) += weight * d2[i] * d2[i];
    }
    d2w_ += weight;
    if (ref && prev_ref1_ && prev_ref2_) {
      for (int i = 0; i < 3; ++i) e2[i] = h(i) - Scalar(2) * prevh1_(i) + prevh2_(i);
      for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 3; ++i) {
          spp_(i, j) += weight * d2[i] * d2[j];
          sph_(i, j) += weight * d2[i] * e2[j];
          shh_(i, j) += weight * e2[i] * e2[j];
        }
      sw_ += weight;
    }
  }
  prev2_ = prev1_;
  prev1_ = s.mag_raw_uT;
  prevh2_ = prevh1_;
  prevh1_ = h;
  prev_ref2_ = prev_ref1_;
  prev_ref1_ = ref;
  n_prev_ = std::min(n_prev_ + 1, 2);
  coverage_.add(s.q_nb, s.has_reference_heading);
  fsum_ += weight * s.field_ned_uT;
  if (s.field_ned_uT != last_field_ned_) {  // the model field changes with distance, not per sample
    last_field_ned_ = s.field_ned_uT;
    last_field_norm_ = s.field_ned_uT.norm();
  }
  fnorm_sum_ += weight * last_field_norm_;
  wsum_ += weight;
  const Vector3<Scalar> u = (s.mag_raw_uT - o_) / s0_;
  // Reference-free models.
  if (models_ & model_bit(FitKind::sphere))
    sphere_.add_row(Eigen::Matrix<Scalar, 4, 1>(2 * u.x(), 2 * u.y(), 2 * u.z(), Scalar(1)),
                    Eigen::Matrix<Scalar, 1, 1>(u.squaredNorm()), weight);
  if (models_ & model_bit(FitKind::ellipsoid)) {
    Eigen::Matrix<Scalar, 9, 1> q;  // element by element: a comma initialiser is a template of its own
    q(0) = u.x() * u.x();
    q(1) = u.y() * u.y();
    q(2) = u.z() * u.z();
    q(3) = 2 * u.x() * u.y();
    q(4) = 2 * u.x() * u.z();
    q(5) = 2 * u.y() * u.z();
    q(6) = 2 * u.x();
    q(7) = 2 * u.y();
    q(8) = 2 * u.z();
    ellipsoid_.add_row(q, Eigen::Matrix<Scalar, 1, 1>(Scalar(1)), weight);
  }
  if (!s.has_reference_heading) return;
  ++n_ref_;
  const Vector3<Scalar> v = h / s0_;
  if (models_ & model_bit(FitKind::affine))
    affine_.add_row(Eigen::Matrix<Scalar, 4, 1>(u.x(), u.y(), u.z(), Scalar(-1)), v, weight);
  if (models_ & model_bit(FitKind::diagonal))
    for (int i = 0; i < 3; ++i)
      diagonal_[i].add_row(Eigen::Matrix<Scalar, 2, 1>(u(i), Scalar(-1)), Eigen::Matrix<Scalar, 1, 1>(v(i)), weight);
  if (models_ & model_bit(FitKind::bias)) bias_.add_row(Eigen::Matrix<Scalar, 1, 1>(Scalar(1)), u - v, weight);
  if (models_ & prior_rows) add_prior_rows(s, u, v, weight);
}

// Maps a fit in the normalised affine form v = M u − c̃ (ϕ = (vec M row-major, c̃),
// covariance cov_phi) to θ = (soft_iron, bias): bias = o + s0 M⁻¹ c̃,
// d bias = M⁻¹ (s0 dc̃ − dM (bias − o)).
template <class Scalar>
detail::ModelFit<Scalar> CalibrationAccumulator<Scalar>::from_affine_form(
    FitKind k, const Matrix3<Scalar>& M, const Vector3<Scalar>& c, const Eigen::Matrix<Scalar, 12, 12>& cov_phi) const {
  detail::ModelFit<Scalar> f;
  Matrix3<Scalar> Mi;
  if (!detail::full_pivot_inverse(M.data(), 3, Mi.data()) || !detail::all_finite(c)) {
    f.status = Status::rank_deficient;
    f.reason = std::string(to_string(k)) + ": fitted soft-iron matrix is singular";
    return f;
  }
  const Vector3<Scalar> d = s0_ * (Mi * c);
  f.cal.fit = k;
  f.cal.soft_iron = M;
  f.cal.bias_uT = o_ + d;
  Scalar J[12 * 12] = {};  // column-major; ∂θ/∂ϕ
  for (int j = 0; j < 9; ++j) J[j + 12 * j] = 1;
  for (int i = 0; i < 3; ++i)
    for (int kk = 0; kk < 3; ++kk)
      for (int r = 0; r < 3; ++r) J[(9 + r) + 12 * (3 * i + kk)] = -Mi(r, i) * d(kk);
  for (int j = 0; j < 3; ++j)
    for (int r = 0; r < 3; ++r) J[(9 + r) + 12 * (9 + j)] = s0_ * Mi(r, j);
  detail::sandwich(J, 12, 12, cov_phi.data(), f.cov.data());
  f.has_cov = true;
  if (!detail::finite_cal(f.cal) || !detail::all_finite(f.cov)) {
    f.cal = Calibration<Scalar>::identity();
    f.cov.setZero();
    f.status = Status::rank_deficient;
    f.reason = std::string(to_string(k)) + ": non-finite parameters";
    return f;
  }
  f.status = Status::ok;
  return f;
}

template <class Scalar>
detail::ModelFit<Scalar> CalibrationAccumulator<Scalar>::solve_model(FitKind k, Scalar tol, Scalar eiv) const {
  detail::ModelFit<Scalar> f;
  Eigen::Matrix<Scalar, 12, 12> cov_phi = Eigen::Matrix<Scalar, 12, 12>::Zero();
  Matrix3<Scalar> M = Matrix3<Scalar>::Identity();
  Vector3<Scalar> c = Vector3<Scalar>::Zero();
  auto fail = [&](Status st, const std::string& why, int rank, int unk, Scalar cond) {
    detail::ModelFit<Scalar> r;
    r.status = st;
    r.reason = std::string(to_string(k)) + ": " + why;
    r.rank = rank;
    r.unknowns = unk;
    r.condition = std::isfinite(cond) ? cond : std::numeric_limits<Scalar>::max();
    r.n = (k == FitKind::sphere || k == FitKind::ellipsoid) ? n_ : n_ref_;
    return r;
  };
  auto cond_of = [](Scalar cnd) { return std::isfinite(cnd) ? cnd : std::numeric_limits<Scalar>::max(); };
  if (!(models_ & model_bit(k)))
    return fail(Status::invalid_input, "model not accumulated (CalibrationAccumulator built without it)", 0, 0,
                Scalar(0));
  switch (k) {
    case FitKind::affine: {
      const auto s = affine_.solve_core(tol);
      if (!s.ok()) return fail(s.status, s.reason, s.rank, 12, s.condition);
      // Plain arrays (column-major): x 4×3, cu 4×4.
      Scalar x[12], cu[16];
      for (int i = 0; i < 12; ++i) x[i] = s.x.data()[i];
      for (int i = 0; i < 16; ++i) cu[i] = s.cov_unit.data()[i];
      if (eiv > 0) {
        const Scalar su2 = (eiv / s0_) * (eiv / s0_) * affine_.weight_sum();
        const Scalar sub[4] = {su2, su2, su2, Scalar(0)};  // the constant column has no noise
        detail::eiv_corrected(affine_.r().data(), affine_.qty().data(), 4, 3, sub, x, cu);
      }
      Scalar sig2[3] = {s.sigma2(0), s.sigma2(1), s.sigma2(2)};
      if (eiv > 0 && s.n_rows > s.rank) {
        Scalar rx[12];  // R·x
        detail::multiply(affine_.r().data(), 4, 4, x, 3, rx);
        const Scalar wdof = s.weight_sum / Scalar(s.n_rows) * Scalar(s.n_rows - s.rank);
        for (int i = 0; i < 3; ++i) {
          Scalar dz2 = 0;
          for (int r = 0; r < 4; ++r) {
            const Scalar dz = affine_.qty()(r, i) - rx[r + 4 * i];
            dz2 += dz * dz;
          }
          sig2[i] = (affine_.rss()(i) + dz2) / wdof;
        }
      }
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) M(i, j) = x[j + 4 * i];
        c(i) = x[3 + 4 * i];
        const int idx[4] = {3 * i, 3 * i + 1, 3 * i + 2, 9 + i};
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b) cov_phi(idx[a], idx[b]) = sig2[i] * cu[a + 4 * b];
      }
      f = from_affine_form(k, M, c, cov_phi);
      for (int i = 0; i < 3; ++i) f.rms(i) = s.residual_rms(i) * s0_;
      f.rank = 3 * s.rank;
      f.condition = cond_of(s.condition);
      break;
    }
    case FitKind::diagonal: {
      int rank = 0;
      Scalar cond = 0;
      for (int i = 0; i < 3; ++i) {
        const auto s = diagonal_[i].solve_core(tol);
        rank += s.rank;
        cond = std::max(cond, cond_of(s.condition));
        if (!s.ok()) return fail(s.status, "axis " + std::string(1, char('x' + i)) + ": " + s.reason, rank, 6, cond);
        Scalar x[2] = {s.x(0, 0), s.x(1, 0)}, cu[4];
        for (int j = 0; j < 4; ++j) cu[j] = s.cov_unit.data()[j];
        if (eiv > 0) {
          const Scalar sub[2] = {(eiv / s0_) * (eiv / s0_) * diagonal_[i].weight_sum(), Scalar(0)};
          detail::eiv_corrected(diagonal_[i].r().data(), diagonal_[i].qty().data(), 2, 1, sub, x, cu);
        }
        Scalar sig2 = s.sigma2(0);
        if (eiv > 0 && s.n_rows > s.rank) {
          Scalar rx[2], dz2 = 0;  // R·x
          detail::multiply(diagonal_[i].r().data(), 2, 2, x, 1, rx);
          for (int r = 0; r < 2; ++r) dz2 += (diagonal_[i].qty()(r, 0) - rx[r]) * (diagonal_[i].qty()(r, 0) - rx[r]);
          sig2 = (diagonal_[i].rss()(0) + dz2) / (s.weight_sum / Scalar(s.n_rows) * Scalar(s.n_rows - s.rank));
        }
        M(i, i) = x[0];
        c(i) = x[1];
        const int idx[2] = {4 * i, 9 + i};
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b) cov_phi(idx[a], idx[b]) = sig2 * cu[a + 2 * b];
        f.rms(i) = s.residual_rms(0) * s0_;
      }
      const Vector3<Scalar> rms = f.rms;
      f = from_affine_form(k, M, c, cov_phi);
      f.rms = rms;
      f.rank = rank;
      f.condition = cond;
      break;
    }
    case FitKind::bias: {
      const auto s = bias_.solve_core(tol);
      if (!s.ok()) return fail(s.status, s.reason, 3 * s.rank, 3, s.condition);
      for (int i = 0; i < 3; ++i) {
        c(i) = s.x(0, i);
        cov_phi(9 + i, 9 + i) = s.sigma2(i) * s.cov_unit(0, 0);
      }
      f = from_affine_form(k, M, c, cov_phi);
      for (int i = 0; i < 3; ++i) f.rms(i) = s.residual_rms(i) * s0_;
      f.rank = 3 * s.rank;
      f.condition = cond_of(s.condition);
      break;
    }
    case FitKind::sphere: {
      const auto s = sphere_.solve_core(tol);
      if (!s.ok()) return fail(s.status, s.reason, s.rank, 4, s.condition);
      const Vector3<Scalar> b(s.x(0, 0), s.x(1, 0), s.x(2, 0));
      const Scalar r2 = s.x(3, 0) + b.squaredNorm();
      const Scalar F = mean_field_norm();
      if (!(r2 > 0) || !(F > 0)) return fail(Status::check_failed, "non-positive fitted radius² or model field", s.rank, 4, s.condition);
      const Scalar r = std::sqrt(r2);
      f.cal.fit = k;
      f.cal.bias_uT = o_ + s0_ * b;
      f.cal.soft_iron = (F / (s0_ * r)) * Matrix3<Scalar>::Identity();
      // Algebraic residual e ≈ 2 r δ (normalised units) → radial residual, raw µT.
      f.rms.setConstant(s.residual_rms(0) / (2 * r) * s0_);
      f.rank = s.rank;
      f.condition = cond_of(s.condition);
      f.status = detail::finite_cal(f.cal) ? Status::ok : Status::rank_deficient;
      break;
    }
    case FitKind::ellipsoid: {
      const auto s = ellipsoid_.solve_core(tol);
      if (!s.ok()) return fail(s.status, s.reason, s.rank, 9, s.condition);
      const auto& x = s.x;
      Matrix3<Scalar> Q;  // symmetric: (xx, yy, zz) on the diagonal, xy 3, xz 4, yz 5
      const int qi[9] = {0, 3, 4, 3, 1, 5, 4, 5, 2};
      for (int j = 0; j < 9; ++j) Q.data()[j] = x(qi[j], 0);
      const Vector3<Scalar> g(x(6, 0), x(7, 0), x(8, 0));
      Matrix3<Scalar> Qi, E;
      if (!detail::full_pivot_inverse(Q.data(), 3, Qi.data()))
        return fail(Status::rank_deficient, "quadric matrix is singular", s.rank, 9, s.condition);
      const Vector3<Scalar> ctr = -(Qi * g);
      const Scalar sc = Scalar(1) + ctr.dot(Q * ctr);
      const Matrix3<Scalar> Qn = Q / sc;
      Vector3<Scalar> ev;  // ascending
      if (!detail::symmetric_eigen(Qn.data(), 3, ev.data(), E.data()))
        return fail(Status::rank_deficient, "quadric matrix is not finite", s.rank, 9, s.condition);
      if (!(sc > 0) || !(ev.minCoeff() > 0))
        return fail(Status::check_failed,
                    "fitted quadric is not an ellipsoid (Q/s eigenvalues " + detail::fmt(double(ev(0))) + ", " +
                        detail::fmt(double(ev(1))) + ", " + detail::fmt(double(ev(2))) + "; need all > 0)",
                    s.rank, 9, s.condition);
      const Scalar F = mean_field_norm();
      if (!(F > 0)) return fail(Status::invalid_input, "model field is zero", s.rank, 9, s.condition);
      const Matrix3<Scalar> W = E * ev.cwiseSqrt().asDiagonal() * E.transpose();
      f.cal.fit = k;
      f.cal.bias_uT = o_ + s0_ * ctr;
      f.cal.soft_iron = W * (F / s0_);
      f.rms.setConstant(s.residual_rms(0) / (2 * sc) * F);
      f.rank = s.rank;
      f.condition = cond_of(s.condition);
      f.status = detail::finite_cal(f.cal) ? Status::ok : Status::rank_deficient;
      break;
    }
  }
  f.unknowns = k == FitKind::affine ? 12 : k == FitKind::diagonal ? 6 : k == FitKind::ellipsoid ? 9 : k == FitKind::sphere ? 4 : 3;
  f.n = (k == FitKind::sphere || k == FitKind::ellipsoid) ? n_ : n_ref_;
  if (f.status == Status::ok && !detail::finite_cal(f.cal)) {
    f.status = Status::rank_deficient;
    f.reason = std::string(to_string(k)) + ": non-finite parameters";
  }
  if (f.status != Status::ok) { f.cal = Calibration<Scalar>::identity(); f.cov.setZero(); f.has_cov = false; }
  return f;
}

template <class Scalar>
detail::ModelFit<Scalar> CalibrationAccumulator<Scalar>::solve_map(FitKind k, const CalibrationPrior<Scalar>& p,
                                                                   Scalar tol) const {
  detail::ModelFit<Scalar> f;
  f.n = n_ref_;
  const auto fail = [&](Status st, const std::string& why) {
    detail::ModelFit<Scalar> r;
    r.status = st;
    r.reason = std::string(to_string(k)) + ": " + why;
    r.n = n_ref_;
    return r;
  };
  if (!(models_ & prior_rows) || !reference_aided(k))
    return fail(Status::invalid_input, "MAP rows not accumulated (CalibrationAccumulator built without prior_rows)");
  if (!p.valid()) return fail(Status::invalid_input, "invalid prior (every sigma must be finite and > 0)");
  // Unknowns θ = (A = soft_iron⁻¹ row-major 0–8, b̃ 9–11, g = δF/s0 12–14). Unknowns
  // not in the model are held at their prior mean (diagonal: cross terms 0; bias: A = I).
  constexpr int NP = 15;
  using VecP = Eigen::Matrix<Scalar, NP, 1>;  // what IncrementalQR<NP, 1> takes; the rest in plain arrays
  // (column-major, small_dense.hpp: fixed-size Eigen expressions of new sizes
  // cost every file that includes the fit; docs/performance.md, compile time).
  bool free[NP];
  for (int j = 0; j < NP; ++j) {
    const bool diag = j < 9 && j % 4 == 0;
    free[j] = j < 9 ? (k == FitKind::affine || (k == FitKind::diagonal && diag)) : j < 12 ? true : p.estimate_local_field;
  }
  int nfree = 0;
  for (bool b : free) nfree += b ? 1 : 0;
  if (n_ref_ * 3 < nfree) return fail(Status::too_few_samples, std::to_string(n_ref_) + " samples with reference heading");
  if (!(mean_field_norm() > 0)) return fail(Status::invalid_input, "model field is zero");
  VecP mu;
  for (int j = 0; j < NP; ++j) mu(j) = j < 9 ? (j % 4 == 0 ? Scalar(1) : Scalar(0)) : j < 12 ? -o_(j - 9) / s0_ : Scalar(0);  // bias 0
  VecP sd;  // prior σ in θ's units
  for (int j = 0; j < NP; ++j)
    sd(j) = j < 9 ? (j % 4 == 0 ? p.scale_sigma : p.cross_sigma)
                  : j < 12 ? p.bias_sigma_uT / s0_
                           : (j < 14 ? p.local_horizontal_sigma_uT : p.local_vertical_sigma_uT) / s0_;
  // c_i(θ) (e_i = c_iᵀz, 16) and its Jacobian over θ (16×NP), into c and J.
  const auto coef = [](const VecP& th, int i, Scalar* c) {
    for (int r = 0; r < 16; ++r) c[r] = 0;
    for (int j = 0; j < 3; ++j) {
      const Scalar a = th(3 * i + j);
      for (int m = 0; m < 3; ++m) c[3 * j + m] = -a * th(12 + m);
      c[9 + j] = -a;
    }
    c[12] = -th(9 + i);
    c[13 + i] = 1;
  };
  const auto jac = [](const VecP& th, int i, Scalar* J) {
    for (int r = 0; r < 16 * NP; ++r) J[r] = 0;
    for (int j = 0; j < 3; ++j) {
      for (int m = 0; m < 3; ++m) {
        J[(3 * j + m) + 16 * (3 * i + j)] = -th(12 + m);
        J[(3 * j + m) + 16 * (12 + m)] = -th(3 * i + j);
      }
      J[(9 + j) + 16 * (3 * i + j)] = -1;
    }
    J[12 + 16 * (9 + i)] = -1;
  };
  // Σ_i e_i² at θ over the rows of a QR (plain or differenced).
  const auto sum_sq3 = [&](const IncrementalQR<Scalar, 16, 1>& q, const VecP& th) {
    Scalar t = 0;
    for (int i = 0; i < 3; ++i) {
      Scalar c[16], rc[16];
      coef(th, i, c);
      detail::multiply(q.r().data(), 16, 16, c, 1, rc);
      for (int r = 0; r < 16; ++r) t += rc[r] * rc[r];
    }
    return t;
  };
  // The data rows' factor with the reference noise's share removed from the normal
  // equations (CalibrationPrior::reference_heading_sigma_deg, reference_tilt_sigma_deg):
  // G = RᵀR − σ²·N on the (B, v) block, refactored by detail::psd_factor (G is only
  // semi-definite, v being B·F/s0; what the correction's sampling noise makes
  // negative is dropped). The plain R without a stated σ.
  Scalar Rd[16 * 16];
  for (int i = 0; i < 16 * 16; ++i) Rd[i] = local_.r().data()[i];
  if (p.reference_heading_sigma_deg > Scalar(0) || p.reference_tilt_sigma_deg > Scalar(0)) {
    const Scalar sh = deg_to_rad(p.reference_heading_sigma_deg), st = deg_to_rad(p.reference_tilt_sigma_deg);
    Scalar G[16 * 16];
    detail::gram(Rd, 16, 16, G);
    // A reference attitude error δ about the NED axis a makes B = R_b←NED into
    // B·(I − δ·K_a), K_a = [e_a]×, so a row z = (B row-major, v = B·F/s0, 1, u) moves
    // by −δ·n_a, n_a = (B·K_a, B·K_a·F/s0) = T_a·vec(B): linear in vec(B) for a
    // fixed field (the model field moves by nT over a walk; its mean is used). So
    // Σ w·n_a·n_aᵀ = T_a·S·T_aᵀ with S = Σ w·vec(B)·vec(B)ᵀ, the rows' own 9×9 block:
    // no per-sample work. Plain loops (cheap to compile).
    const Vector3<Scalar> F = mean_field_ned() / s0_;
    Scalar S[9][9];
    for (int r = 0; r < 9; ++r)
      for (int c = 0; c < 9; ++c) S[r][c] = G[r + 16 * c];
    const auto subtract = [&](const Scalar (&K)[3][3], Scalar var) {
      Scalar T[12][9] = {}, TS[12][9] = {};
      for (int j = 0; j < 3; ++j)
        for (int m = 0; m < 3; ++m) {
          for (int col = 0; col < 3; ++col) T[3 * j + col][3 * j + m] = K[m][col];  // (B·K)(j, col) = Σ_m B(j, m)·K(m, col)
          T[9 + j][3 * j + m] = K[m][0] * F.x() + K[m][1] * F.y() + K[m][2] * F.z();  // (B·K·F)(j)
        }
      for (int a = 0; a < 12; ++a)
        for (int c = 0; c < 9; ++c)
          for (int d = 0; d < 9; ++d) TS[a][c] += T[a][d] * S[d][c];
      for (int a = 0; a < 12; ++a)
        for (int b = 0; b < 12; ++b) {
          Scalar n = 0;
          for (int c = 0; c < 9; ++c) n += TS[a][c] * T[b][c];
          G[a + 16 * b] -= var * n;
        }
    };
    const Scalar down[3][3] = {{0, -1, 0}, {1, 0, 0}, {0, 0, 0}};   // [e_down]×
    const Scalar north[3][3] = {{0, 0, 0}, {0, 0, -1}, {0, 1, 0}};  // [e_north]×
    const Scalar east[3][3] = {{0, 0, 1}, {0, 0, 0}, {-1, 0, 0}};   // [e_east]×
    if (sh > 0) subtract(down, sh * sh);
    if (st > 0) {
      subtract(north, st * st);
      subtract(east, st * st);
    }
    Scalar U[16 * 16], work[16 * 16];
    int perm[16];
    if (detail::psd_factor(G, 16, U, work, perm))
      for (int i = 0; i < 16 * 16; ++i) Rd[i] = U[i];
  }
  VecP theta = mu;
  detail::LsqCore<Scalar> sol;
  // Gauss-Newton at data-row σ `sig` from θ: the three axes' rows R·J_i Δ = −R·c_i,
  // one prior row per free unknown, a unit row (Δ = 0) per held one.
  const auto solve_at = [&](Scalar sig, VecP& th) {
    detail::LsqCore<Scalar> s;
    for (int it = 0; it < 30; ++it) {
      IncrementalQR<Scalar, NP, 1> q;
      using Obs = typename IncrementalQR<Scalar, NP, 1>::RowK;
      VecP a;
      for (int i = 0; i < 3; ++i) {
        Scalar J[16 * NP], c[16], RJ[16 * NP], Rc[16];
        jac(th, i, J);
        coef(th, i, c);
        detail::multiply(Rd, 16, 16, J, NP, RJ);
        detail::multiply(Rd, 16, 16, c, 1, Rc);
        for (int r = 0; r < 16; ++r) {
          for (int j = 0; j < NP; ++j) a(j) = free[j] ? RJ[r + 16 * j] / sig : Scalar(0);
          q.add_row(a, Obs(-Rc[r] / sig));
        }
      }
      for (int j = 0; j < NP; ++j) {
        for (int l = 0; l < NP; ++l) a(l) = 0;
        if (free[j]) {
          a(j) = Scalar(1) / sd(j);
          q.add_row(a, Obs((mu(j) - th(j)) / sd(j)));
        } else {
          a(j) = 1;
          q.add_row(a, Obs(Scalar(0)));
        }
      }
      s = q.solve_core(tol);
      if (!s.ok()) return s;
      // Converged when the step is below 1e-7 (gains) / 1e-6 (bias and field, in
      // units of s0), or at the Scalar's resolution (float: ~1e-5).
      const Scalar floor = Scalar(100) * std::numeric_limits<Scalar>::epsilon();
      Scalar step_gain = 0, step_rest = 0;
      for (int j = 0; j < NP; ++j) {
        const Scalar dj = s.x(j, 0);
        th(j) += dj;
        (j < 9 ? step_gain : step_rest) = std::max(j < 9 ? step_gain : step_rest, std::abs(dj));
      }
      if (!detail::all_finite(th)) {
        s.status = Status::rank_deficient;
        s.reason = "MAP iteration diverged";
        return s;
      }
      if (step_gain < std::max(Scalar(1e-7), floor) && step_rest < std::max(Scalar(1e-6), floor)) break;
    }
    return s;
  };
  Scalar neff = Scalar(n_ref_), sig_row = std::max(p.min_data_sigma_uT, Scalar(1)) / s0_;  // first guess: 1 µT
  const Scalar wmean = local_.rows() > 0 ? local_.weight_sum() / Scalar(local_.rows()) : Scalar(1);
  // The data-row σ from the residuals and their correlation, re-estimated until settled.
  for (int it = 0; it < 5; ++it) {
    sol = solve_at(sig_row, theta);
    if (!sol.ok()) return fail(sol.status, sol.reason);
    // Residual σ per row and the residuals' lag-1 autocorrelation at this θ.
    const Scalar rows = Scalar(3 * local_.rows());
    const Scalar s2 = sum_sq3(local_, theta) / (wmean * std::max(Scalar(1), rows - Scalar(nfree)));
    Scalar rho = 0;
    if (dlocal_.rows() > 10 && s2 > 0) {
      const Scalar d2 = sum_sq3(dlocal_, theta) / (wmean * Scalar(3 * dlocal_.rows()));
      rho = std::min(Scalar(0.999), std::max(Scalar(0), Scalar(1) - d2 / (Scalar(2) * s2)));
    }
    neff = Scalar(n_ref_) * (Scalar(1) - rho) / (Scalar(1) + rho);
    // The residuals' correlation at the 1 s lag, ρ_L: errors that follow the motion
    // (time lag, misalignment, field gradients along the path) stay correlated for
    // seconds, white noise does not. Model: a white part plus a slow part of
    // variance fraction `slow` (ρ_L less twice its sampling σ √(2/(3 n_L)) for white residuals)
    // and correlation time T = −L/ln ρ_L; the variance of a mean over the log is then
    // s²·((1 − slow)/N + slow·2T/duration), i.e. N_eff = 1 / ((1 − slow)/N + slow·2T/duration).
    bool motion_errors = true;  // until the 1 s correlation says otherwise
    if (llocal_.rows() >= 5 && s2 > 0 && map_duration_s_ > 0) {
      const Scalar dL = sum_sq3(llocal_, theta) / (wmean * Scalar(3 * llocal_.rows()));
      const Scalar rhoL = std::min(Scalar(0.999), Scalar(1) - dL / (Scalar(2) * s2));
      const Scalar slow = rhoL - Scalar(2) * std::sqrt(Scalar(2) / Scalar(3 * llocal_.rows()));
      motion_errors = slow > 0;
      if (slow > 0) {
        const Scalar T = -kCorrelationLag_s / std::log(rhoL);
        neff = std::min(neff, Scalar(1) / ((Scalar(1) - slow) / Scalar(n_ref_) + slow * Scalar(2) * T / map_duration_s_));
      }
    }
    // Where the residuals follow the motion at all (or the log is too short to
    // tell), their biases do not average out as a correlation time suggests: at
    // most one sample per correlation_time_s. White residuals keep their count.
    if (motion_errors && p.correlation_time_s > 0 && map_duration_s_ > 0)
      neff = std::min(neff, map_duration_s_ / p.correlation_time_s);
    neff = std::max(std::min(Scalar(n_ref_), Scalar(10)), neff);
    const Scalar next = std::max(p.min_data_sigma_uT / s0_, std::sqrt(s2)) * std::sqrt(Scalar(n_ref_) / neff);
    const bool settled = std::abs(next - sig_row) <= Scalar(0.01) * sig_row;
    sig_row = next;
    if (settled) break;
  }
  sol = solve_at(sig_row, theta);
  if (!sol.ok()) return fail(sol.status, sol.reason);
  // Back to the affine form of calibration.hpp: M = A⁻¹, c̃ = M b̃, and the
  // covariance through dM = −M dA M, dc̃ = −M dA c̃ + M db̃.
  Matrix3<Scalar> A;
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) A(i, c) = theta(3 * i + c);
  Matrix3<Scalar> M;
  if (!detail::full_pivot_inverse(A.data(), 3, M.data())) return fail(Status::rank_deficient, "fitted distortion is singular");
  const Vector3<Scalar> c = M * Vector3<Scalar>(theta(9), theta(10), theta(11));
  Eigen::Matrix<Scalar, 12, 12> G = Eigen::Matrix<Scalar, 12, 12>::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int a2 = 0; a2 < 3; ++a2)
        for (int b2 = 0; b2 < 3; ++b2) {
          G(3 * i + j, 3 * a2 + b2) = -M(i, a2) * M(b2, j);  // ∂M_ij/∂A_ab
          if (j == 0) G(9 + i, 3 * a2 + b2) = -M(i, a2) * c(b2);  // ∂c̃_i/∂A_ab
        }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) G(9 + i, 9 + j) = M(i, j);
  Eigen::Matrix<Scalar, 12, 12> cov_a;
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 12; ++i) cov_a(i, j) = free[i] && free[j] ? sol.cov_unit(i, j) : Scalar(0);
  Eigen::Matrix<Scalar, 12, 12> cov_phi;
  detail::sandwich(G.data(), 12, 12, cov_a.data(), cov_phi.data());
  f = from_affine_form(k, M, c, cov_phi);
  f.n = n_ref_;
  if (f.status != Status::ok) return f;
  for (int i = 0; i < NP; ++i)
    for (int j = 0; j < NP; ++j)
      f.cov_map[static_cast<std::size_t>(i + NP * j)] = free[i] && free[j] ? sol.cov_unit(i, j) : Scalar(0);
  // Calibrated residual RMS per axis: M·e, from the residuals' cross sums.
  Scalar C[16 * 3], RC[16 * 3];
  for (int i = 0; i < 3; ++i) coef(theta, i, C + 16 * i);
  detail::multiply(local_.r().data(), 16, 16, C, 3, RC);
  Matrix3<Scalar> E;
  detail::gram(RC, 16, 3, E.data());
  const Matrix3<Scalar> Ec = M * E * M.transpose();
  for (int i = 0; i < 3; ++i)
    f.rms(i) = local_.weight_sum() > 0 ? std::sqrt(std::max(Scalar(0), Ec(i, i)) / local_.weight_sum()) * s0_ : Scalar(0);
  f.prior = true;
  if (p.estimate_local_field) {
    for (int i = 0; i < 3; ++i) {
      f.dF(i) = theta(12 + i) * s0_;
      f.dF_std(i) = std::sqrt(std::max(Scalar(0), sol.cov_unit(12 + i, 12 + i))) * s0_;
    }
  }
  f.data_sigma = sig_row * s0_;
  f.neff = neff;
  f.rank = sol.rank;
  f.condition = std::isfinite(sol.condition) ? sol.condition : std::numeric_limits<Scalar>::max();
  f.unknowns = nfree;
  return f;
}

template <class Scalar>
FitResult<Scalar> CalibrationAccumulator<Scalar>::solve(const FitOptions<Scalar>& opt) const {
  FitResult<Scalar> r;
  r.coverage = coverage_.report(opt.coverage);
  Vector3<Scalar> F = mean_field_ned();
  const EvaluationAttitudes<Scalar>& ev = opt.evaluation;
  detail::ModelFit<Scalar> chosen;
  Scalar eiv = 0;
  const bool map = opt.prior.enabled && (!opt.kind || reference_aided(*opt.kind));
  if (opt.errors_in_variables && !map) {
    // One σ for all axes (the mean variance): the per-axis estimates differ only by noise.
    if (opt.mag_noise_uT >= 0) {
      eiv = opt.mag_noise_uT;
    } else {
      // T from the uncorrected fit (affine, else diagonal) removes the motion.
      detail::ModelFit<Scalar> plain = solve_model(FitKind::affine, opt.rank_tolerance, Scalar(0));
      if (plain.status != Status::ok) plain = solve_model(FitKind::diagonal, opt.rank_tolerance, Scalar(0));
      const Vector3<Scalar> sn = estimated_mag_noise_uT(plain.status == Status::ok ? &plain.cal : nullptr);
      eiv = std::sqrt(sn.cwiseAbs2().mean());
    }
  }
  r.mag_noise_uT = eiv;
  const auto fit_of = [&](FitKind k) {
    return map ? solve_map(k, opt.prior, opt.rank_tolerance) : solve_model(k, opt.rank_tolerance, eiv);
  };
  if (opt.kind) {
    chosen = fit_of(*opt.kind);
    r.kind = *opt.kind;
  } else {
    const FitKind order[3] = {FitKind::affine, FitKind::diagonal, FitKind::bias};  // richest first
    detail::ModelFit<Scalar> fits[3];
    for (int i = 0; i < 3; ++i) fits[i] = fit_of(order[i]);
    chosen = fits[detail::choose_model(fits, order, F, ev, map, r)];
  }
  if (map && chosen.status == Status::ok) {
    // The heading uncertainty is evaluated in the field the sensor sees (model + δF).
    F += chosen.dF;
    r.prior_used = true;
    r.local_field_estimated = opt.prior.estimate_local_field;
    r.local_field_offset_ned_uT = chosen.dF;
    r.local_field_stddev_uT = chosen.dF_std;
    r.data_sigma_uT = chosen.data_sigma;
    r.effective_samples = chosen.neff;
    const Vector3<Scalar> sn = estimated_mag_noise_uT(&chosen.cal);
    r.mag_noise_uT = std::sqrt(sn.cwiseAbs2().mean());
  }
  r.calibration = chosen.cal;
  r.residual_rms_uT = chosen.rms;
  r.covariance = chosen.cov;
  r.has_covariance = chosen.has_cov;
  r.stddev = chosen.cov.diagonal().cwiseMax(Scalar(0)).cwiseSqrt();
  r.rank = chosen.rank;
  r.unknowns = chosen.unknowns;
  r.condition = chosen.condition;
  r.n_samples = chosen.n;
  if (chosen.has_cov && chosen.status == Status::ok) {
    r.predicted_deviation_sigma_uT = map ? map_deviation_sigma_uT(chosen, F, ev)
                                         : predicted_field_sigma_uT(chosen.cal, chosen.cov, F, ev);
    r.predicted_heading_sigma_deg = predicted_heading_sigma_deg(chosen.cal, chosen.cov, F, ev);
    r.heading_sigma_by_ring_deg.resize(static_cast<std::size_t>(ev.rings()));
    predicted_heading_sigma_by_ring_deg(chosen.cal, chosen.cov, F, ev, r.heading_sigma_by_ring_deg.data());
  }
  if (chosen.status != Status::ok) {
    r.status = chosen.status;
    r.reason = chosen.reason;
    return r;
  }
  r.status = Status::ok;
  if (opt.enforce_coverage) {
    if (opt.coverage_by_uncertainty) {
      if (chosen.n < opt.coverage.min_samples) {
        r.status = Status::too_few_samples;
        r.reason = std::to_string(chosen.n) + " samples < " + std::to_string(opt.coverage.min_samples) + " required";
      } else if (!r.has_covariance) {
        r.status = Status::insufficient_coverage;
        r.reason = std::string(to_string(r.kind)) + " has no covariance to predict heading uncertainty from";
      } else if (!(r.predicted_heading_sigma_deg <= opt.max_predicted_heading_sigma_deg)) {
        r.status = Status::insufficient_coverage;
        r.reason = "predicted heading uncertainty " + detail::fmt(double(r.predicted_heading_sigma_deg), "%.2f") +
                   "° > " + detail::fmt(double(opt.max_predicted_heading_sigma_deg), "%.2f") + "° allowed";
      }
    } else if (!r.coverage.ok()) {
      r.status = r.coverage.status;
      r.reason = r.coverage.reason;
    }
  }
  return r;
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty; precompiled.hpp).
#define MAGCAL_CALIBRATION_ACCUMULATOR_INSTANCES(EXTERN, S) \
  EXTERN template class CalibrationAccumulator<S>;
MAGCAL_EXTERN_INSTANCES(MAGCAL_CALIBRATION_ACCUMULATOR_INSTANCES)

}  // namespace magcal
