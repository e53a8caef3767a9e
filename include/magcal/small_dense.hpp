#pragma once
/// @file small_dense.hpp
/// @brief Plain-loop kernels for the fit's small dense algebra that runs once per
/// solve, not per sample: covariance propagation J·C·Jᵀ, quadratic forms gᵀ·C·g,
/// the Cholesky factor and inverse of a symmetric positive definite matrix, a
/// triangular solve and a factor of a semi-definite one. Fixed-size Eigen products and decompositions instantiate
/// a family of expression templates per size and scalar; these loops compile once
/// per scalar (docs/performance.md, compile time).
///
/// Matrices are column-major arrays as Eigen stores them by default: element
/// (i, j) of an m×n matrix is a[i + j·m], so `M.data()` of an Eigen matrix passes
/// straight in. No allocation, no exceptions.

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace magcal::detail {

/// out = A·B for A (m×k), B (k×n), out (m×n). out must not alias A or B.
template <class Scalar> void multiply(const Scalar* A, int m, int k, const Scalar* B, int n, Scalar* out) {
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) {
      Scalar s = 0;
      for (int l = 0; l < k; ++l) s += A[i + l * m] * B[l + j * k];
      out[i + j * m] = s;
    }
}

/// out = AᵀA for A (m×n), out (n×n).
template <class Scalar> void gram(const Scalar* A, int m, int n, Scalar* out) {
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      Scalar s = 0;
      for (int l = 0; l < m; ++l) s += A[l + i * m] * A[l + j * m];
      out[i + j * n] = s;
    }
}

/// out = J·C·Jᵀ for J (m×n), C (n×n), out (m×m); m, n ≤ 16. out must not alias J or C.
template <class Scalar> void sandwich(const Scalar* J, int m, int n, const Scalar* C, Scalar* out) {
  Scalar JC[16 * 16] = {};  // J·C, m×n
  multiply(J, m, n, C, n, JC);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      Scalar s = 0;
      for (int k = 0; k < n; ++k) s += JC[i + k * m] * J[j + k * m];
      out[i + j * m] = s;
    }
}

/// gᵀ·C·g for g (n), C (n×n).
template <class Scalar> Scalar quadratic_form(const Scalar* g, const Scalar* C, int n) {
  Scalar s = 0;
  for (int j = 0; j < n; ++j) {
    Scalar cg = 0;
    for (int k = 0; k < n; ++k) cg += C[j + k * n] * g[k];
    s += g[j] * cg;
  }
  return s;
}

/// The Cholesky factor of a symmetric positive definite N (n×n, only its lower
/// triangle read): L lower triangular with N = L·Lᵀ (the upper factor R = Lᵀ,
/// RᵀR = N). Returns false (L partly written) when N is not positive definite to
/// rounding or not finite.
template <class Scalar> bool cholesky_lower(const Scalar* N, int n, Scalar* L) {
  for (int i = 0; i < n * n; ++i) L[i] = Scalar(0);
  for (int j = 0; j < n; ++j) {
    Scalar d = N[j + j * n];
    for (int k = 0; k < j; ++k) d -= L[j + k * n] * L[j + k * n];
    if (!(d > 0) || !std::isfinite(d)) return false;
    const Scalar ljj = std::sqrt(d);
    L[j + j * n] = ljj;
    for (int i = j + 1; i < n; ++i) {
      Scalar s = N[i + j * n];
      for (int k = 0; k < j; ++k) s -= L[i + k * n] * L[j + k * n];
      L[i + j * n] = s / ljj;
    }
  }
  return true;
}

/// Solves L·x = b for x (n) with L (n×n) lower triangular, non-zero diagonal.
template <class Scalar> void forward_substitute(const Scalar* L, int n, const Scalar* b, Scalar* x) {
  for (int i = 0; i < n; ++i) {
    Scalar s = b[i];
    for (int k = 0; k < i; ++k) s -= L[i + k * n] * x[k];
    x[i] = s / L[i + i * n];
  }
}

/// The inverse of a symmetric positive definite N (n×n, n ≤ 16) by Cholesky,
/// written to inv. Returns false (inv untouched) when N is not positive definite
/// to rounding or not finite.
template <class Scalar> bool spd_inverse(const Scalar* N, int n, Scalar* inv) {
  Scalar L[16 * 16];  // lower factor, N = L·Lᵀ
  if (!cholesky_lower(N, n, L)) return false;
  // L⁻¹ by forward substitution, then N⁻¹ = L⁻ᵀ·L⁻¹.
  Scalar Li[16 * 16] = {};
  for (int j = 0; j < n; ++j) {
    Li[j + j * n] = Scalar(1) / L[j + j * n];
    for (int i = j + 1; i < n; ++i) {
      Scalar s = 0;
      for (int k = j; k < i; ++k) s -= L[i + k * n] * Li[k + j * n];
      Li[i + j * n] = s / L[i + i * n];
    }
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      Scalar s = 0;
      for (int k = std::max(i, j); k < n; ++k) s += Li[k + i * n] * Li[k + j * n];
      inv[i + j * n] = s;
    }
  return true;
}

/// A factor R (n×n) with RᵀR = G of a symmetric matrix G (n×n) that is positive
/// semi-definite up to rounding: pivoted Cholesky, stopped at the first pivot
/// ≤ n·ε·max(diag G) (the rest, semi-definite or slightly negative, is taken as
/// 0). Returns false for a non-finite G (R untouched). `work` holds n·n scalars,
/// `perm` n ints.
template <class Scalar> bool psd_factor(const Scalar* G, int n, Scalar* R, Scalar* work, int* perm) {
  Scalar dmax = 0;
  for (int i = 0; i < n * n; ++i)
    if (!std::isfinite(G[i])) return false;
  for (int i = 0; i < n; ++i) dmax = std::max(dmax, G[i * n + i]);
  for (int i = 0; i < n * n; ++i) { work[i] = G[i]; R[i] = Scalar(0); }
  for (int i = 0; i < n; ++i) perm[i] = i;
  const Scalar tol = Scalar(n) * std::numeric_limits<Scalar>::epsilon() * dmax;
  for (int k = 0; k < n; ++k) {
    int p = k;
    for (int i = k + 1; i < n; ++i)
      if (work[i * n + i] > work[p * n + p]) p = i;
    if (!(work[p * n + p] > tol)) break;
    if (p != k) {  // symmetric swap of rows/columns k and p
      for (int j = 0; j < n; ++j) std::swap(work[k * n + j], work[p * n + j]);
      for (int i = 0; i < n; ++i) std::swap(work[i * n + k], work[i * n + p]);
      std::swap(perm[k], perm[p]);
    }
    const Scalar d = std::sqrt(work[k * n + k]);
    // Column k of L is work[i][k]/d (i ≥ k); R = Lᵀ·Pᵀ: R(k, perm[i]) = L(i, k).
    for (int i = k; i < n; ++i) R[perm[i] * n + k] = work[i * n + k] / d;
    for (int i = k + 1; i < n; ++i)
      for (int j = k + 1; j < n; ++j) work[i * n + j] -= work[i * n + k] * work[j * n + k] / (d * d);
  }
  return true;
}

}  // namespace magcal::detail
