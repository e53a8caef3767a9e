#pragma once
/// @file lsq_solver.hpp
/// @brief Linear least squares by QR: batch (Householder) and
/// incremental (Givens rotations, O(1) memory), several right-hand sides sharing
/// one design matrix, with rank, condition, residual RMS and parameter covariance.
///
/// Problem: minimise Σ_i w_i (y_ik − a_iᵀ x_k)² for each right-hand side k, with
/// a_i ∈ R^P the design row and y_i ∈ R^K the observations of sample i.
///
/// Both solvers reduce the (weighted) problem to an upper-triangular R (P×P)
/// and z = Qᵀy (P×K) plus the residual sum of squares that QR rotates out, and
/// then finish identically (detail::finish_least_squares): the columns of R are
/// equilibrated to unit norm, R·D⁻¹ is decomposed by a P×P Jacobi SVD
/// (detail::svd_jacobi), and
///   - rank      = \#singular values > rank_tolerance · largest,
///   - condition = σ_max / σ_min of the equilibrated R (∞ if σ_min = 0),
///   - X         = D⁻¹ V Σ⁺ Uᵀ z (minimum-norm if rank deficient),
///   - (RᵀR)⁻¹   = D⁻¹ V Σ⁺² Vᵀ D⁻¹ (pseudo-inverse if rank deficient),
///   - σ_k²      = RSS_k / (n − rank)  (weighted: RSS_k / (W·(n − rank)/n)),
///   - cov(x_k)  = σ_k² (RᵀR)⁻¹.
/// Equilibration makes the rank tolerance relative and scale free (a column in µT
/// and a column of −1 are compared fairly).
///
/// The rank is the SVD's in both paths (the batch QR does not pivot). The finish
/// and the batch QR run on dynamic sizes (detail::LsqCore): compiled once per
/// scalar, and precompiled with magcal::precompiled.
///
/// No exceptions; no heap allocation in IncrementalQR::add_row (fixed-size Eigen).

#include "magcal/frames.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/robust_statistics.hpp"
#include "magcal/small_dense.hpp"
#include "magcal/status.hpp"

#include <Eigen/Core>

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

/// A solve on dynamic sizes: what LsqSolution holds, for P unknowns and K
/// right-hand sides known at run time. The finish and the batch QR below work on
/// it, so that their Eigen decompositions are compiled once per scalar instead of
/// once per problem size (they run once per solve, never per sample); the
/// fixed-size LsqSolution is copied out of it.
template <class Scalar> struct LsqCore {
  Status status{Status::invalid_input};
  std::string reason;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> x;         ///< P×K
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> cov_unit;  ///< P×P
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> residual_rms, rss, sigma2;  ///< K each
  int rank{0};
  Scalar condition{std::numeric_limits<Scalar>::infinity()};
  long n_rows{0};
  Scalar weight_sum{0};
  bool ok() const { return status == Status::ok; }  ///< status is Status::ok
};

/// Dynamic matrix and vector types of a scalar (the arguments of the cores).
template <class Scalar> using DynMatrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
template <class Scalar> using DynVector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
template <class Scalar> using DynRef = Eigen::Ref<const DynMatrix<Scalar>>;
template <class Scalar> using DynVectorRef = Eigen::Ref<const DynVector<Scalar>>;

/// Common finish of both solvers from R (P×P, any square factor with RᵀR = AᵀWA),
/// z (P×K) with R x ≈ z, and the RSS already rotated out of R (K); R and z are
/// column-major arrays (`.data()` of an Eigen matrix). Plain loops: Eigen's
/// JacobiSVD, its dynamic-size products and the Ref conversions of every caller's
/// matrix type would be instantiated in every translation unit that includes the
/// fit (docs/performance.md, compile time).
template <class Scalar>
LsqCore<Scalar> finish_core(const Scalar* R, int P, const Scalar* z, int K, const Scalar* rss_out, long n_rows,
                            Scalar weight_sum, Scalar rank_tolerance) {
  LsqCore<Scalar> s;
  s.n_rows = n_rows;
  s.weight_sum = weight_sum;
  s.x.setZero(P, K);
  s.cov_unit.setZero(P, P);
  s.residual_rms.setZero(K);
  s.rss.setZero(K);
  s.sigma2.setZero(K);
  const auto finite = [](const Scalar* v, long n) {
    for (long i = 0; i < n; ++i)
      if (!std::isfinite(v[i])) return false;
    return true;
  };
  if (P < 1 || K < 1) {
    s.status = Status::invalid_input;
    s.reason = "least squares without unknowns or right-hand sides";
    return s;
  }
  if (!finite(R, long(P) * P) || !finite(z, long(P) * K) || !finite(rss_out, K)) {
    s.status = Status::invalid_input;
    s.reason = "non-finite value in the least-squares input";
    return s;
  }
  if (n_rows < P) {
    s.status = Status::too_few_samples;
    s.reason = std::to_string(n_rows) + " samples < " + std::to_string(P) + " unknowns";
  }
  // Equilibrate: D = column norms of R (= sqrt(diag(AᵀWA))); work holds
  // Rs = R·D⁻¹, U, V (P×P each), then Uᵀz (P×K) and D⁻¹VΣ⁺ (P×P).
  std::vector<Scalar> work(std::size_t(P) * (4 * std::size_t(P) + std::size_t(K) + 3));
  Scalar* Rs = work.data();
  Scalar* U = Rs + P * P;
  Scalar* V = U + P * P;
  Scalar* uz = V + P * P;
  Scalar* VS = uz + P * K;
  Scalar* d = VS + P * P;
  Scalar* dinv = d + P;
  Scalar* sv = dinv + P;  // singular values, descending
  Scalar dmax = 0;
  for (int j = 0; j < P; ++j) {
    Scalar a = 0;
    for (int i = 0; i < P; ++i) a += R[i + j * P] * R[i + j * P];
    d[j] = std::sqrt(a);
    dmax = std::max(dmax, d[j]);
  }
  for (int j = 0; j < P; ++j)
    dinv[j] = (d[j] > std::numeric_limits<Scalar>::min() * Scalar(1e3) && dmax > 0 &&
               d[j] > dmax * std::numeric_limits<Scalar>::epsilon())
                  ? Scalar(1) / d[j]
                  : Scalar(0);  // an all-zero column: that unknown is undetermined
  for (int j = 0; j < P; ++j)
    for (int i = 0; i < P; ++i) Rs[i + j * P] = R[i + j * P] * dinv[j];
  svd_jacobi(Rs, P, U, sv, V);  // finite: checked above
  const Scalar smax = sv[0];
  for (int j = 0; j < P; ++j) {
    const bool kept = smax > 0 && sv[j] > rank_tolerance * smax;
    if (kept) ++s.rank;
    for (int i = 0; i < P; ++i) VS[i + j * P] = kept ? dinv[i] * V[i + j * P] / sv[j] : Scalar(0);
  }
  s.condition = sv[P - 1] > 0 ? smax / sv[P - 1] : std::numeric_limits<Scalar>::infinity();
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < P; ++j) {
      Scalar a = 0;
      for (int i = 0; i < P; ++i) a += U[i + j * P] * z[i + k * P];
      uz[j + k * P] = a;
    }
  multiply(VS, P, P, uz, K, s.x.data());  // X = D⁻¹ V Σ⁺ Uᵀz
  for (int j = 0; j < P; ++j)  // (RᵀR)⁻¹ = (D⁻¹VΣ⁺)(D⁻¹VΣ⁺)ᵀ
    for (int i = 0; i < P; ++i) {
      Scalar a = 0;
      for (int l = 0; l < P; ++l) a += VS[i + l * P] * VS[j + l * P];
      s.cov_unit(i, j) = a;
    }
  // Components of z in the dropped directions are residual too.
  for (int k = 0; k < K; ++k) {
    Scalar r = rss_out[k];
    for (int j = s.rank; j < P; ++j) r += uz[j + k * P] * uz[j + k * P];
    s.rss(k) = r;
    if (weight_sum > 0) s.residual_rms(k) = std::sqrt(r / weight_sum);
  }
  const long dof = n_rows - s.rank;
  if (dof > 0 && weight_sum > 0) {
    const Scalar w_per_row = weight_sum / Scalar(n_rows);
    for (int k = 0; k < K; ++k) s.sigma2(k) = s.rss(k) / (w_per_row * Scalar(dof));
  }
  if (s.status == Status::too_few_samples) return s;
  if (s.rank < P) {
    s.status = Status::rank_deficient;
    s.reason = "design rank " + std::to_string(s.rank) + " < " + std::to_string(P) +
               " unknowns (relative singular-value tolerance " + std::to_string(rank_tolerance) + ")";
    return s;
  }
  if (!finite(s.x.data(), long(P) * K) || !finite(s.cov_unit.data(), long(P) * P) || !finite(s.sigma2.data(), K)) {
    s.x.setZero();
    s.cov_unit.setZero();
    s.status = Status::rank_deficient;
    s.reason = "non-finite least-squares solution";
    return s;
  }
  s.status = Status::ok;
  return s;
}

/// The batch solve of solve_least_squares on dynamic sizes (A N×P, Y N×K, w N or
/// empty): weighted rows, Householder QR of the equilibrated columns, then finish_core.
template <class Scalar>
LsqCore<Scalar> batch_core(const DynRef<Scalar>& A, const DynRef<Scalar>& Y, const DynVectorRef<Scalar>& w,
                           Scalar rank_tolerance) {
  using MatX = DynMatrix<Scalar>;
  using VecX = DynVector<Scalar>;
  const Eigen::Index n = A.rows(), P = A.cols(), K = Y.cols();
  LsqCore<Scalar> bad;
  bad.x = MatX::Zero(P, K);
  bad.cov_unit = MatX::Zero(P, P);
  bad.residual_rms = bad.rss = bad.sigma2 = VecX::Zero(K);
  if (Y.rows() != n || (w.size() != 0 && w.size() != n)) {
    bad.reason = "least squares: row counts of A, Y and weights differ";
    return bad;
  }
  if (!all_finite(A) || !all_finite(Y) || (w.size() && !all_finite(w)) || (w.size() && (w.array() < 0).any())) {
    bad.reason = "least squares: non-finite input or negative weight";
    return bad;
  }
  // Rows with zero weight are dropped (they carry no information).
  MatX Aw(n, P), Yw(n, K);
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
  MatX R = MatX::Zero(P, P), z = MatX::Zero(P, K);
  VecX rss = VecX::Zero(K);
  if (rows == 0) return finish_core<Scalar>(R.data(), int(P), z.data(), int(K), rss.data(), 0, 0, rank_tolerance);
  // Householder QR of the column-equilibrated [A | Y] in plain loops (cheap to
  // compile: Eigen's blocked QR instantiates its matrix-product kernels). No
  // pivoting: the rank is the finish's, from the SVD of R, which has the
  // singular values of the equilibrated A.
  VecX cn = Aw.colwise().norm().transpose();
  const Eigen::Index C = P + K;
  MatX W(rows, C);
  for (Eigen::Index j = 0; j < P; ++j) {
    const Scalar ci = cn(j) > 0 ? Scalar(1) / cn(j) : Scalar(0);
    for (Eigen::Index i = 0; i < rows; ++i) W(i, j) = Aw(i, j) * ci;
  }
  for (Eigen::Index k = 0; k < K; ++k)
    for (Eigen::Index i = 0; i < rows; ++i) W(i, P + k) = Yw(i, k);
  const Eigen::Index top = std::min<Eigen::Index>(rows, P);
  for (Eigen::Index j = 0; j < top; ++j) {
    Scalar norm2 = 0;
    for (Eigen::Index i = j; i < rows; ++i) norm2 += W(i, j) * W(i, j);
    if (!(norm2 > 0)) continue;
    const Scalar alpha = W(j, j) > 0 ? -std::sqrt(norm2) : std::sqrt(norm2);
    // v = x − α e₁ (kept in column j), |v|² = 2(|x|² − α x₀).
    const Scalar vnorm2 = Scalar(2) * (norm2 - alpha * W(j, j));
    W(j, j) -= alpha;
    for (Eigen::Index c = j + 1; c < C; ++c) {
      Scalar dot = 0;
      for (Eigen::Index i = j; i < rows; ++i) dot += W(i, j) * W(i, c);
      const Scalar f = Scalar(2) * dot / vnorm2;
      for (Eigen::Index i = j; i < rows; ++i) W(i, c) -= f * W(i, j);
    }
    W(j, j) = alpha;
  }
  // R of A (unscaled): A = Q · (R_s D).
  for (Eigen::Index i = 0; i < top; ++i)
    for (Eigen::Index j = i; j < P; ++j) R(i, j) = W(i, j) * cn(j);
  for (Eigen::Index k = 0; k < K; ++k) {
    for (Eigen::Index i = 0; i < top; ++i) z(i, k) = W(i, P + k);
    for (Eigen::Index i = P; i < rows; ++i) rss(k) += W(i, P + k) * W(i, P + k);
  }
  return finish_core<Scalar>(R.data(), int(P), z.data(), int(K), rss.data(), rows, wsum, rank_tolerance);
}

/// The fixed-size solution of a core result.
template <class Scalar, int P, int K> LsqSolution<Scalar, P, K> from_core(LsqCore<Scalar>&& c) {
  LsqSolution<Scalar, P, K> s;
  s.status = c.status;
  s.reason = std::move(c.reason);
  // Coefficient copies: a dynamic-to-fixed assignment instantiates per size.
  for (int j = 0; j < K; ++j) {
    for (int i = 0; i < P; ++i) s.x(i, j) = c.x(i, j);
    s.residual_rms(j) = c.residual_rms(j);
    s.rss(j) = c.rss(j);
    s.sigma2(j) = c.sigma2(j);
  }
  for (int j = 0; j < P; ++j)
    for (int i = 0; i < P; ++i) s.cov_unit(i, j) = c.cov_unit(i, j);
  s.rank = c.rank;
  s.condition = c.condition;
  s.n_rows = c.n_rows;
  s.weight_sum = c.weight_sum;
  return s;
}

/// Common finish of both solvers from R (P×P, any square factor with RᵀR = AᵀWA),
/// z (P×K) with R x ≈ z, and the RSS already rotated out of R (K): finish_core.
template <class Scalar, int P, int K>
LsqSolution<Scalar, P, K> finish_least_squares(const Eigen::Matrix<Scalar, P, P>& R,
                                               const Eigen::Matrix<Scalar, P, K>& z,
                                               const Eigen::Matrix<Scalar, K, 1>& rss_out,
                                               long n_rows, Scalar weight_sum,
                                               Scalar rank_tolerance) {
  return from_core<Scalar, P, K>(
      finish_core<Scalar>(R.data(), P, z.data(), K, rss_out.data(), n_rows, weight_sum, rank_tolerance));
}


}  // namespace detail

/// Batch weighted least squares by column-pivoted Householder QR.
/// @param A design matrix, N×P (one row per sample)
/// @param Y observations, N×K (one column per right-hand side)
/// @param w optional per-row weights (N, ≥ 0); empty means all 1
/// @param rank_tolerance relative singular-value tolerance of the finish (on the
///        column-equilibrated R)
/// @return solution, rank, condition, residual RMS, covariance; status
///         too_few_samples (N < P), rank_deficient, or invalid_input (NaN/Inf,
///         size mismatch, negative weight). Output is always finite.
template <class Scalar, int P, int K>
LsqSolution<Scalar, P, K> solve_least_squares(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, P>& A, const Eigen::Matrix<Scalar, Eigen::Dynamic, K>& Y,
    const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& w = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>(),
    Scalar rank_tolerance = default_rank_tolerance<Scalar>()) {
  return detail::from_core<Scalar, P, K>(detail::batch_core<Scalar>(A, Y, w, rank_tolerance));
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
    RowP r;  // coefficient loops: cheap to compile for every size
    RowK t;
    for (int j = 0; j < P; ++j) r(j) = sw * a(j);
    for (int k = 0; k < K; ++k) t(k) = sw * y(k);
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
    for (int k = 0; k < K; ++k) rss_(k) += t(k) * t(k);
    ++n_;
    wsum_ += weight;
  }

  /// Solves with the current rows (see the file comment for what is reported).
  LsqSolution<Scalar, P, K> solve(Scalar rank_tolerance = default_rank_tolerance<Scalar>()) const {
    return detail::finish_least_squares<Scalar, P, K>(R_, z_, rss_, n_, wsum_, rank_tolerance);
  }
  /// The same solve in the dynamic-size form that solve() copies out of
  /// (detail::LsqCore: x P×K, cov_unit P×P, rss, sigma2, residual_rms K): one
  /// result type for every size, for code that solves several (the calibration
  /// accumulator), so that no LsqSolution is instantiated per size.
  detail::LsqCore<Scalar> solve_core(Scalar rank_tolerance = default_rank_tolerance<Scalar>()) const {
    return detail::finish_core<Scalar>(R_.data(), P, z_.data(), K, rss_.data(), n_, wsum_, rank_tolerance);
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
/// precompiled.hpp): the finish and the batch QR, which every size shares.
#define MAGCAL_LSQ_SOLVER_INSTANCES(EXTERN, S)                                                                    \
  EXTERN template detail::LsqCore<S> detail::finish_core<S>(const S*, int, const S*, int, const S*, long, S, S);      \
  EXTERN template detail::LsqCore<S> detail::batch_core<S>(const detail::DynRef<S>&, const detail::DynRef<S>&,    \
                                                           const detail::DynVectorRef<S>&, S);
MAGCAL_EXTERN_INSTANCES(MAGCAL_LSQ_SOLVER_INSTANCES)

}  // namespace magcal
