// The batch verdict (calibrate.hpp): a good walk passes every check, a walk without
// a turn fails with the coverage code, a short tilt span passes on the
// calibration's own heading σ, a rotated calibration fails the heading
// check; remedies name settings through the caller's namer, never a CLI flag.
#include "synthetic_walk.hpp"

#include <magcal/calibrate.hpp>

#include <catch2/catch.hpp>

#include <random>
#include <string>

using namespace magcal;

namespace {

test::WalkSpec turning_walk() {
  test::WalkSpec w;
  w.turn_deg = 200;  // heading span ≈ 200° ≥ 70° (coverage.hpp)
  w.swing_deg = 25;  // pitch and roll spans ≈ 50° ≥ 20°
  w.n = 2000;
  return w;
}

const char* cli_like_name(QualitySetting s) {
  return s == QualitySetting::max_heading_mean ? "--max-heading-mean" : nullptr;  // the rest: the library's names
}

}  // namespace

TEMPLATE_TEST_CASE("calibrate: a simulated walk passes every check", "[calibrate]", float, double) {
  using S = TestType;
  std::mt19937 rng(11);
  const test::SyntheticSensor sensor = test::random_sensor(rng);
  const std::vector<Sample<S>> walk = test::make_walk<S>(turning_walk(), sensor, rng);
  CalibrateConfig<S> config;
  const CalibrationVerdict<S> v = calibrate(walk, config);
  const QualityReport all = v.checks();
  std::string messages;
  for (const QualityCheck& c : all.checks) messages += c.name + ": " + c.message + "\n";
  INFO(messages);
  CHECK(v.fit.ok());
  CHECK(v.fit_usable());
  CHECK(v.passed());
  CHECK(v.failed_count() == 0);
  // Coverage first (samples, three spans), then the quality checks with the fit's figures.
  REQUIRE(v.coverage.checks.size() == 4);
  CHECK(v.coverage.checks[0].name == "coverage_samples");
  CHECK(v.coverage.find("heading_span")->value > 150);
  CHECK(v.quality.find("residual_rms"));
  REQUIRE(v.quality.find("heading_sigma"));
  CHECK(v.quality.find("heading_sigma")->value == Approx(v.envelope.core_sigma_deg));
  CHECK(all.checks.size() == v.coverage.checks.size() + v.quality.checks.size());
  CHECK(v.stats.samples == walk.size());
  CHECK(v.budget.per_sample_sigma_deg >= 1.0);  // at least the 1° reference of the walk
  // The calibration found is the sensor's: heading within a fraction of a degree.
  CHECK(test::validation_heading_error_deg(v.fit.calibration, sensor) < 0.5);
}

TEMPLATE_TEST_CASE("calibrate: a walk without a turn fails with the coverage code", "[calibrate]", float, double) {
  using S = TestType;
  std::mt19937 rng(12);
  const test::SyntheticSensor sensor = test::random_sensor(rng);
  test::WalkSpec w = turning_walk();
  w.turn_deg = 20;  // < 70° heading span
  const std::vector<Sample<S>> walk = test::make_walk<S>(w, sensor, rng);
  const CalibrationVerdict<S> v = calibrate(walk, CalibrateConfig<S>{});
  CHECK_FALSE(v.passed());
  CHECK_FALSE(v.fit_usable());
  CHECK(v.fit.status == Status::insufficient_coverage);
  const QualityCheck* h = v.coverage.find("heading_span");
  REQUIRE(h);
  CHECK_FALSE(h->passed);
  CHECK(std::string(h->code()) == "heading_span_too_small");
  CHECK(h->value < 30);
  CHECK(h->limit == 70);
  // The remedy names the threshold as the library spells it, not a CLI flag.
  CHECK(h->message.find("turn further or lower CoverageThresholds::min_heading_span_deg") != std::string::npos);
  CHECK(h->message.find("--") == std::string::npos);
  // A refusal by the spans adds no "fit" check: the span checks say it.
  CHECK_FALSE(v.coverage.find("fit"));
}

TEMPLATE_TEST_CASE("calibrate: a rotated calibration fails the heading check", "[calibrate]", float, double) {
  using S = TestType;
  std::mt19937 rng(13);
  const test::SyntheticSensor sensor = test::random_sensor(rng);
  const std::vector<Sample<S>> walk = test::make_walk<S>(turning_walk(), sensor, rng);
  const CalibrateConfig<S> config;
  const FitOptions<S> fo = config.fit_options();
  FitResult<S> fit = fit_calibration(walk, fo);
  REQUIRE(fit.ok());
  // Turn the calibrated field by 10° about body z: every heading is off by ≈10°,
  // far beyond the budget limit of ≈3° (quality.hpp), while the field's size and
  // dip stay right.
  const Matrix3<S> Rz = Eigen::AngleAxis<S>(S(10 * M_PI / 180), Vector3<S>::UnitZ()).toRotationMatrix();
  fit.calibration.soft_iron = Rz * fit.calibration.soft_iron;
  QualityLimits<S> limits = config.quality_limits();
  const CalibrationVerdict<S> v = judge_fit(fit, fo, limits, quality_pass_over(walk));
  CHECK(v.coverage.passed());
  CHECK_FALSE(v.passed());
  const QualityCheck* m = v.quality.find("heading_mean_abs");
  REQUIRE(m);
  CHECK_FALSE(m->passed);
  CHECK(m->reason == QualityReason::heading_mean_too_large);
  CHECK(m->value == Approx(10).margin(1.5));
  CHECK(m->message.find("or raise QualityLimits::max_heading_mean_deg") != std::string::npos);
  CHECK(v.quality.find("intensity_diff")->passed);
  // The caller's names: a CLI maps the setting codes to its flags.
  limits.setting_name = cli_like_name;
  const CalibrationVerdict<S> named = judge_fit(fit, fo, limits, quality_pass_over(walk));
  const std::string msg = named.quality.find("heading_mean_abs")->message;
  CHECK(msg.find("state a noisier reference with QualityLimits::reference_heading_sigma_deg, or raise "
                 "--max-heading-mean") != std::string::npos);
}

TEMPLATE_TEST_CASE("calibrate: a short tilt span passes on the heading_sigma check's limit", "[calibrate]", float,
                   double) {
  // The paper's 20° pitch/roll rule is a proxy for "the calibration is determined
  // where it is used"; the heading_sigma check measures that directly. Both use
  // one limit (heading_sigma_limit_deg): 2°, raised to the per-sample heading noise.
  using S = TestType;
  std::mt19937 rng(14);
  const test::SyntheticSensor sensor = test::random_sensor(rng);
  test::WalkSpec w = turning_walk();
  w.swing_deg = 7;              // pitch and roll spans ≈ 14° < 20°: texting
  w.heading_noise_deg = 3;      // a noisy reference, stated as such
  const std::vector<Sample<S>> walk = test::make_walk<S>(w, sensor, rng);
  CalibrateConfig<S> config;
  config.limits.reference_heading_sigma_deg = S(3);
  config.fit.prior.reference_heading_sigma_deg = S(3);
  // Below this walk's σ (≈ 0.3°), but the per-sample noise (≈ 3.5°) raises it.
  config.limits.max_heading_sigma_deg = S(0.1);
  const CalibrationVerdict<S> v = calibrate(walk, config);
  const QualityCheck* pitch = v.coverage.find("pitch_span");
  const QualityCheck* sigma = v.quality.find("heading_sigma");
  REQUIRE(pitch);
  REQUIRE(sigma);
  INFO("core sigma " << v.envelope.core_sigma_deg << ", limit " << sigma->limit << ": " << pitch->message);
  CHECK(pitch->value < 20);
  CHECK(sigma->limit == Approx(heading_sigma_limit_deg(v.stats, config.quality_limits())));
  CHECK(sigma->limit > 3);  // raised to the noise
  CHECK(v.envelope.core_sigma_deg > 0.1);
  CHECK(pitch->passed == sigma->passed);
  CHECK(pitch->passed);
  CHECK(pitch->message.find("(the paper's rule), accepted") != std::string::npos);
  CHECK(v.envelope.trusted_tilt_deg >= 20);  // trusted by the same limit

  // Too few samples for that: both refuse, with the same limit.
  test::WalkSpec shortw = w;
  shortw.n = 60;
  shortw.swing_deg = 2;
  const std::vector<Sample<S>> few = test::make_walk<S>(shortw, sensor, rng);
  const CalibrationVerdict<S> f = calibrate(few, config);
  const QualityCheck* fp = f.coverage.find("pitch_span");
  const QualityCheck* fs = f.quality.find("heading_sigma");
  REQUIRE(fp);
  REQUIRE(fs);
  INFO("core sigma " << f.envelope.core_sigma_deg << ", limit " << fs->limit);
  CHECK_FALSE(fs->passed);
  CHECK_FALSE(fp->passed);
  CHECK_FALSE(f.passed());
}
