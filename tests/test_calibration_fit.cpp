#include "magcal/robust_fit.hpp"
#include "synthetic_walk.hpp"
#include "test_support.hpp"

using namespace magcal;
using namespace magcal::test;

namespace {
WalkSpec noise_free(double turn = 70, double swing = 20) {
  WalkSpec w;
  w.turn_deg = turn;
  w.swing_deg = swing;
  w.n = 600;
  w.mag_noise_uT = 0;
  w.heading_noise_deg = 0;
  w.tilt_noise_deg = 0;
  return w;
}
template <class S> double tol_params() { return std::is_same<S, float>::value ? 2e-3 : 1e-9; }
}  // namespace

TEMPLATE_TEST_CASE("zero-noise data recovers every reference-aided model", "[fit]", float, double) {
  using S = TestType;
  for (FitKind k : {FitKind::bias, FitKind::diagonal, FitKind::affine}) {
    std::mt19937 rng(11);
    const SyntheticSensor sen = random_sensor(rng, k);
    const auto samples = make_walk<S>(noise_free(), sen, rng);
    FitOptions<S> o;
    o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
    o.kind = k;
    const FitResult<S> r = fit_calibration(samples, o);
    INFO(to_string(k) << ": " << r.reason);
    REQUIRE(r.ok());
    const Calibration<double> t = sen.truth(k);
    const double scale_err = (r.calibration.soft_iron.template cast<double>() - t.soft_iron).cwiseAbs().maxCoeff();
    const double bias_err = (r.calibration.bias_uT.template cast<double>() - t.bias_uT).cwiseAbs().maxCoeff();
    CHECK(scale_err < tol_params<S>());
    CHECK(bias_err < tol_params<S>() * 60);
    CHECK(r.calibration.fit == k);
    CHECK(r.residual_rms_uT.maxCoeff() < S(tol_params<S>() * 100));
    CHECK(r.rank == r.unknowns);
  }
}

TEMPLATE_TEST_CASE("reference-free sphere and ellipsoid recover a tumbled sensor", "[fit]", float, double) {
  using S = TestType;
  std::mt19937 rng(12);
  // Ellipsoid: symmetric soft iron only (a rotation is not observable without a reference).
  SyntheticSensor sen;
  sen.T << 1.1, 0.02, -0.01, 0.02, 0.9, 0.03, -0.01, 0.03, 1.05;
  sen.b = Vector3<double>(30, -20, 45);
  WalkSpec w = noise_free(360, 80);
  const auto samples = make_walk<S>(w, sen, rng);
  FitOptions<S> o;
  o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
  o.kind = FitKind::ellipsoid;
  o.enforce_coverage = false;
  const FitResult<S> r = fit_calibration(samples, o);
  INFO(r.reason);
  REQUIRE(r.ok());
  const double t = std::is_same<S, float>::value ? 5e-3 : 1e-7;
  CHECK((r.calibration.bias_uT.template cast<double>() - sen.b).cwiseAbs().maxCoeff() < t * 60);
  CHECK((r.calibration.soft_iron.template cast<double>() - sen.T.inverse()).cwiseAbs().maxCoeff() < t);
  // Sphere on a pure hard-iron sensor.
  SyntheticSensor hard;
  hard.b = sen.b;
  const auto s2 = make_walk<S>(w, hard, rng);
  o.kind = FitKind::sphere;
  const FitResult<S> rs = fit_calibration(s2, o);
  REQUIRE(rs.ok());
  CHECK((rs.calibration.bias_uT.template cast<double>() - sen.b).cwiseAbs().maxCoeff() < t * 60);
  CHECK(std::abs(double(rs.calibration.soft_iron(0, 0)) - 1) < t);
  // Ellipsoid from a flat data set (poor coverage) is refused, finite.
  const auto flat = make_walk<S>(noise_free(30, 0.0), sen, rng);
  o.kind = FitKind::ellipsoid;
  const FitResult<S> rf = fit_calibration(flat, o);
  CHECK_FALSE(rf.ok());
  CHECK(detail::finite_cal(rf.calibration));
  CHECK(!rf.reason.empty());
}

TEMPLATE_TEST_CASE("streaming accumulator equals the batch fit", "[fit]", float, double) {
  using S = TestType;
  std::mt19937 rng(13);
  const SyntheticSensor sen = random_sensor(rng);
  WalkSpec w;
  w.n = 800;
  const auto samples = make_walk<S>(w, sen, rng);
  CalibrationAccumulator<S> acc;
  for (const auto& s : samples) acc.add(s);
  FitOptions<S> o;
  o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
  const FitResult<S> a = acc.solve(o);
  const FitResult<S> b = fit_calibration(samples, o);
  REQUIRE(a.status == b.status);
  CHECK(a.kind == b.kind);
  CHECK(a.calibration.soft_iron == b.calibration.soft_iron);
  CHECK(a.calibration.bias_uT == b.calibration.bias_uT);
  CHECK(a.predicted_heading_sigma_deg == b.predicted_heading_sigma_deg);
  CHECK(acc.samples() == w.n);
  CHECK(std::abs(double(acc.estimated_mag_noise_uT().mean()) - 0.3) < 0.05);
}

TEMPLATE_TEST_CASE("degenerate data give the right status and finite output", "[fit]", float, double) {
  using S = TestType;
  std::mt19937 rng(14);
  const SyntheticSensor sen = random_sensor(rng);
  FitOptions<S> o;
  o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
  // Constant attitude, noise free: all samples identical.
  WalkSpec w = noise_free(0, 0);
  const auto same = make_walk<S>(w, sen, rng);
  for (FitKind k : {FitKind::diagonal, FitKind::affine, FitKind::sphere, FitKind::ellipsoid}) {
    o.kind = k;
    const FitResult<S> r = fit_calibration(same, o);
    INFO(to_string(k) << ": " << r.reason);
    CHECK((r.status == Status::rank_deficient || r.status == Status::check_failed));
    CHECK(detail::finite_cal(r.calibration));
    CHECK(!r.reason.empty());
  }
  // Offsets are determined by a single attitude (ArduPilot fixed-yaw style), but coverage is not.
  o.kind = FitKind::bias;
  const FitResult<S> rb = fit_calibration(same, o);
  CHECK(rb.status == Status::insufficient_coverage);
  CHECK(rb.reason.find("heading span") != std::string::npos);
  o.enforce_coverage = false;
  CHECK(fit_calibration(same, o).ok());
  // Too few samples.
  o.kind = FitKind::affine;
  const std::vector<Sample<S>> few(same.begin(), same.begin() + 3);
  const FitResult<S> rf = fit_calibration(few, o);
  CHECK(rf.status == Status::too_few_samples);
  CHECK(detail::finite_cal(rf.calibration));
  // Nothing, and NaN samples.
  o.kind.reset();
  CHECK(fit_calibration(std::vector<Sample<S>>(), o).status == Status::too_few_samples);
  std::vector<Sample<S>> bad(5);
  for (auto& s : bad) s.mag_raw_uT.x() = std::numeric_limits<S>::quiet_NaN();
  CalibrationAccumulator<S> acc;
  for (const auto& s : bad) acc.add(s);
  CHECK(acc.rejected() == 5);
  const FitResult<S> rn = acc.solve(o);
  CHECK_FALSE(rn.ok());
  CHECK(detail::finite_cal(rn.calibration));
}

TEMPLATE_TEST_CASE("samples near pitch ±90° do not break the fit", "[fit]", float, double) {
  using S = TestType;
  std::mt19937 rng(15);
  const SyntheticSensor sen = random_sensor(rng);
  WalkSpec w = noise_free(70, 20);
  w.pitch_offset_deg = 80;  // swings through 90°
  const auto samples = make_walk<S>(w, sen, rng);
  FitOptions<S> o;
  o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
  o.kind = FitKind::affine;
  o.enforce_coverage = false;
  const FitResult<S> r = fit_calibration(samples, o);
  REQUIRE(r.ok());
  CHECK((r.calibration.soft_iron.template cast<double>() - sen.T.inverse()).cwiseAbs().maxCoeff() < tol_params<S>() * 10);
}

TEMPLATE_TEST_CASE("Huber IRLS suppresses 10% outliers of 20 uT", "[fit]", float, double) {
  using S = TestType;
  std::mt19937 rng(16);
  const SyntheticSensor sen = random_sensor(rng);
  WalkSpec w;
  w.n = 800;
  auto samples = make_walk<S>(w, sen, rng);
  std::uniform_int_distribution<int> ax(0, 2);
  for (std::size_t i = 0; i < samples.size(); i += 10) samples[i].mag_raw_uT(ax(rng)) += S(20);
  FitOptions<S> o;
  o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
  o.kind = FitKind::affine;
  const FitResult<S> plain = fit_calibration(samples, o);
  o.robust = true;
  const FitResult<S> rob = fit_calibration(samples, o);
  REQUIRE(rob.ok());
  const double e_plain = validation_heading_error_deg(plain.calibration, sen);
  const double e_rob = validation_heading_error_deg(rob.calibration, sen);
  CHECK(e_rob < 0.5 * e_plain);
  CHECK(e_rob < 0.5);
  CHECK(rob.robust.used);
  CHECK(rob.robust.iterations >= 1);
  CHECK(rob.robust.downweighted >= 80);
  CHECK_FALSE(plain.robust.used);
}

TEST_CASE("predicted heading uncertainty matches the Monte-Carlo spread", "[fit]") {
  // Same sensor and walk, independent noise: the spread of the affine heading
  // error at the evaluation attitudes vs the covariance prediction.
  std::mt19937 srng(17);
  const SyntheticSensor sen = random_sensor(srng);
  const EvaluationAttitudes<double> ev;
  double sum_sq = 0, pred = 0;
  int n = 0;
  const int runs = 40;
  for (int run = 0; run < runs; ++run) {
    std::mt19937 rng(100 + unsigned(run));
    WalkSpec w;
    w.n = 600;
    const auto samples = make_walk<double>(w, sen, rng);
    FitOptions<double> o;
    o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
    o.kind = FitKind::affine;
    const FitResult<double> r = fit_calibration(samples, o);
    REQUIRE(r.ok());
    pred += r.predicted_heading_sigma_deg / runs;
    for (int j = 0; j < ev.count(); ++j) {
      const double d = heading_difference(r.calibration, sen.truth(), ev.attitude(j), calgary_field_ned()) * 180 / M_PI;
      sum_sq += d * d;
      ++n;
    }
  }
  const double emp = std::sqrt(sum_sq / n);
  INFO("empirical RMS " << emp << "°, predicted " << pred << "°");
  CHECK(emp > 0.6 * pred);
  CHECK(emp < 1.6 * pred);
}

TEST_CASE("auto picks affine with good coverage and diagonal with poor coverage", "[fit]") {
  int affine_good = 0, diag_poor = 0;
  double e_good = 0, e_poor = 0;
  const int seeds = 6;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(200 + unsigned(seed));
    const SyntheticSensor sen = random_sensor(rng);
    FitOptions<double> o;
    o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
    o.enforce_coverage = false;
    WalkSpec good;
    good.heading0_deg = 60.0 * seed;
    const FitResult<double> rg = fit_calibration(make_walk<double>(good, sen, rng), o);
    REQUIRE(rg.ok());
    affine_good += rg.kind == FitKind::affine;
    e_good += validation_heading_error_deg(rg.calibration, sen) / seeds;
    WalkSpec poor = good;
    poor.turn_deg = 15;
    poor.swing_deg = 4;
    const FitResult<double> rp = fit_calibration(make_walk<double>(poor, sen, rng), o);
    REQUIRE(rp.ok());
    INFO(rp.auto_reason);
    diag_poor += rp.kind == FitKind::diagonal;
    e_poor += validation_heading_error_deg(rp.calibration, sen) / seeds;
    CHECK(rp.candidates.size() == 3);
    CHECK(rp.auto_reason.find("chose") == 0);
  }
  CHECK(affine_good == seeds);
  CHECK(diag_poor >= seeds - 1);
  CHECK(e_good < 0.3);
  CHECK(e_poor < 2.0);
}

TEST_CASE("coverage by predicted uncertainty instead of angles", "[fit]") {
  std::mt19937 rng(300);
  const SyntheticSensor sen = random_sensor(rng);
  WalkSpec w;
  w.turn_deg = 40;  // fails the 70° heading rule
  const auto samples = make_walk<double>(w, sen, rng);
  FitOptions<double> o;
  o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
  o.kind = FitKind::affine;
  const FitResult<double> by_angle = fit_calibration(samples, o);
  CHECK(by_angle.status == Status::insufficient_coverage);
  CHECK(by_angle.reason.find("heading span") != std::string::npos);
  CHECK(detail::finite_cal(by_angle.calibration));
  o.coverage_by_uncertainty = true;
  o.max_predicted_heading_sigma_deg = 1.0;
  const FitResult<double> by_sigma = fit_calibration(samples, o);
  INFO(by_sigma.reason << " predicted " << by_sigma.predicted_heading_sigma_deg);
  CHECK(by_sigma.ok());
  o.max_predicted_heading_sigma_deg = 0.01;
  const FitResult<double> strict = fit_calibration(samples, o);
  CHECK(strict.status == Status::insufficient_coverage);
  CHECK(strict.reason.find("predicted heading uncertainty") != std::string::npos);
}

// Accuracy table (not part of the default run): ./magcal_tests "[.accuracy]" -s
TEST_CASE("accuracy on simulated dangling walks", "[.accuracy]") {
  for (auto tc : {std::pair<double, double>{70, 20}, std::pair<double, double>{30, 10}}) {
    const int seeds = 20;
    double e[4] = {0, 0, 0, 0};
    int picked_affine = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      std::mt19937 rng(1000 + unsigned(seed));
      const SyntheticSensor sen = random_sensor(rng);
      WalkSpec w;
      w.turn_deg = tc.first;
      w.swing_deg = tc.second;
      w.heading0_deg = 360.0 * seed / seeds;
      const auto samples = make_walk<double>(w, sen, rng);
      FitOptions<double> o;
      o.prior.enabled = false;  // the plain least-squares fits (the MAP fit: test_calibration_prior.cpp)
      o.enforce_coverage = false;
      const FitResult<double> ra = fit_calibration(samples, o);
      picked_affine += ra.kind == FitKind::affine;
      e[0] += validation_heading_error_deg(ra.calibration, sen) / seeds;
      int i = 1;
      for (FitKind k : {FitKind::diagonal, FitKind::affine, FitKind::bias}) {
        o.kind = k;
        e[i++] += validation_heading_error_deg(fit_calibration(samples, o).calibration, sen) / seeds;
      }
    }
    WARN("turn " << tc.first << "° swing " << tc.second << "°: auto " << e[0] << "° (affine chosen " << picked_affine
                 << "/20), diagonal " << e[1] << "°, affine " << e[2] << "°, bias " << e[3] << "°");
    if (tc.first == 70) {
      CHECK(e[0] <= 0.3);
      CHECK(e[1] <= 1.5);
    } else {
      CHECK(e[0] <= 1.25);
    }
  }
}
