// The MAP fit (calibration_prior.hpp, CalibrationAccumulator::solve_map): little
// tilt does not invent the unobservable directions, the local field is estimated,
// the uncertainty grows where the data say nothing, and real phones calibrate.
#include "magcal/calibrate.hpp"
#include "magcal/robust_fit.hpp"
#include "magcal/simulate.hpp"
#include "synthetic_walk.hpp"
#include "inria_recordings.hpp"
#include "test_support.hpp"

using namespace magcal;
using namespace magcal::test;

namespace {
// A phone held for texting: a 90° turn, ±6° of tilt, 400 µT of hard iron.
WalkSpec texting() {
  WalkSpec w;
  w.turn_deg = 90;
  w.swing_deg = 6;
  w.n = 3000;  // 60 s at 50 Hz
  return w;
}
SyntheticSensor phone(std::mt19937& rng) {
  SyntheticSensor s = random_sensor(rng, FitKind::affine);
  s.b = Vector3<double>(-70, 60, -410);
  return s;
}
// Calibration-only heading error (mean |error|, °) of `cal` for a simulated
// sensor: level, at 8 headings, noise-free readings of the field `ned_uT`.
double level_heading_error_deg(const Calibration<double>& cal, const SensorErrors& sensor,
                               const Eigen::Vector3d& ned_uT) {
  double sum = 0;
  for (int h = 0; h < 8; ++h) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(h * pi<double>() / 4, Eigen::Vector3d::UnitZ()));
    sum += std::abs(heading_error(cal.apply(sensor.distort(q.conjugate() * ned_uT)), q, declination_of(ned_uT)));
  }
  return rad_to_deg(sum / 8);
}

// The affine fit with the default prior and no coverage gate (the walks here are
// meant to be thin).
template <class S> FitOptions<S> affine_options() {
  FitOptions<S> o;
  o.enforce_coverage = false;
  o.kind = FitKind::affine;
  return o;
}

// Mean over `seeds` simulated walks (seeds first_seed, +1, ...) of the MAP affine
// fit with the reference noise stated (on) and not (off): the errors-in-variables
// correction's effect on the level heading error (°) and on the bias error (µT).
struct EivEffect {
  double err_on{0}, err_off{0}, bias_on{0}, bias_off{0};
};
EivEffect eiv_effect(const SimConfig& c, const Eigen::Vector3d& ned_uT, int seeds, std::uint64_t first_seed,
                     double heading_deg, double tilt_deg) {
  const auto fit = [](const std::vector<Sample<double>>& walk, double h, double t) {
    FitOptions<double> o = affine_options<double>();
    o.prior.reference_heading_sigma_deg = h;
    o.prior.reference_tilt_sigma_deg = t;
    return fit_calibration(walk, o);
  };
  EivEffect e;
  for (int k = 0; k < seeds; ++k) {
    const SimLog log = simulate(c, ned_uT, first_seed + static_cast<std::uint64_t>(k));
    const std::vector<Sample<double>> walk = to_samples<double>(log);
    const FitResult<double> on = fit(walk, heading_deg, tilt_deg), off = fit(walk, 0, 0);
    REQUIRE(on.ok());
    REQUIRE(off.ok());
    e.err_on += level_heading_error_deg(on.calibration, log.sensor, ned_uT) / seeds;
    e.err_off += level_heading_error_deg(off.calibration, log.sensor, ned_uT) / seeds;
    e.bias_on += (on.calibration.bias_uT - log.sensor.hard_iron_uT).norm() / seeds;
    e.bias_off += (off.calibration.bias_uT - log.sensor.hard_iron_uT).norm() / seeds;
  }
  return e;
}
}  // namespace

TEMPLATE_TEST_CASE("MAP fit from little tilt keeps the z gain at its prior", "[prior]", float, double) {
  using S = TestType;
  std::mt19937 rng(11);
  const SyntheticSensor sen = phone(rng);
  const auto walk = make_walk<S>(texting(), sen, rng);
  const FitResult<S> map = fit_calibration(walk, affine_options<S>());
  REQUIRE(map.ok());
  CHECK(map.prior_used);
  // The z gain is barely observed from ±6° of tilt: it stays near its prior, and
  // its stated σ covers its error (the raw-unit residual, docs/design/priors.md;
  // the calibrated-unit one held the mean gain and gave 1.33 ± 0.008 here).
  const double zt = sen.truth().soft_iron(2, 2);
  INFO("z gain " << map.calibration.soft_iron(2, 2) << " truth " << zt << " sigma " << map.stddev(8));
  CHECK(std::abs(double(map.calibration.soft_iron(2, 2)) - zt) < 3 * double(map.stddev(8)));
  CHECK(double(map.stddev(8)) < 0.05);  // and the data narrowed it below the prior's 0.05
  // The uncertainty says where the data are thin: far larger at 60° than level.
  REQUIRE(map.heading_sigma_by_ring_deg.size() == 4);
  CHECK(map.heading_sigma_by_ring_deg[3] > 3 * map.heading_sigma_by_ring_deg[0]);
  // Near level (the texting envelope) the calibration is good.
  CHECK(validation_heading_error_deg(map.calibration, sen) < 3.0);
}

TEST_CASE("MAP fit estimates a local field anomaly instead of bending the soft iron", "[prior]") {
  std::mt19937 rng(5);
  double e_local = 0, e_fixed = 0, err_dF = 0;
  const int seeds = 5;
  const Vector3<double> model = calgary_field_ned();
  const Vector3<double> dF(-2.0, 1.0, -6.0);  // an indoor anomaly: weaker, shallower field
  for (int k = 0; k < seeds; ++k) {
    const SyntheticSensor sen = random_sensor(rng, FitKind::affine);
    WalkSpec w;
    w.n = 3000;
    std::vector<Sample<double>> walk = make_walk<double>(w, sen, rng, model + dF);
    for (auto& s : walk) s.field_ned_uT = model;  // the fit only knows the model
    FitOptions<double> o;
    o.kind = FitKind::affine;
    const FitResult<double> local = fit_calibration(walk, o);
    o.prior.estimate_local_field = false;
    const FitResult<double> fixed = fit_calibration(walk, o);
    REQUIRE(local.ok());
    REQUIRE(fixed.ok());
    // Evaluated in the anomalous field at other attitudes.
    e_local += validation_heading_error_deg(local.calibration, sen, model + dF);
    e_fixed += validation_heading_error_deg(fixed.calibration, sen, model + dF);
    // An intensity anomaly and a uniform gain cannot be told apart (the fit holds
    // the mean gain; the true sensor's mean gain is not 1), so only the part of δF
    // across the field, which turns it, is compared.
    const Vector3<double> e = local.local_field_offset_ned_uT - dF, f = model.normalized();
    err_dF = std::max(err_dF, (e - e.dot(f) * f).norm());
  }
  INFO("local " << e_local / seeds << " fixed " << e_fixed / seeds << " worst dF error " << err_dF);
  CHECK(e_local < 0.5 * e_fixed);
  CHECK(e_local / seeds < 0.5);
  CHECK(err_dF < 1.5);
}

TEST_CASE("MAP fit: the predicted deviation from the local field covers the actual one at the attitudes of use",
          "[prior]") {
  // Texting walks (±6° of tilt): the calibration is weak along the directions the
  // walk did not turn through. The deviation the environment monitor would see at
  // the evaluation attitudes, from the calibration's error alone (noise-free
  // readings), against FitResult::predicted_deviation_sigma_uT.
  std::mt19937 rng(21);
  const Vector3<double> model = calgary_field_ned();
  const EvaluationAttitudes<double> ev;
  double actual2 = 0, predicted2 = 0, marginal2 = 0;
  const int seeds = 12;
  for (int k = 0; k < seeds; ++k) {
    const SyntheticSensor sen = phone(rng);
    const auto walk = make_walk<double>(texting(), sen, rng);
    const FitOptions<double> o = affine_options<double>();
    const FitResult<double> f = fit_calibration(walk, o);
    REQUIRE(f.ok());
    REQUIRE(f.predicted_deviation_sigma_uT > 0);
    const Vector3<double> local = model + f.local_field_offset_ned_uT;
    double sum = 0;
    for (int j = 0; j < ev.count(); ++j) {
      const Matrix3<double> B = ev.attitude(j).normalized().toRotationMatrix().transpose();
      const Vector3<double> raw = sen.T * (B * model) + sen.b;
      sum += (f.calibration.apply(raw) - B * local).squaredNorm();
    }
    actual2 += sum / ev.count();
    predicted2 += f.predicted_deviation_sigma_uT * f.predicted_deviation_sigma_uT;
    const double m = predicted_field_sigma_uT(f.calibration, f.covariance, local, ev);
    marginal2 += m * m;
  }
  const double actual = std::sqrt(actual2 / seeds), predicted = std::sqrt(predicted2 / seeds),
               marginal = std::sqrt(marginal2 / seeds);
  INFO("RMS deviation over " << seeds << " walks: actual " << actual << " uT, predicted " << predicted
                             << " uT (joint with the local field), marginal " << marginal << " uT");
  // The bias and the local field compensate each other: the joint prediction is
  // below the calibration's marginal one (3.4× here), and it is the size of what
  // happens, within a factor of 2 either way: 12 walks, and the simulated gains
  // (0.85–1.15, σ ≈ 0.09) are wider than the prior's σ of 0.05, which the
  // prediction takes as given (measured: actual 0.83 µT, predicted 0.47 µT).
  CHECK(predicted < marginal);
  CHECK(actual < 2 * predicted);
  CHECK(predicted < 2 * actual);
}

TEST_CASE("MAP fit data weight: white residuals keep their count, motion-following ones count once per correlation time", "[prior]") {
  std::mt19937 rng(3);
  const SyntheticSensor sen = random_sensor(rng, FitKind::affine);
  WalkSpec w;
  w.n = 3000;  // 60 s
  const auto walk = make_walk<double>(w, sen, rng);
  FitOptions<double> o;
  o.kind = FitKind::affine;
  const FitResult<double> r = fit_calibration(walk, o);
  REQUIRE(r.ok());
  // White simulated residuals show no slow part: they keep about their full count.
  CHECK(r.effective_samples > 1000);
  CHECK(r.data_sigma_uT >= 0.9 * r.residual_rms_uT.minCoeff());
  // Residuals that follow the motion (a slowly wandering reference heading error,
  // correlated over seconds) count at most once per correlation_time_s.
  std::vector<Sample<double>> slow = walk;
  for (std::size_t i = 0; i < slow.size(); ++i) {
    const double e = deg_to_rad(3.0 * std::sin(0.4 * slow[i].time_s) + 2.0 * std::sin(0.13 * slow[i].time_s + 1));
    slow[i].q_nb = (Eigen::AngleAxisd(e, Vector3<double>::UnitZ()) * slow[i].q_nb).normalized();
  }
  const FitResult<double> s2 = fit_calibration(slow, o);
  REQUIRE(s2.ok());
  CHECK(s2.effective_samples <= 60.0 / o.prior.correlation_time_s + 1e-9);
  CHECK(s2.effective_samples >= 10);
  CHECK(s2.data_sigma_uT > s2.residual_rms_uT.maxCoeff());
}

TEST_CASE("MAP fit: reference heading noise is corrected as an error in a regressor", "[prior]") {
  // The MAP rows regress the raw reading on the reference-rotated model field, so
  // reference heading noise is noise in a regressor. At the equator the whole field
  // is horizontal and 1° of noise moves it by 0.46 µT per sample: on the paper's
  // dangling walk (70° turn, ± 10° swing) the uncorrected fit is off by ≈ 2 µT of
  // bias and ≈ 3° of heading, consistently across seeds (`magcal simulate`
  // reproduces it); the correction removes most of that.
  const Eigen::Vector3d equator(24.96, -8.97, -0.84);
  SimConfig c;
  c.trajectory = default_trajectory(Scenario::dangling);
  c.reference.attitude_noise_deg = 0;  // the heading noise (1°) alone
  const EivEffect e = eiv_effect(c, equator, 4, 1000, 1, 0);
  const double err_on = e.err_on, err_off = e.err_off, bias_on = e.bias_on, bias_off = e.bias_off;
  INFO("corrected: " << err_on << " deg, bias error " << bias_on << " uT; uncorrected: " << err_off << " deg, "
                     << bias_off << " uT");
  CHECK(bias_off > 1.0);
  CHECK(err_off > 1.5);
  CHECK(bias_on < 0.5 * bias_off);
  CHECK(err_on < 0.5 * err_off);
}

TEST_CASE("MAP fit: a stated reference tilt noise is corrected the same way", "[prior]") {
  // In a trousers pocket (pitch 80°) the phone's x axis points down, so tilt noise
  // (0.5°) turns the 53 µT vertical field across it: uncorrected, the fit is several
  // degrees off for level use; told the tilt σ it is not.
  const Eigen::Vector3d calgary(15.82, 3.77, 52.83);
  SimConfig c;
  c.trajectory = default_trajectory(Scenario::pocket);
  c.reference.heading_noise_deg = 0;  // the tilt noise (0.5°) alone
  const EivEffect e = eiv_effect(c, calgary, 2, 2000, 0, 0.5);
  const double err_on = e.err_on, err_off = e.err_off;
  INFO("tilt sigma stated: " << err_on << " deg; not stated: " << err_off << " deg");
  CHECK(err_off > 2.0);
  CHECK(err_on < 0.5 * err_off);
}

TEST_CASE("MAP fit: an unstated reference tilt noise is estimated from the residuals and corrected", "[prior]") {
  // The same pocket walk, nothing stated: solve_and_judge (what magcal calibrate
  // and the online calibrator use) reads the tilt noise off the first fit's
  // residuals — across the field beyond twice the along-field variance — and fits
  // again with it. Without tilt noise the excess stays below what the axes'
  // unequal noise can fake (the simulated gains differ by up to ±15 %), and the
  // first fit is kept.
  const Eigen::Vector3d calgary(15.82, 3.77, 52.83);
  for (const double tilt : {0.5, 0.0}) {
    SimConfig c;
    c.trajectory = default_trajectory(Scenario::pocket);
    c.reference.attitude_noise_deg = tilt;  // and the default 1° of heading noise, stated (the prior's default)
    const SimLog log = simulate(c, calgary, 2000);
    const std::vector<Sample<double>> walk = to_samples<double>(log);
    const FitOptions<double> o = affine_options<double>();
    const auto fit = [&walk](const FitOptions<double>& f) { return fit_calibration(walk, f); };
    const CalibrationVerdict<double> v = solve_and_judge(fit, o, QualityLimits<double>{}, quality_pass_over(walk));
    FitOptions<double> plain = o;
    plain.prior.estimate_reference_tilt = false;
    const FitResult<double> first = fit_calibration(walk, plain);
    REQUIRE(v.fit.ok());
    REQUIRE(first.ok());
    const double err = level_heading_error_deg(v.fit.calibration, log.sensor, calgary);
    const double err_first = level_heading_error_deg(first.calibration, log.sensor, calgary);
    INFO("simulated tilt noise " << tilt << " deg: estimated " << v.reference_tilt.sigma_deg << " deg (excess "
                                 << v.reference_tilt.excess_uT2 << " ± " << v.reference_tilt.stderr_uT2
                                 << " uT²); level error " << err << " deg, without the estimate " << err_first);
    if (tilt > 0) {
      CHECK(v.reference_tilt.significant);
      CHECK(v.reference_tilt_estimated);
      CHECK(v.reference_tilt.sigma_deg == Approx(tilt).epsilon(0.2));
      CHECK(v.reference_tilt_sigma_deg == Approx(v.reference_tilt.sigma_deg));
      CHECK(err_first > 2.0);
      CHECK(err < 0.5 * err_first);
    } else {
      CHECK_FALSE(v.reference_tilt.significant);
      CHECK_FALSE(v.reference_tilt_estimated);
      CHECK(v.reference_tilt.sigma_deg < 0.25);  // what the axes' unequal noise fakes: below the anisotropy bound
      CHECK(err == Approx(err_first));
    }
  }
  // A stated σ (or 0 with the estimate off) is used as given: no estimate.
  SimConfig c;
  c.trajectory = default_trajectory(Scenario::pocket);
  const std::vector<Sample<double>> walk = to_samples<double>(simulate(c, calgary, 2000));
  FitOptions<double> stated = affine_options<double>();
  stated.prior.reference_tilt_sigma_deg = 0.3;
  const CalibrationVerdict<double> v = solve_and_judge(
      [&walk](const FitOptions<double>& f) { return fit_calibration(walk, f); }, stated, QualityLimits<double>{},
      quality_pass_over(walk));
  CHECK_FALSE(v.reference_tilt_estimated);
  CHECK(v.reference_tilt.sigma_deg == 0.0);
  CHECK(v.reference_tilt_sigma_deg == Approx(0.3));
}

TEST_CASE("solve_and_judge keeps the first fit when the corrected refit runs off", "[prior]") {
  // A refit whose plain residual grows beyond the noise's share is refused: here a
  // solver that returns a fit with a large residual whenever a tilt σ is stated.
  const Eigen::Vector3d calgary(15.82, 3.77, 52.83);
  SimConfig c;
  c.trajectory = default_trajectory(Scenario::pocket);
  const std::vector<Sample<double>> walk = to_samples<double>(simulate(c, calgary, 2001));
  const auto fit = [&walk](const FitOptions<double>& f) {
    FitResult<double> r = fit_calibration(walk, f);
    if (f.prior.reference_tilt_sigma_deg > 0) r.residual_rms_uT *= 5.0;
    return r;
  };
  const CalibrationVerdict<double> v =
      solve_and_judge(fit, affine_options<double>(), QualityLimits<double>{}, quality_pass_over(walk));
  REQUIRE(v.reference_tilt.significant);
  CHECK(v.reference_tilt_unstable);
  CHECK_FALSE(v.reference_tilt_estimated);
  CHECK(v.reference_tilt_sigma_deg == 0.0);
}

TEST_CASE("an invalid prior is refused, not used", "[prior]") {
  std::mt19937 rng(1);
  const SyntheticSensor sen = random_sensor(rng, FitKind::affine);
  const auto walk = make_walk<double>(WalkSpec{}, sen, rng);
  FitOptions<double> o;
  o.kind = FitKind::affine;
  o.prior.scale_sigma = 0;
  const FitResult<double> r = fit_calibration(walk, o);
  CHECK(r.status == Status::invalid_input);
  CHECK(r.reason.find("invalid prior") != std::string::npos);
  CHECK(detail::finite_cal(r.calibration));
}

namespace {
// An Inria recording with the hall's model field (trials.json model_field: WMM2015; IGRF agrees to 0.02 µT).
std::vector<Sample<double>> inria(const std::string& name) {
  return test::read_inria(name + ".csv", Vector3<double>(22.76, 0.59, 41.20));
}
}  // namespace

TEST_CASE("real phone: a texting calibration holds on the phone's AR recording", "[prior][real]") {
  MAGCAL_REQUIRE_SHARED();
  const auto cal = inria("Thibaud_Nexus5_NoDist_Texting");
  const auto eval = inria("Thibaud_Nexus5_NoDist_AR");
  REQUIRE(cal.size() > 1000);
  FitOptions<double> o;
  o.enforce_coverage = false;
  const FitResult<double> map = fit_calibration(cal, o);
  REQUIRE(map.ok());
  o.prior.enabled = false;
  o.kind = FitKind::affine;
  const FitResult<double> plain = fit_calibration(cal, o);
  const double e_map = mean_heading_error_deg(eval, map.calibration);
  const double e_plain = plain.ok() ? mean_heading_error_deg(eval, plain.calibration) : 180.0;
  INFO("MAP " << e_map << " deg, plain affine " << e_plain << " deg");
  // The phone OS's own calibration gives 5.5° on this AR recording (issue 13), the
  // oracle (an affine fit on the AR recording itself) 2.9°: the MAP fit must beat
  // the OS; the plain fit is tens of degrees off.
  CHECK(e_map < 5.5);
  CHECK(e_plain > 2 * e_map);
  // A hall field of ≈ 38 µT against the model's 47 µT: the anomaly is estimated.
  CHECK(map.local_field_offset_ned_uT.norm() > 3.0);
}

