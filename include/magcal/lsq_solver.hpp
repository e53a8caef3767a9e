#pragma once
/// @file lsq_solver.hpp
/// @brief Linear least squares by QR: batch (column-pivoted Householder) and
/// incremental (Givens rotations, O(1) memory), several right-hand sides sharing
/// one design matrix, with rank, condition, residual RMS and parameter covariance.
///
/// Problem: minimise Σ_i w_i (y_ik − a_iᵀ x_k)² for each right-hand side k, with
/// a_i ∈ R^P the design row and y_i ∈ R^K the observations of sample i.
///
/// Both solvers reduce the (weighted) problem to an upper-triangular R (P×P)
/// and z = Qᵀy (P×K) plus the residual sum of squares that QR rotates out, and
/// then finish identically (detail::finish_least_squares): the columns of R are
/// equilibrated to unit norm, R·D⁻¹ is decomposed by a P×P JacobiSVD, and
///   - rank      = \#singular values > rank_tolerance · largest,
///   - condition = σ_max / σ_min of the equilibrated R (∞ if σ_min = 0),
///   - X         = D⁻¹ V Σ⁺ Uᵀ z (minimum-norm if rank deficient),
///   - (RᵀR)⁻¹   = D⁻¹ V Σ⁺² Vᵀ D⁻¹ (pseudo-inverse if rank deficient),
///   - σ_k²      = RSS_k / (n − rank)  (weighted: RSS_k / (W·(n − rank)/n)),
///   - cov(x_k)  = σ_k² (RᵀR)⁻¹.
/// Equilibration makes the rank tolerance relative and scale free (a column in µT
/// and a column of −1 are compared fairly).
///
/// Eigen's ColPivHouseholderQR::info() always reports success, so the batch path
/// sets an explicit threshold and checks rank() itself.
///
/// No exceptions; no heap allocation in IncrementalQR::add_row (fixed-size Eigen).

#include "magcal/precompiled.hpp"
#include "magcal/robust_statistics.hpp"
#include "magcal/status.hpp"

#include <Eigen/Core>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace magcal {

/// Default relative rank tolerance of the equilibrated R: a singular value below
/// tolerance × the largest one counts as zero. 1e-9 for double (data noise is far
/// above rounding), 1e-4 for float (rounding of ~1e3 accumulated rows is ~1e-5).
template <class Scalar> constexpr Scalar default_rank_tolerance() { return Scalar(1e-9); }
/// The float specialisation of default_rank_tolerance(): 1e-4.
template <> constexpr float default_rank_tolerance<float>() { return 1e-4f; }

/// Result of a least-squares solve with P unknowns and K right-hand sides.
template <class Scalar, int P, int K> struct LsqSolution {
  using MatrixPK = Eigen::Matrix<Scalar, P, K>;  ///< P unknowns × K right-hand sides (the solution X)
  using MatrixPP = Eigen::Matrix<Scalar, P, P>;  ///< P × P (covariance of one right-hand side)
  using VectorK = Eigen::Matrix<Scalar, K, 1>;   ///< one value per right-hand side

  Status status{Status::invalid_input};  ///< ok, or why not (too_few_samples, rank_deficient, invalid_input)
  std::string reason;                          ///< human-readable; empty when ok
  MatrixPK x{MatrixPK::Zero()};                ///< solution, column k for right-hand side k
  VectorK residual_rms{VectorK::Zero()};       ///< sqrt(RSS_k / W), unit of y
  VectorK rss{VectorK::Zero()};                ///< weighted residual sum of squares per RHS
  VectorK sigma2{VectorK::Zero()};             ///< residual variance σ_k² (unit of y)²
  MatrixPP cov_unit{MatrixPP::Zero()};         ///< (RᵀR)⁻¹ = (AᵀWA)⁻¹ (pseudo-inverse if deficient)
  int rank{0};                                 ///< numerical rank of the design
  Scalar condition{std::numeric_limits<Scalar>::infinity()};  ///< of the equilibrated design
  long n_rows{0};                              ///< rows with non-zero weight
  Scalar weight_sum{0};                        ///< W = Σ w_i

  /// Parameter covariance σ_k² (RᵀR)⁻¹ of right-hand side k (unit of x_k squared).
  MatrixPP covariance(int k) const { return sigma2(k) * cov_unit; }
  /// Parameter standard deviations of right-hand side k.
  Eigen::Matrix<Scalar, P, 1> stddev(int k) const {
    return covariance(k).diagonal().cwiseMax(Scalar(0)).cwiseSqrt();
  }
  /// True when status is Status::ok (full rank, enough rows).
  bool ok() const { return status == Status::ok; }
};

namespace detail {

// GCC's -Wmaybe-uninitialized misfires inside Eigen's fixed-size JacobiSVD at -O2.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

template <class Derived> bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return ((m.array() - m.array()).array() == (m.array() - m.array()).array()).all();
}

/// The rank-revealing core of finish_least_squares, on dynamic sizes: the SVD is
/// then compiled once per scalar instead of once per problem size (it runs once per
/// solve, never per sample). Rs is the equilibrated R (P×P), z (P×K), both taken by
/// reference (no copy of the fixed-size inputs).
template <class Scalar> struct SvdCore {
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> x;         ///< P×K, Rs⁺ z
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> cov_unit;  ///< P×P, (Rsᵀ Rs)⁺
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> dropped_rss;            ///< K: |Uᵀz|² in the dropped directions
  int rank{0};                                                     ///< singular values kept
  Scalar condition{0};                                             ///< σ_max / σ_min of Rs (∞ if σ_min = 0)
};

template <class Scalar>
SvdCore<Scalar> svd_core(const Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>& Rs,
                         const Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>& z,
                         Scalar rank_tolerance) {
  using MatX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using VecX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  const Eigen::Index P = Rs.rows();
  SvdCore<Scalar> c;
  // Rs is square: no QR preconditioner (what the fixed-size square case does anyway).
  const Eigen::JacobiSVD<MatX, Eigen::NoQRPreconditioner> svd(Rs, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const VecX& sv = svd.singularValues();  // descending
  const Scalar smax = sv(0);
  VecX sinv = VecX::Zero(P);
  for (Eigen::Index j = 0; j < P; ++j)
    if (smax > 0 && sv(j) > rank_tolerance * smax) {
      sinv(j) = Scalar(1) / sv(j);
      ++c.rank;
    }
  c.condition = sv(P - 1) > 0 ? smax / sv(P - 1) : std::numeric_limits<Scalar>::infinity();
  const MatX uz = svd.matrixU().transpose() * z;
  c.x = svd.matrixV() * (sinv.asDiagonal() * uz);
  const MatX VS = svd.matrixV() * sinv.asDiagonal();
  c.cov_unit = VS * VS.transpose();
  c.dropped_rss = VecX::Zero(z.cols());
  for (Eigen::Index j = c.rank; j < P; ++j) c.dropped_rss += uz.row(j).transpose().cwiseAbs2();
  return c;
}

/// Common finish of both solvers from R (P×P, any square factor with RᵀR = AᵀWA),
/// z (P×K) with R x ≈ z, and the RSS already rotated out of R (K).
template <class Scalar, int P, int K>
LsqSolution<Scalar, P, K> finish_least_squares(const Eigen::Matrix<Scalar, P, P>& R,
                                               const Eigen::Matrix<Scalar, P, K>& z,
                                               const Eigen::Matrix<Scalar, K, 1>& rss_out,
                                               long n_rows, Scalar weight_sum,
                                               Scalar rank_tolerance) {
  LsqSolution<Scalar, P, K> s;
  s.n_rows = n_rows;
  s.weight_sum = weight_sum;
  if (!all_finite(R) || !all_finite(z) || !all_finite(rss_out)) {
    s.status = Status::invalid_input;
    s.reason = "non-finite value in the least-squares input";
    return s;
  }
  if (n_rows < P) {
    s.status = Status::too_few_samples;
    s.reason = std::to_string(n_rows) + " samples < " + std::to_string(P) + " unknowns";
  }
  // Equilibrate: D = column norms of R (= sqrt(diag(AᵀWA))).
  Eigen::Matrix<Scalar, P, 1> d = R.colwise().norm().transpose();
  const Scalar dmax = d.maxCoeff();
  Eigen::Matrix<Scalar, P, 1> dinv;
  for (int j = 0; j < P; ++j)
    dinv(j) = (d(j) > std::numeric_limits<Scalar>::min() * Scalar(1e3) && dmax > 0 &&
               d(j) > dmax * std::numeric_limits<Scalar>::epsilon())
                  ? Scalar(1) / d(j)
                  : Scalar(0);  // an all-zero column: that unknown is undetermined
  const Eigen::Matrix<Scalar, P, P> Rs = R * dinv.asDiagonal();
  const SvdCore<Scalar> c = svd_core<Scalar>(Rs, z, rank_tolerance);
  s.rank = c.rank;
  s.condition = c.condition;
  s.x = dinv.asDiagonal() * c.x;
  s.cov_unit = dinv.asDiagonal() * c.cov_unit * dinv.asDiagonal();
  // Components of z in the dropped directions are residual too.
  const Eigen::Matrix<Scalar, K, 1> rss = rss_out + c.dropped_rss;
  s.rss = rss;
  if (weight_sum > 0) s.residual_rms = (rss / weight_sum).cwiseSqrt();
  const long dof = n_rows - s.rank;
  if (dof > 0 && weight_sum > 0) {
    const Scalar w_per_row = weight_sum / Scalar(n_rows);
    s.sigma2 = rss / (w_per_row * Scalar(dof));
  }
  if (s.status == Status::too_few_samples) return s;
  if (s.rank < P) {
    s.status = Status::rank_deficient;
    s.reason = "design rank " + std::to_string(s.rank) + " < " + std::to_string(P) +
               " unknowns (relative singular-value tolerance " + std::to_string(rank_tolerance) + ")";
    return s;
  }
  if (!all_finite(s.x) || !all_finite(s.cov_unit) || !all_finite(s.sigma2)) {
    s.x.setZero();
    s.cov_unit.setZero();
    s.status = Status::rank_deficient;
    s.reason = "non-finite least-squares solution";
    return s;
  }
  s.status = Status::ok;
  return s;
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace detail

/// Batch weighted least squares by column-pivoted Householder QR.
/// @param A design matrix, N×P (one row per sample)
/// @param Y observations, N×K (one column per right-hand side)
/// @param w optional per-row weights (N, ≥ 0); empty means all 1
/// @param rank_tolerance relative pivot threshold (ColPivHouseholderQR::setThreshold
///        on the column-equilibrated A) and singular-value tolerance of the finish
/// @return solution, rank, condition, residual RMS, covariance; status
///         too_few_samples (N < P), rank_deficient, or invalid_input (NaN/Inf,
///         size mismatch, negative weight). Output is always finite.
template <class Scalar, int P, int K>
LsqSolution<Scalar, P, K> solve_least_squares(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, P>& A, const Eigen::Matrix<Scalar, Eigen::Dynamic, K>& Y,
    const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& w = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>(),
    Scalar rank_tolerance = default_rank_tolerance<Scalar>()) {
  using MatrixNP = Eigen::Matrix<Scalar, Eigen::Dynamic, P>;
  using MatrixNK = Eigen::Matrix<Scalar, Eigen::Dynamic, K>;
  LsqSolution<Scalar, P, K> bad;
  const Eigen::Index n = A.rows();
  if (Y.rows() != n || (w.size() != 0 && w.size() != n)) {
    bad.reason = "least squares: row counts of A, Y and weights differ";
    return bad;
  }
  if (!detail::all_finite(A) || !detail::all_finite(Y) || (w.size() && !detail::all_finite(w)) ||
      (w.size() && (w.array() < 0).any())) {
    bad.reason = "least squares: non-finite input or negative weight";
    return bad;
  }
  // Rows with zero weight are dropped (they carry no information).
  MatrixNP Aw(n, P);
  MatrixNK Yw(n, K);
  long rows = 0;
  Scalar wsum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Scalar wi = w.size() ? w(i) : Scalar(1);
    if (!(wi > 0)) continue;
    const Scalar sw = std::sqrt(wi);
    Aw.row(rows) = sw * A.row(i);
    Yw.row(rows) = sw * Y.row(i);
    ++rows;
    wsum += wi;
  }
  Aw.conservativeResize(rows, P);
  Yw.conservativeResize(rows, K);
  Eigen::Matrix<Scalar, P, P> R = Eigen::Matrix<Scalar, P, P>::Zero();
  Eigen::Matrix<Scalar, P, K> z = Eigen::Matrix<Scalar, P, K>::Zero();
  Eigen::Matrix<Scalar, K, 1> rss = Eigen::Matrix<Scalar, K, 1>::Zero();
  if (rows == 0) return detail::finish_least_squares<Scalar, P, K>(R, z, rss, 0, 0, rank_tolerance);
  // Equilibrated QR with an explicit threshold: info() is always "success".
  Eigen::Matrix<Scalar, P, 1> cn = Aw.colwise().norm().transpose();
  Eigen::Matrix<Scalar, P, 1> cinv;
  for (int j = 0; j < P; ++j) cinv(j) = cn(j) > 0 ? Scalar(1) / cn(j) : Scalar(0);
  const MatrixNP As = Aw * cinv.asDiagonal();
  Eigen::ColPivHouseholderQR<MatrixNP> qr(As);
  qr.setThreshold(rank_tolerance);
  const Eigen::Index qr_rank = qr.rank();
  const MatrixNK QtY = qr.householderQ().adjoint() * Yw;
  const Eigen::Index top = std::min<Eigen::Index>(rows, P);
  // R of A (unscaled) with the pivoting undone: A = Q · (R_s Πᵀ D).
  Eigen::Matrix<Scalar, P, P> Rs = Eigen::Matrix<Scalar, P, P>::Zero();
  Rs.topRows(top) = qr.matrixQR().topRows(top).template triangularView<Eigen::Upper>();
  const Eigen::Matrix<Scalar, P, P> Rperm = Rs * qr.colsPermutation().transpose();
  R = Rperm * cn.asDiagonal();
  z.topRows(top) = QtY.topRows(top);
  if (rows > P) rss = QtY.bottomRows(rows - P).colwise().squaredNorm().transpose();
  LsqSolution<Scalar, P, K> s = detail::finish_least_squares<Scalar, P, K>(R, z, rss, rows, wsum, rank_tolerance);
  if (s.status == Status::ok && qr_rank < P) {
    s.status = Status::rank_deficient;
    s.reason = "Householder QR rank " + std::to_string(qr_rank) + " < " + std::to_string(P) + " unknowns";
  }
  return s;
}

/// Incremental weighted least squares: keeps R (P×P upper triangular), z = Qᵀy
/// (P×K) and the residual sums of squares, updated one row at a time by Givens
/// rotations. O(1) memory, no heap allocation. solve() equals the batch result
/// (up to rounding).
template <class Scalar, int P, int K> class IncrementalQR {
 public:
  using RowP = Eigen::Matrix<Scalar, P, 1>;  ///< one design row a_i (P regressors)
  using RowK = Eigen::Matrix<Scalar, K, 1>;  ///< one observation row y_i (K right-hand sides)

  /// Adds one observation row: y ≈ xᵀ a (per RHS), with weight w ≥ 0.
  /// Rows with non-finite values or w ≤ 0 are ignored and counted in rejected().
  void add_row(const RowP& a, const RowK& y, Scalar weight = Scalar(1)) {
    if (!(weight > 0) || !detail::all_finite(a) || !detail::all_finite(y) || !std::isfinite(weight)) {
      ++rejected_;
      return;
    }
    const Scalar sw = weight == Scalar(1) ? Scalar(1) : std::sqrt(weight);  // the usual weight: no sqrt
    RowP r = sw * a;
    RowK t = sw * y;
    for (int j = 0; j < P; ++j) {
      const Scalar rj = r(j);
      if (rj == Scalar(0)) continue;
      const Scalar rjj = R_(j, j);
      // sqrt(a² + b²) first: std::hypot's overflow guard costs ~20 ns and this runs
      // ~24 times per calibration sample; fall back to it only when the sum of
      // squares under- or overflowed (not a finite normal number).
      const Scalar ss = rjj * rjj + rj * rj;
      const Scalar h = ss >= std::numeric_limits<Scalar>::min() && ss <= std::numeric_limits<Scalar>::max()
                           ? std::sqrt(ss)
                           : std::hypot(rjj, rj);
      const Scalar c = rjj / h, s = rj / h;
      R_(j, j) = h;
      for (int k = j + 1; k < P; ++k) {
        const Scalar u = R_(j, k), v = r(k);
        R_(j, k) = c * u + s * v;
        r(k) = -s * u + c * v;
      }
      for (int k = 0; k < K; ++k) {
        const Scalar u = z_(j, k), v = t(k);
        z_(j, k) = c * u + s * v;
        t(k) = -s * u + c * v;
      }
    }
    rss_ += t.cwiseAbs2();
    ++n_;
    wsum_ += weight;
  }

  /// Solves with the current rows (see the file comment for what is reported).
  LsqSolution<Scalar, P, K> solve(Scalar rank_tolerance = default_rank_tolerance<Scalar>()) const {
    return detail::finish_least_squares<Scalar, P, K>(R_, z_, rss_, n_, wsum_, rank_tolerance);
  }

  /// Forgets every row: back to the state of a new object.
  void reset() { *this = IncrementalQR(); }
  long rows() const { return n_; }           ///< accepted rows
  long rejected() const { return rejected_; }  ///< ignored rows (non-finite, w ≤ 0)
  Scalar weight_sum() const { return wsum_; }  ///< W = Σ w_i of the accepted rows
  const Eigen::Matrix<Scalar, P, P>& r() const { return R_; }  ///< the upper-triangular R of √W·A = Q·R
  const Eigen::Matrix<Scalar, P, K>& qty() const { return z_; }  ///< z = Qᵀ·√W·y, column k for right-hand side k
  const RowK& rss() const { return rss_; }   ///< RSS rotated out so far (full-rank part)

 private:
  Eigen::Matrix<Scalar, P, P> R_{Eigen::Matrix<Scalar, P, P>::Zero()};
  Eigen::Matrix<Scalar, P, K> z_{Eigen::Matrix<Scalar, P, K>::Zero()};
  RowK rss_{RowK::Zero()};
  long n_{0};
  long rejected_{0};
  Scalar wsum_{0};
};

/// Batch least squares with Huber IRLS: starts from the unweighted fit, then
/// re-weights rows from the standardised residual (see standardized_residuals)
/// until the weights settle. Returns the final weighted solution; `info` reports
/// iterations and the down-weighted count; `weights_out` (if non-null) the weights.
template <class Scalar, int P, int K>
LsqSolution<Scalar, P, K> solve_least_squares_huber(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, P>& A, const Eigen::Matrix<Scalar, Eigen::Dynamic, K>& Y,
    const HuberOptions<Scalar>& opt, RobustInfo& info, std::vector<Scalar>* weights_out = nullptr,
    Scalar rank_tolerance = default_rank_tolerance<Scalar>()) {
  info = RobustInfo{};
  info.used = true;
  const Eigen::Index n = A.rows();
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> w = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>::Ones(n);
  LsqSolution<Scalar, P, K> s = solve_least_squares<Scalar, P, K>(A, Y, w, rank_tolerance);
  std::vector<Scalar> wv;
  for (int it = 0; it < opt.max_iterations && s.ok(); ++it) {
    const Eigen::Matrix<Scalar, Eigen::Dynamic, K> res = Y - A * s.x;
    info.downweighted = huber_weights(standardized_residuals<Scalar, K>(res), opt.k, wv, opt.reject);
    Scalar change = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      change = std::max(change, std::abs(wv[static_cast<std::size_t>(i)] - w(i)));
      w(i) = wv[static_cast<std::size_t>(i)];
    }
    info.iterations = it + 1;
    s = solve_least_squares<Scalar, P, K>(A, Y, w, rank_tolerance);
    if (change < opt.tolerance) { info.converged = true; break; }
  }
  if (weights_out) weights_out->assign(w.data(), w.data() + n);
  return s;
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty;
/// precompiled.hpp): the SVD core, which every solve of every size shares.
#define MAGCAL_LSQ_SOLVER_INSTANCES(EXTERN, S)                                                                   \
  EXTERN template detail::SvdCore<S> detail::svd_core<S>(                                                        \
      const Eigen::Ref<const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>&,                                 \
      const Eigen::Ref<const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>&, S);
MAGCAL_EXTERN_INSTANCES(MAGCAL_LSQ_SOLVER_INSTANCES)

}  // namespace magcal
