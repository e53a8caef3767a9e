// The plain-loop kernels of small_dense.hpp against Eigen's products and decompositions.
#include "magcal/small_dense.hpp"

#include "test_support.hpp"

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <limits>
#include <random>

using namespace magcal;

namespace {
template <int R, int C> Eigen::Matrix<double, R, C> small_dense_random(std::mt19937& rng) {
  std::normal_distribution<double> n01(0, 1);
  Eigen::Matrix<double, R, C> m;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = n01(rng);
  return m;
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
  const Eigen::Matrix<double, 4, 4> X = small_dense_random<4, 4>(rng);
  const Eigen::Matrix<double, 4, 4> N = X * X.transpose() + 0.1 * Eigen::Matrix<double, 4, 4>::Identity();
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
  const Eigen::Matrix<double, 13, 13> X = small_dense_random<13, 13>(rng);
  const Eigen::Matrix<double, 13, 13> N = X * X.transpose() + 0.1 * Eigen::Matrix<double, 13, 13>::Identity();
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

TEST_CASE("svd_jacobi: A = U·diag(s)·Vᵀ with orthogonal U, V and Eigen's singular values", "[small_dense]") {
  std::mt19937 rng(11);
  Eigen::Matrix<double, 7, 7> A = small_dense_random<7, 7>(rng);
  for (int rank_loss = 0; rank_loss <= 2; ++rank_loss) {
    if (rank_loss > 0) A.col(rank_loss) = 2.0 * A.col(0) - A.col(6);  // dependent columns
    if (rank_loss == 2) A.col(3).setZero();                          // and a zero one
    Eigen::Matrix<double, 7, 7> U, V;
    Eigen::Matrix<double, 7, 1> s;
    REQUIRE(magcal::detail::svd_jacobi(A.data(), 7, U.data(), s.data(), V.data()));
    const Eigen::JacobiSVD<Eigen::Matrix<double, 7, 7>> ref(A);
    INFO("rank loss " << rank_loss << ": s " << s.transpose() << " / Eigen " << ref.singularValues().transpose());
    CHECK((s - ref.singularValues()).norm() < 1e-12 * s(0));
    for (int j = 0; j + 1 < 7; ++j) CHECK(s(j) >= s(j + 1));
    CHECK((U.transpose() * U - Eigen::Matrix<double, 7, 7>::Identity()).norm() < 1e-12);
    CHECK((V.transpose() * V - Eigen::Matrix<double, 7, 7>::Identity()).norm() < 1e-12);
    CHECK((U * s.asDiagonal() * V.transpose() - A).norm() < 1e-12 * A.norm());
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::Matrix3d B = Eigen::Matrix3d::Identity(), U3, V3;
  Eigen::Vector3d s3;
  B(1, 2) = nan;
  CHECK_FALSE(magcal::detail::svd_jacobi(B.data(), 3, U3.data(), s3.data(), V3.data()));
}

TEST_CASE("symmetric_eigen: eigenvalues ascending and orthogonal eigenvectors, as Eigen's solver", "[small_dense]") {
  std::mt19937 rng(12);
  const Eigen::Matrix<double, 5, 5> X = small_dense_random<5, 5>(rng);
  const Eigen::Matrix<double, 5, 5> A = X + X.transpose();  // indefinite
  Eigen::Matrix<double, 5, 1> w;
  Eigen::Matrix<double, 5, 5> E;
  REQUIRE(magcal::detail::symmetric_eigen(A.data(), 5, w.data(), E.data()));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> ref(A);
  CHECK((w - ref.eigenvalues()).norm() < 1e-12 * A.norm());
  CHECK((E.transpose() * E - Eigen::Matrix<double, 5, 5>::Identity()).norm() < 1e-12);
  CHECK((E * w.asDiagonal() * E.transpose() - A).norm() < 1e-12 * A.norm());
  Eigen::Matrix3d I = Eigen::Matrix3d::Identity() * 2.0, E3;  // repeated eigenvalue
  Eigen::Vector3d w3;
  REQUIRE(magcal::detail::symmetric_eigen(I.data(), 3, w3.data(), E3.data()));
  CHECK((w3 - Eigen::Vector3d::Constant(2.0)).norm() == 0.0);
}

TEST_CASE("full_pivot_inverse: inverts as FullPivLU does and refuses what it calls singular", "[small_dense]") {
  std::mt19937 rng(13);
  const Eigen::Matrix<double, 4, 4> A = small_dense_random<4, 4>(rng);
  Eigen::Matrix<double, 4, 4> inv;
  REQUIRE(magcal::detail::full_pivot_inverse(A.data(), 4, inv.data()));
  CHECK((inv * A - Eigen::Matrix<double, 4, 4>::Identity()).norm() < 1e-12);
  Eigen::Matrix3d S;
  S << 1, 2, 3, 2, 4, 6, 0, 1, 1;  // rank 2
  Eigen::Matrix3d Si = Eigen::Matrix3d::Constant(7.0);
  CHECK_FALSE(Eigen::FullPivLU<Eigen::Matrix3d>(S).isInvertible());
  CHECK_FALSE(magcal::detail::full_pivot_inverse(S.data(), 3, Si.data()));
  CHECK(Si(0, 0) == 7.0);  // untouched
  const Eigen::Matrix3d Z = Eigen::Matrix3d::Zero();
  CHECK_FALSE(magcal::detail::full_pivot_inverse(Z.data(), 3, Si.data()));
  const Eigen::Matrix3d D = Eigen::Vector3d(1e-3, 1.0, 1e3).asDiagonal();  // well within the rule
  REQUIRE(magcal::detail::full_pivot_inverse(D.data(), 3, Si.data()));
  CHECK((Si * D - Eigen::Matrix3d::Identity()).norm() < 1e-15);
}
