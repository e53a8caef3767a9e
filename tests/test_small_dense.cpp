// The plain-loop kernels of small_dense.hpp against Eigen's products and decompositions.
#include "magcal/small_dense.hpp"

#include "test_support.hpp"

#include <Eigen/Core>
#include <Eigen/LU>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

using namespace magcal;

namespace {
template <int R, int C> Eigen::Matrix<double, R, C> small_dense_random(std::mt19937& rng) {
  std::normal_distribution<double> n01(0, 1);
  Eigen::Matrix<double, R, C> m;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = n01(rng);
  return m;
}
/// A random symmetric positive definite N×N matrix: X·Xᵀ + 0.1·I, and X.
template <int N> Eigen::Matrix<double, N, N> random_spd(std::mt19937& rng, Eigen::Matrix<double, N, N>* X_out = nullptr) {
  const Eigen::Matrix<double, N, N> X = small_dense_random<N, N>(rng);
  if (X_out) *X_out = X;
  return X * X.transpose() + 0.1 * Eigen::Matrix<double, N, N>::Identity();
}

/// Plain column-major n×n matrices for the decomposition tests, multiplied with
/// the kernels tested above (fixed-size Eigen products of new sizes would cost
/// the test batch more to compile than the kernels under test).
using Square = std::vector<double>;
Square square_product(const Square& A, const Square& B, int n) {  // A·B
  Square out(std::size_t(n * n));
  magcal::detail::multiply(A.data(), n, n, B.data(), n, out.data());
  return out;
}
Square square_transpose(const Square& A, int n) {
  Square t(std::size_t(n * n));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) t[std::size_t(j + i * n)] = A[std::size_t(i + j * n)];
  return t;
}
Square scale_columns(Square A, const std::vector<double>& d, int n) {  // A·diag(d)
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) A[std::size_t(i + j * n)] *= d[std::size_t(j)];
  return A;
}
double distance(const Square& A, const Square& B) {  // Frobenius ‖A − B‖
  double s = 0;
  for (std::size_t i = 0; i < A.size(); ++i) s += (A[i] - B[i]) * (A[i] - B[i]);
  return std::sqrt(s);
}
Square identity(int n) {
  Square I(std::size_t(n * n), 0.0);
  for (int i = 0; i < n; ++i) I[std::size_t(i + i * n)] = 1.0;
  return I;
}
/// ‖QᵀQ − I‖ (Frobenius).
double orthogonality_error(const Square& Q, int n) {
  Square G(std::size_t(n * n));
  magcal::detail::gram(Q.data(), n, n, G.data());
  return distance(G, identity(n));
}
/// A random orthogonal n×n matrix as a product of Givens rotations: known
/// singular vectors without a decomposition to compare with.
Square random_orthogonal(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-3.14159, 3.14159);
  Square Q = identity(n);
  for (int sweep = 0; sweep < 3; ++sweep)
    for (int p = 0; p < n - 1; ++p)
      for (int q = p + 1; q < n; ++q) {
        const double a = angle(rng), c = std::cos(a), s = std::sin(a);
        for (int i = 0; i < n; ++i) {
          const double qp = Q[std::size_t(i + p * n)], qq = Q[std::size_t(i + q * n)];
          Q[std::size_t(i + p * n)] = c * qp - s * qq;
          Q[std::size_t(i + q * n)] = s * qp + c * qq;
        }
      }
  return Q;
}
}  // namespace

TEST_CASE("small_dense: products, sandwich and quadratic form equal Eigen's", "[small_dense]") {
  std::mt19937 rng(7);
  const Eigen::Matrix<double, 5, 12> J = small_dense_random<5, 12>(rng);
  const Eigen::Matrix<double, 12, 12> X = small_dense_random<12, 12>(rng);
  const Eigen::Matrix<double, 12, 12> C = X * X.transpose();
  const Eigen::Matrix<double, 12, 3> B = small_dense_random<12, 3>(rng);
  Eigen::Matrix<double, 5, 3> JB;
  magcal::detail::multiply(J.data(), 5, 12, B.data(), 3, JB.data());
  CHECK((JB - J * B).norm() < 1e-12 * (J * B).norm());
  Eigen::Matrix<double, 3, 3> G;
  magcal::detail::gram(B.data(), 12, 3, G.data());
  CHECK((G - B.transpose() * B).norm() < 1e-12 * G.norm());
  Eigen::Matrix<double, 5, 5> S;
  magcal::detail::sandwich(J.data(), 5, 12, C.data(), S.data());
  const Eigen::Matrix<double, 5, 5> S_eigen = J * C * J.transpose();
  CHECK((S - S_eigen).norm() < 1e-12 * S_eigen.norm());
  const Eigen::Matrix<double, 12, 1> g = B.col(0);
  CHECK(magcal::detail::quadratic_form(g.data(), C.data(), 12) == Approx(g.dot(C * g)).epsilon(1e-12));
}

TEST_CASE("small_dense: spd_inverse inverts a positive definite matrix, refuses an indefinite one", "[small_dense]") {
  std::mt19937 rng(3);
  const Eigen::Matrix<double, 4, 4> N = random_spd<4>(rng);
  Eigen::Matrix<double, 4, 4> inv;
  REQUIRE(magcal::detail::spd_inverse(N.data(), 4, inv.data()));
  CHECK((inv * N - Eigen::Matrix<double, 4, 4>::Identity()).norm() < 1e-10);
  CHECK((inv - inv.transpose()).norm() == 0.0);
  Eigen::Matrix<double, 4, 4> indefinite = N;
  indefinite(2, 2) = -1.0;
  const Eigen::Matrix<double, 4, 4> before = inv;
  CHECK_FALSE(magcal::detail::spd_inverse(indefinite.data(), 4, inv.data()));
  CHECK(inv == before);  // untouched
  Eigen::Matrix<double, 4, 4> nan = N;
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(magcal::detail::spd_inverse(nan.data(), 4, inv.data()));
}

TEST_CASE("small_dense: cholesky_lower and forward_substitute solve a positive definite system", "[small_dense]") {
  std::mt19937 rng(5);
  Eigen::Matrix<double, 13, 13> X;
  const Eigen::Matrix<double, 13, 13> N = random_spd<13>(rng, &X);
  Eigen::Matrix<double, 13, 13> L;
  REQUIRE(magcal::detail::cholesky_lower(N.data(), 13, L.data()));
  CHECK((L * L.transpose() - N).norm() < 1e-10 * N.norm());
  CHECK(L.triangularView<Eigen::StrictlyUpper>().toDenseMatrix().norm() == 0.0);
  const Eigen::Matrix<double, 13, 1> b = X.col(0);
  Eigen::Matrix<double, 13, 1> z;
  magcal::detail::forward_substitute(L.data(), 13, b.data(), z.data());
  CHECK((L * z - b).norm() < 1e-10 * b.norm());
  Eigen::Matrix<double, 13, 13> indefinite = N;
  indefinite(6, 6) = -1.0;
  CHECK_FALSE(magcal::detail::cholesky_lower(indefinite.data(), 13, L.data()));
}

TEST_CASE("psd_factor: RᵀR reproduces a semi-definite matrix, drops a negative part", "[small_dense]") {
  std::mt19937 rng(1);
  std::normal_distribution<double> n01(0, 1);
  Eigen::Matrix<double, 16, 13> X;
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 13; ++j) X(i, j) = n01(rng);
  const Eigen::Matrix<double, 16, 16> G = X * X.transpose();  // rank 13
  Eigen::Matrix<double, 16, 16> R, work;
  int perm[16];
  REQUIRE(magcal::detail::psd_factor(G.data(), 16, R.data(), work.data(), perm));
  CHECK((R.transpose() * R - G).norm() < 1e-10 * G.norm());
  // A slightly negative direction (what an over-subtracted correction leaves) is dropped.
  const Eigen::Matrix<double, 16, 1> v = X.col(0).normalized();
  const Eigen::Matrix<double, 16, 16> H = G - 1e-9 * G.norm() * v * v.transpose();
  REQUIRE(magcal::detail::psd_factor(H.data(), 16, R.data(), work.data(), perm));
  CHECK((R.transpose() * R - H).norm() < 1e-6 * G.norm());
  Eigen::Matrix<double, 16, 16> bad = G;
  bad(3, 3) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(magcal::detail::psd_factor(bad.data(), 16, R.data(), work.data(), perm));
}

TEST_CASE("svd_jacobi: A = U·diag(s)·Vᵀ with orthogonal U, V and the singular values A was made of", "[small_dense]") {
  std::mt19937 rng(11);
  const int n = 7;
  const Square Q1 = random_orthogonal(n, rng), Q2 = random_orthogonal(n, rng);
  const std::vector<double> truth = {9.0, 4.0, 2.5, 1.0, 0.3, 1e-3, 1e-6};
  for (int zeros = 0; zeros <= 2; ++zeros) {
    std::vector<double> t = truth;
    for (int j = 0; j < zeros; ++j) t[std::size_t(6 - j)] = 0.0;  // rank 7, 6, 5
    const Square A = square_product(scale_columns(Q1, t, n), square_transpose(Q2, n), n);
    Square U(std::size_t(n * n)), V(std::size_t(n * n));
    std::vector<double> s(static_cast<std::size_t>(n));
    REQUIRE(magcal::detail::svd_jacobi(A.data(), n, U.data(), s.data(), V.data()));
    for (int j = 0; j < n; ++j) {
      INFO(zeros << " zero singular values; s[" << j << "] = " << s[std::size_t(j)]);
      CHECK(std::abs(s[std::size_t(j)] - t[std::size_t(j)]) < 1e-13 * t[0]);
    }
    CHECK(orthogonality_error(U, n) < 1e-12);
    CHECK(orthogonality_error(V, n) < 1e-12);
    CHECK(distance(square_product(scale_columns(U, s, n), square_transpose(V, n), n), A) < 1e-13 * t[0]);
  }
  const Square Z(std::size_t(n * n), 0.0);  // all zero: U and V still orthogonal
  Square U(std::size_t(n * n)), V(std::size_t(n * n));
  std::vector<double> s(static_cast<std::size_t>(n));
  REQUIRE(magcal::detail::svd_jacobi(Z.data(), n, U.data(), s.data(), V.data()));
  CHECK(s[0] == 0.0);
  CHECK(orthogonality_error(U, n) < 1e-12);
  Square B = identity(3), U3(9), V3(9);
  std::vector<double> s3(3);
  B[7] = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(magcal::detail::svd_jacobi(B.data(), 3, U3.data(), s3.data(), V3.data()));
}

TEST_CASE("symmetric_eigen: the eigenvalues A was made of, ascending, with orthogonal eigenvectors", "[small_dense]") {
  std::mt19937 rng(12);
  const int n = 5;
  const Square Q = random_orthogonal(n, rng);
  const std::vector<double> truth = {-3.0, -0.5, 0.0, 2.0, 7.0};  // indefinite, ascending
  const Square A = square_product(scale_columns(Q, truth, n), square_transpose(Q, n), n);
  Square E(std::size_t(n * n));
  std::vector<double> w(static_cast<std::size_t>(n));
  REQUIRE(magcal::detail::symmetric_eigen(A.data(), n, w.data(), E.data()));
  for (int j = 0; j < n; ++j) CHECK(std::abs(w[std::size_t(j)] - truth[std::size_t(j)]) < 1e-13 * 7.0);
  CHECK(orthogonality_error(E, n) < 1e-12);
  CHECK(distance(square_product(scale_columns(E, w, n), square_transpose(E, n), n), A) < 1e-12 * 7.0);
  const Square I2 = scale_columns(identity(3), {2.0, 2.0, 2.0}, 3);  // a repeated eigenvalue
  Square E3(9);
  std::vector<double> w3(3);
  REQUIRE(magcal::detail::symmetric_eigen(I2.data(), 3, w3.data(), E3.data()));
  CHECK((w3 == std::vector<double>{2.0, 2.0, 2.0}));
}

TEST_CASE("full_pivot_inverse: inverts, and refuses a singular matrix by FullPivLU's rule", "[small_dense]") {
  std::mt19937 rng(13);
  std::normal_distribution<double> n01(0, 1);
  Square A(16), inv(16);
  for (double& a : A) a = n01(rng);
  REQUIRE(magcal::detail::full_pivot_inverse(A.data(), 4, inv.data()));
  CHECK(distance(square_product(inv, A, 4), identity(4)) < 1e-12);
  const Square S = {1, 2, 0, 2, 4, 1, 3, 6, 1};  // rank 2 (column-major: rows 1 2 3, 2 4 6, 0 1 1)
  Square Si(9, 7.0);
  CHECK_FALSE(magcal::detail::full_pivot_inverse(S.data(), 3, Si.data()));
  CHECK(Si[0] == 7.0);  // untouched
  const Square Z(9, 0.0);
  CHECK_FALSE(magcal::detail::full_pivot_inverse(Z.data(), 3, Si.data()));
  Square T = identity(3);
  T[8] = 1e-17;  // below 3·ε of the largest pivot: singular for FullPivLU too
  CHECK_FALSE(magcal::detail::full_pivot_inverse(T.data(), 3, Si.data()));
  const Square D = scale_columns(identity(3), {1e-3, 1.0, 1e3}, 3);  // well within the rule
  REQUIRE(magcal::detail::full_pivot_inverse(D.data(), 3, Si.data()));
  CHECK(distance(square_product(Si, D, 3), identity(3)) < 1e-15);
}

TEST_CASE("inverse3: the cofactor inverse of a 3x3 equals Eigen's", "[small_dense]") {
  std::mt19937 rng(14);
  const Eigen::Matrix3d A = small_dense_random<3, 3>(rng);
  Eigen::Matrix3d inv;
  magcal::detail::inverse3(A.data(), inv.data());
  CHECK((inv - A.inverse()).norm() < 1e-12 * A.inverse().norm());
  CHECK((inv * A - Eigen::Matrix3d::Identity()).norm() < 1e-12);
}
