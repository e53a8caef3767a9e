#pragma once
/// @file robust_statistics.hpp
/// @brief Robust statistics for re-weighted fits: median, 1.4826·MAD σ, Huber
/// weights (with an optional hard cut-off) and per-sample standardised residuals.
/// Used by the robust calibration fit (robust_fit.hpp) and the generic Huber
/// least squares (lsq_solver.hpp).

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace magcal {

/// Median of a copy of the values (0 if empty).
template <class Scalar> Scalar median_of(std::vector<Scalar> v) {
  if (v.empty()) return Scalar(0);
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  Scalar hi = v[m];
  if (v.size() % 2 == 1) return hi;
  const Scalar lo = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m));
  return (lo + hi) / Scalar(2);
}

/// Robust standard deviation 1.4826 · MAD (median absolute deviation from the
/// median); consistent with σ for Gaussian data.
template <class Scalar> Scalar robust_sigma_mad(const std::vector<Scalar>& v) {
  const Scalar med = median_of(v);
  std::vector<Scalar> dev(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - med);
  return Scalar(1.4826) * median_of(dev);
}

/// Huber IRLS settings.
template <class Scalar> struct HuberOptions {
  Scalar k{Scalar(1.345)};      ///< threshold in robust σ (1.345: 95 % efficiency)
  int max_iterations{50};  ///< at most this many re-weighted solves
  Scalar tolerance{Scalar(1e-6)};  ///< stop when max weight change < tolerance
  /// Hard cut-off (robust σ): residuals beyond it get weight 0 ("skipped Huber").
  /// Plain Huber keeps a bounded but non-zero pull k·σ per outlier, which for many
  /// same-signed gross outliers (10 % at 40σ) still biases the fit; ≤ 0 disables.
  Scalar reject{Scalar(5)};
};

/// What the robust re-weighting did.
struct RobustInfo {
  bool used{false};   ///< robust re-weighting was run
  int iterations{0};  ///< re-weighted solves done
  long downweighted{0};  ///< samples with final weight < 1
  bool converged{false};  ///< the largest weight change fell below HuberOptions::tolerance
};

/// Huber weights from per-sample standardised residuals e_i ≥ 0 (in units of σ):
/// w_i = 1 if e_i ≤ k, 0 if reject > 0 and e_i > reject, else k / e_i.
/// Returns the number of down-weighted (incl. rejected) samples.
template <class Scalar>
long huber_weights(const std::vector<Scalar>& e, Scalar k, std::vector<Scalar>& w, Scalar reject = Scalar(0)) {
  w.resize(e.size());
  long down = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    w[i] = (e[i] <= k) ? Scalar(1) : (reject > 0 && e[i] > reject) ? Scalar(0) : k / e[i];
    if (w[i] < Scalar(1)) ++down;
  }
  return down;
}

/// Per-sample standardised residual for K right-hand sides sharing a sample:
/// e_i = sqrt(Σ_k (r_ik / σ_k)² / K), σ_k = 1.4826·MAD of column k (floored at a
/// tiny fraction of the RMS so exact fits do not divide by zero).
template <class Scalar, int K>
std::vector<Scalar> standardized_residuals(const Eigen::Matrix<Scalar, Eigen::Dynamic, K>& res) {
  const Eigen::Index n = res.rows();
  std::vector<Scalar> e(static_cast<std::size_t>(n), Scalar(0));
  for (int k = 0; k < K; ++k) {
    std::vector<Scalar> col(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) col[static_cast<std::size_t>(i)] = res(i, k);
    Scalar sig = robust_sigma_mad(col);
    const Scalar rms = n ? std::sqrt(res.col(k).squaredNorm() / Scalar(n)) : Scalar(0);
    sig = std::max(sig, rms * Scalar(1e-6) + std::numeric_limits<Scalar>::min());
    for (Eigen::Index i = 0; i < n; ++i) {
      const Scalar q = res(i, k) / sig;
      e[static_cast<std::size_t>(i)] += q * q / Scalar(K);
    }
  }
  for (auto& v : e) v = std::sqrt(v);
  return e;
}

}  // namespace magcal
