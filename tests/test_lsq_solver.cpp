#include "magcal/lsq_solver.hpp"
#include <Eigen/LU>
#include "test_support.hpp"

#include <random>

using namespace magcal;

namespace {
template <class S> using MatN4 = Eigen::Matrix<S, Eigen::Dynamic, 4>;
template <class S> using MatN2 = Eigen::Matrix<S, Eigen::Dynamic, 2>;

template <class S> void random_problem(int n, double noise, MatN4<S>& A, MatN2<S>& Y, Eigen::Matrix<double, 4, 2>& X, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-50, 50);
  std::normal_distribution<double> g(0, 1);
  X << 1.1, -0.2, 0.05, 0.9, -0.03, 0.02, 12.5, -30.0;
  A.resize(n, 4);
  Y.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<double, 4, 1> a(u(rng), u(rng), u(rng), -1.0);
    A.row(i) = a.cast<S>().transpose();
    Eigen::Matrix<double, 2, 1> y = X.transpose() * a;
    y(0) += noise * g(rng);
    y(1) += noise * g(rng);
    Y.row(i) = y.cast<S>().transpose();
  }
}
}  // namespace

TEMPLATE_TEST_CASE("batch and incremental QR recover exact solutions", "[lsq]", float, double) {
  using S = TestType;
  MatN4<S> A;
  MatN2<S> Y;
  Eigen::Matrix<double, 4, 2> X;
  random_problem<S>(200, 0.0, A, Y, X, 1);
  const auto b = solve_least_squares<S, 4, 2>(A, Y);
  IncrementalQR<S, 4, 2> inc;
  for (int i = 0; i < A.rows(); ++i) inc.add_row(A.row(i).transpose(), Y.row(i).transpose());
  const auto s = inc.solve();
  REQUIRE(b.ok());
  REQUIRE(s.ok());
  const double t = std::is_same<S, float>::value ? 2e-4 : 1e-11;
  CHECK((b.x.template cast<double>() - X).cwiseAbs().maxCoeff() < t * 30);
  CHECK((s.x.template cast<double>() - X).cwiseAbs().maxCoeff() < t * 30);
  CHECK(b.rank == 4);
  CHECK(s.rank == 4);
  CHECK(b.residual_rms.maxCoeff() < S(t * 100));
  CHECK(std::isfinite(double(b.condition)));
}

TEMPLATE_TEST_CASE("batch equals incremental with noise and weights", "[lsq]", float, double) {
  using S = TestType;
  MatN4<S> A;
  MatN2<S> Y;
  Eigen::Matrix<double, 4, 2> X;
  random_problem<S>(500, 0.5, A, Y, X, 2);
  Eigen::Matrix<S, Eigen::Dynamic, 1> w(A.rows());
  for (int i = 0; i < A.rows(); ++i) w(i) = S(0.5 + (i % 7) * 0.25);
  const auto b = solve_least_squares<S, 4, 2>(A, Y, w);
  IncrementalQR<S, 4, 2> inc;
  for (int i = 0; i < A.rows(); ++i) inc.add_row(A.row(i).transpose(), Y.row(i).transpose(), w(i));
  const auto s = inc.solve();
  REQUIRE(b.ok());
  REQUIRE(s.ok());
  const S t = std::is_same<S, float>::value ? S(2e-3) : S(1e-10);
  CHECK((b.x - s.x).cwiseAbs().maxCoeff() < t);
  CHECK((b.residual_rms - s.residual_rms).cwiseAbs().maxCoeff() < t);
  CHECK((b.cov_unit - s.cov_unit).cwiseAbs().maxCoeff() < t * S(1e-2));
  CHECK(std::abs(b.condition - s.condition) < t * b.condition);
  CHECK(std::abs(double(b.residual_rms(0)) - 0.5) < 0.06);
  // Normal equations cross-check of the covariance.
  const Eigen::Matrix<double, 4, 4> N = (A.template cast<double>().transpose() * w.template cast<double>().asDiagonal() *
                                         A.template cast<double>()).inverse();
  CHECK((N - s.cov_unit.template cast<double>()).cwiseAbs().maxCoeff() < 1e-3 * N.cwiseAbs().maxCoeff());
}

TEMPLATE_TEST_CASE("rank-deficient and too-small problems are reported, output finite", "[lsq]", float, double) {
  using S = TestType;
  // Two identical columns (constant attitude analogue): rank 3 of 4.
  MatN4<S> A(50, 4);
  MatN2<S> Y(50, 2);
  for (int i = 0; i < 50; ++i) {
    A.row(i) << S(i), S(2 * i), S(i), S(-1);
    Y.row(i) << S(i), S(1);
  }
  const auto b = solve_least_squares<S, 4, 2>(A, Y);
  IncrementalQR<S, 4, 2> inc;
  for (int i = 0; i < 50; ++i) inc.add_row(A.row(i).transpose(), Y.row(i).transpose());
  const auto s = inc.solve();
  CHECK(b.status == Status::rank_deficient);
  CHECK(s.status == Status::rank_deficient);
  CHECK(s.rank == 2);
  CHECK(detail::all_finite(b.x));
  CHECK(detail::all_finite(s.x));
  CHECK(detail::all_finite(s.cov_unit));
  CHECK(!s.reason.empty());
  // Too few rows.
  IncrementalQR<S, 4, 2> few;
  few.add_row(A.row(3).transpose(), Y.row(3).transpose());
  const auto f = few.solve();
  CHECK(f.status == Status::too_few_samples);
  CHECK(detail::all_finite(f.x));
  // Nothing at all.
  CHECK(IncrementalQR<S, 4, 2>().solve().status == Status::too_few_samples);
  // NaN rows are rejected, not absorbed.
  IncrementalQR<S, 4, 2> nan;
  nan.add_row(Eigen::Matrix<S, 4, 1>(std::numeric_limits<S>::quiet_NaN(), 1, 1, 1), Eigen::Matrix<S, 2, 1>(1, 1));
  CHECK(nan.rejected() == 1);
  CHECK(nan.rows() == 0);
  MatN4<S> An = A;
  An(3, 1) = std::numeric_limits<S>::infinity();
  CHECK(solve_least_squares<S, 4, 2>(An, Y).status == Status::invalid_input);
}

TEMPLATE_TEST_CASE("Huber IRLS suppresses 10% outliers", "[lsq]", float, double) {
  using S = TestType;
  MatN4<S> A;
  MatN2<S> Y;
  Eigen::Matrix<double, 4, 2> X;
  random_problem<S>(400, 0.3, A, Y, X, 3);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> sg(0, 1);
  for (int i = 0; i < 400; i += 10) Y(i, 0) += S(20 * (sg(rng) < 0.5 ? -1 : 1) + 5);
  const auto plain = solve_least_squares<S, 4, 2>(A, Y);
  RobustInfo info;
  const auto rob = solve_least_squares_huber<S, 4, 2>(A, Y, HuberOptions<S>(), info);
  REQUIRE(rob.ok());
  const double e_plain = (plain.x.col(0).template cast<double>() - X.col(0)).norm();
  const double e_rob = (rob.x.col(0).template cast<double>() - X.col(0)).norm();
  CHECK(e_rob < 0.5 * e_plain);
  CHECK(e_rob < 0.1);
  CHECK(info.used);
  CHECK(info.iterations >= 1);
  CHECK(info.downweighted >= 40);
}

TEST_CASE("covariance matches the Monte-Carlo spread", "[lsq]") {
  std::vector<Eigen::Matrix<double, 4, 1>> xs;
  Eigen::Matrix<double, 4, 4> pred = Eigen::Matrix<double, 4, 4>::Zero();
  for (unsigned seed = 0; seed < 300; ++seed) {
    MatN4<double> A;
    MatN2<double> Y;
    Eigen::Matrix<double, 4, 2> X;
    random_problem<double>(60, 1.0, A, Y, X, 100 + seed);
    // Same design each time (seeded), independent noise: reuse design from seed 100.
    MatN4<double> A0;
    MatN2<double> Y0;
    random_problem<double>(60, 0.0, A0, Y0, X, 100);
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0, 1.0);
    for (int i = 0; i < 60; ++i) Y0(i, 0) += g(rng);
    const auto s = solve_least_squares<double, 4, 2>(A0, Y0);
    xs.push_back(s.x.col(0) - X.col(0));
    pred = s.cov_unit;  // σ = 1 known
  }
  Eigen::Matrix<double, 4, 4> emp = Eigen::Matrix<double, 4, 4>::Zero();
  for (const auto& x : xs) emp += x * x.transpose();
  emp /= double(xs.size());
  for (int j = 0; j < 4; ++j) CHECK(std::abs(std::sqrt(emp(j, j) / pred(j, j)) - 1) < 0.15);
}
