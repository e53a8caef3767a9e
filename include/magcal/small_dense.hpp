#pragma once
/// @file small_dense.hpp
/// @brief Plain-loop kernels for the fit's small dense algebra that runs once per
/// solve, not per sample: covariance propagation J·C·Jᵀ, quadratic forms gᵀ·C·g,
/// the Cholesky factor and inverse of a symmetric positive definite matrix, a
/// triangular solve, a factor of a semi-definite one, 3×3 and full-pivot inverses, a
/// Jacobi SVD and a symmetric eigen-decomposition. Fixed-size Eigen products and decompositions instantiate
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

/// Singular value decomposition A = U·diag(s)·Vᵀ of a square A (n×n) by one-sided
/// (Hestenes) Jacobi rotations: s descending and ≥ 0, U and V orthogonal (n×n;
/// the columns of U for zero singular values completed to an orthonormal basis).
/// Relative accuracy like Eigen's JacobiSVD. Returns false (outputs partly
/// written) for a non-finite A. U, s, V are caller-owned and must not alias A.
template <class Scalar> bool svd_jacobi(const Scalar* A, int n, Scalar* U, Scalar* s, Scalar* V) {
  for (int i = 0; i < n * n; ++i) {
    if (!std::isfinite(A[i])) return false;
    U[i] = A[i];
    V[i] = Scalar(0);
  }
  for (int i = 0; i < n; ++i) V[i + i * n] = Scalar(1);
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  for (int sweep = 0; sweep < 60; ++sweep) {
    bool rotated = false;
    for (int p = 0; p < n - 1; ++p)
      for (int q = p + 1; q < n; ++q) {
        Scalar a = 0, b = 0, g = 0;  // |u_p|², |u_q|², u_p·u_q
        for (int i = 0; i < n; ++i) {
          a += U[i + p * n] * U[i + p * n];
          b += U[i + q * n] * U[i + q * n];
          g += U[i + p * n] * U[i + q * n];
        }
        if (!(std::abs(g) > eps * std::sqrt(a * b)) || g == Scalar(0)) continue;
        rotated = true;
        const Scalar zeta = (b - a) / (2 * g);
        const Scalar t = (zeta >= 0 ? Scalar(1) : Scalar(-1)) / (std::abs(zeta) + std::sqrt(Scalar(1) + zeta * zeta));
        const Scalar c = Scalar(1) / std::sqrt(Scalar(1) + t * t), sn = c * t;
        for (int i = 0; i < n; ++i) {
          const Scalar up = U[i + p * n], uq = U[i + q * n];
          U[i + p * n] = c * up - sn * uq;
          U[i + q * n] = sn * up + c * uq;
          const Scalar vp = V[i + p * n], vq = V[i + q * n];
          V[i + p * n] = c * vp - sn * vq;
          V[i + q * n] = sn * vp + c * vq;
        }
      }
    if (!rotated) break;
  }
  for (int j = 0; j < n; ++j) {
    Scalar a = 0;
    for (int i = 0; i < n; ++i) a += U[i + j * n] * U[i + j * n];
    s[j] = std::sqrt(a);
  }
  // Descending order (selection sort of the columns of U and V with s).
  for (int j = 0; j < n; ++j) {
    int m = j;
    for (int k = j + 1; k < n; ++k)
      if (s[k] > s[m]) m = k;
    if (m == j) continue;
    std::swap(s[j], s[m]);
    for (int i = 0; i < n; ++i) {
      std::swap(U[i + j * n], U[i + m * n]);
      std::swap(V[i + j * n], V[i + m * n]);
    }
  }
  // Normalise U's columns (u_j = A·v_j / s_j) and keep them orthonormal:
  // each is orthogonalised against the ones before it (modified Gram-Schmidt,
  // twice), which changes nothing where s_j is well above rounding. A column of a
  // (near) zero singular value has no direction of its own: it becomes the unit
  // vector with the largest part orthogonal to the columns before it.
  const Scalar tiny = s[0] > 0 ? Scalar(n) * eps * s[0] : std::numeric_limits<Scalar>::min();
  const auto orthogonalise = [&](Scalar* u, int j) {
    for (int pass = 0; pass < 2; ++pass)
      for (int k = 0; k < j; ++k) {
        Scalar d = 0;
        for (int i = 0; i < n; ++i) d += U[i + k * n] * u[i];
        for (int i = 0; i < n; ++i) u[i] -= d * U[i + k * n];
      }
    Scalar norm = 0;
    for (int i = 0; i < n; ++i) norm += u[i] * u[i];
    return std::sqrt(norm);
  };
  for (int j = 0; j < n; ++j) {
    Scalar* u = U + j * n;
    Scalar norm = s[j] > tiny ? orthogonalise(u, j) : Scalar(0);
    if (!(norm > tiny)) {
      int best = 0;
      Scalar best_norm = -1;
      for (int k = 0; k < n; ++k) {
        for (int i = 0; i < n; ++i) u[i] = i == k ? Scalar(1) : Scalar(0);
        const Scalar r = orthogonalise(u, j);
        if (r > best_norm) { best_norm = r; best = k; }
      }
      for (int i = 0; i < n; ++i) u[i] = i == best ? Scalar(1) : Scalar(0);
      norm = orthogonalise(u, j);
    }
    for (int i = 0; i < n; ++i) u[i] /= norm;
  }
  return true;
}

/// Eigen-decomposition A = E·diag(w)·Eᵀ of a symmetric A (n×n, both triangles
/// read, n ≤ 16) by cyclic Jacobi rotations: w ascending (as Eigen's
/// SelfAdjointEigenSolver), E orthogonal. Returns false for a non-finite A.
template <class Scalar> bool symmetric_eigen(const Scalar* A, int n, Scalar* w, Scalar* E) {
  Scalar a[16 * 16];
  for (int i = 0; i < n * n; ++i) {
    if (!std::isfinite(A[i])) return false;
    a[i] = Scalar(0.5) * (A[i] + A[(i % n) * n + i / n]);  // symmetrise (a = (A + Aᵀ)/2)
    E[i] = Scalar(0);
  }
  for (int i = 0; i < n; ++i) E[i + i * n] = Scalar(1);
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  for (int sweep = 0; sweep < 60; ++sweep) {
    Scalar off = 0, diag = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) (i == j ? diag : off) += a[i + j * n] * a[i + j * n];
    if (!(off > eps * eps * diag)) break;
    for (int p = 0; p < n - 1; ++p)
      for (int q = p + 1; q < n; ++q) {
        const Scalar apq = a[p + q * n];
        if (apq == Scalar(0)) continue;
        const Scalar theta = (a[q + q * n] - a[p + p * n]) / (2 * apq);
        const Scalar t = (theta >= 0 ? Scalar(1) : Scalar(-1)) / (std::abs(theta) + std::sqrt(Scalar(1) + theta * theta));
        const Scalar c = Scalar(1) / std::sqrt(Scalar(1) + t * t), sn = c * t;
        for (int k = 0; k < n; ++k) {  // columns p, q: a ← a·J
          const Scalar akp = a[k + p * n], akq = a[k + q * n];
          a[k + p * n] = c * akp - sn * akq;
          a[k + q * n] = sn * akp + c * akq;
        }
        for (int k = 0; k < n; ++k) {  // rows p, q: a ← Jᵀ·a
          const Scalar apk = a[p + k * n], aqk = a[q + k * n];
          a[p + k * n] = c * apk - sn * aqk;
          a[q + k * n] = sn * apk + c * aqk;
        }
        for (int k = 0; k < n; ++k) {
          const Scalar ekp = E[k + p * n], ekq = E[k + q * n];
          E[k + p * n] = c * ekp - sn * ekq;
          E[k + q * n] = sn * ekp + c * ekq;
        }
      }
  }
  for (int i = 0; i < n; ++i) w[i] = a[i + i * n];
  for (int j = 0; j < n; ++j) {  // ascending
    int m = j;
    for (int k = j + 1; k < n; ++k)
      if (w[k] < w[m]) m = k;
    if (m == j) continue;
    std::swap(w[j], w[m]);
    for (int i = 0; i < n; ++i) std::swap(E[i + j * n], E[i + m * n]);
  }
  return true;
}

/// The inverse of a 3×3 A by cofactors over the determinant (as Eigen's fixed
/// 3×3 inverse), written to inv; no singularity check (a singular A gives
/// non-finite entries). inv must not alias A.
template <class Scalar> void inverse3(const Scalar* A, Scalar* inv) {
  const auto a = [A](int i, int j) { return A[i + 3 * j]; };
  Scalar c[9];  // cofactor (i, j) at c[i + 3·j]
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      const int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      c[i + 3 * j] = a(i1, j1) * a(i2, j2) - a(i1, j2) * a(i2, j1);
    }
  const Scalar det = a(0, 0) * c[0] + a(1, 0) * c[1] + a(2, 0) * c[2];
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) inv[i + 3 * j] = c[j + 3 * i] / det;  // adjugate = cofactorsᵀ
}

/// The inverse of a square A (n×n, n ≤ 16) by Gaussian elimination with full
/// pivoting, written to inv. Returns false (inv untouched) when A is not finite
/// or singular by Eigen's FullPivLU::isInvertible() rule: a pivot at or below
/// n·ε times the largest one.
template <class Scalar> bool full_pivot_inverse(const Scalar* A, int n, Scalar* inv) {
  Scalar a[16 * 16], b[16 * 16];
  int col[16];
  for (int i = 0; i < n * n; ++i) {
    if (!std::isfinite(A[i])) return false;
    a[i] = A[i];
    b[i] = Scalar(0);
  }
  for (int i = 0; i < n; ++i) {
    b[i + i * n] = Scalar(1);
    col[i] = i;
  }
  Scalar maxpivot = 0;
  for (int k = 0; k < n; ++k) {
    int pr = k, pc = k;
    Scalar big = -1;
    for (int j = k; j < n; ++j)
      for (int i = k; i < n; ++i)
        if (std::abs(a[i + j * n]) > big) { big = std::abs(a[i + j * n]); pr = i; pc = j; }
    if (k == 0) maxpivot = big;
    if (!(big > Scalar(n) * std::numeric_limits<Scalar>::epsilon() * maxpivot) || !(big > 0)) return false;
    if (pr != k)  // swap rows of a and b
      for (int j = 0; j < n; ++j) {
        std::swap(a[k + j * n], a[pr + j * n]);
        std::swap(b[k + j * n], b[pr + j * n]);
      }
    if (pc != k) {  // swap columns of a (the unknowns' order)
      for (int i = 0; i < n; ++i) std::swap(a[i + k * n], a[i + pc * n]);
      std::swap(col[k], col[pc]);
    }
    const Scalar d = a[k + k * n];
    for (int i = 0; i < n; ++i) {
      if (i == k) continue;
      const Scalar f = a[i + k * n] / d;
      if (f == Scalar(0)) continue;
      for (int j = k; j < n; ++j) a[i + j * n] -= f * a[k + j * n];
      for (int j = 0; j < n; ++j) b[i + j * n] -= f * b[k + j * n];
    }
  }
  // Now diag(a)·y = b with y the rows of the inverse in column order `col`.
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j) inv[col[k] + j * n] = b[k + j * n] / a[k + k * n];
  return true;
}

}  // namespace magcal::detail
