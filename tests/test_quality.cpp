#include "magcal/quality.hpp"
#include "test_support.hpp"

#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace magcal;

namespace {

// Calgary-like field (NED, µT): F 55.1, I 72.8°, D 14°.
template <class S> Vector3<S> calgary() {
  const double F = 55.1, I = 72.8 * 3.14159265358979 / 180, D = 14.0 * 3.14159265358979 / 180;
  return Vector3<double>(F * std::cos(I) * std::cos(D), F * std::cos(I) * std::sin(D), F * std::sin(I))
      .template cast<S>();
}

// The sensor: raw = M · h_body + b_true + noise, with M = diag(gamma) + small
// off-diagonal terms. The right calibration is soft_iron = M⁻¹, bias = b_true.
struct Sensor {
  Matrix3<double> M;
  Vector3<double> b;
};

inline Sensor make_sensor(const Vector3<double>& bias_uT = Vector3<double>(25, -40, 12)) {
  Sensor s;
  s.M << 1.08, 0.01, -0.02,
         0.00, 0.93, 0.015,
         0.01, -0.01, 1.12;
  s.b = bias_uT;
  return s;
}

// A hand-held calibration walk: headings 0–120°, pitch/roll ±20°, 50 Hz, 60 s,
// with 0.3 µT magnetometer noise, 0.5° tilt noise and 1° heading noise on the
// reference attitude (as in ANCHORS.md).
template <class S>
std::vector<Sample<S>> make_walk(const Sensor& sensor, unsigned seed = 7,
                                 const Vector3<double>& m = calgary<double>()) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::vector<Sample<S>> out;
  const int n = 3000;
  for (int i = 0; i < n; ++i) {
    const double t = i / 50.0;
    const double h = deg_to_rad(60.0 + 60.0 * std::sin(2 * pi<double>() * t / 30.0));
    const double p = deg_to_rad(20.0 * std::sin(2 * pi<double>() * t / 4.1));
    const double r = deg_to_rad(20.0 * std::sin(2 * pi<double>() * t / 5.3 + 1.0));
    const Quaternion<double> q_true = quaternion_from_euler(EulerAngles<double>{h, p, r});
    Vector3<double> raw = sensor.M * (q_true.conjugate() * m) + sensor.b;
    for (int k = 0; k < 3; ++k) raw(k) += 0.3 * n01(rng);
    const double tn = deg_to_rad(0.5), hn = deg_to_rad(1.0);
    const Quaternion<double> q_ref = quaternion_from_euler(
        EulerAngles<double>{h + hn * n01(rng), p + tn * n01(rng), r + tn * n01(rng)});
    Sample<S> s;
    s.time_s = static_cast<S>(t);
    s.mag_raw_uT = raw.cast<S>();
    s.q_nb = q_ref.cast<S>();
    s.field_ned_uT = m.cast<S>();
    s.has_reference_heading = true;
    out.push_back(s);
  }
  return out;
}

template <class S> Calibration<S> right_calibration(const Sensor& sensor) {
  Calibration<double> c{FitKind::affine, sensor.M.inverse(), sensor.b};
  return c.template cast<S>();
}

// Fixed limits for the message tests: the heading limits given (3° mean, 5° p95) and
// no local-field allowance (outdoors), instead of the error-budget defaults.
template <class S> QualityLimits<S> fixed_limits() {
  QualityLimits<S> l;
  l.max_heading_mean_deg = S(3);
  l.max_heading_p95_deg = S(5);
  l.local_horizontal_sigma_uT = S(0);
  l.local_vertical_sigma_uT = S(0);
  return l;
}

template <class S> FitSummary<S> good_fit() {
  FitSummary<S> f;
  f.residual_rms_uT = S(0.8);
  f.heading_sigma_deg = S(0.6);
  return f;
}

std::string fmt1(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

TEMPLATE_TEST_CASE("a good calibration passes every quality check", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  const QualityReport r = check_quality(right_calibration<S>(sensor), make_walk<S>(sensor), good_fit<S>());
  for (const QualityCheck& c : r.checks) {
    INFO(c.name << ": " << c.message);
    CHECK(c.passed);
    CHECK(c.reason == QualityReason::ok);
    CHECK(std::string(c.code()) == "ok");
    CHECK(std::isfinite(c.value));
  }
  CHECK(r.passed());
  CHECK(r.failed_count() == 0);
  REQUIRE(r.checks.size() == 13);
  const char* names[] = {"samples", "scale_min", "scale_max", "soft_iron_handedness", "bias", "heading_mean_abs",
                         "heading_p95", "intensity_diff", "inclination_diff", "horizontal_diff_rms",
                         "vertical_diff_rms", "residual_rms", "heading_sigma"};
  for (std::size_t i = 0; i < 13; ++i) CHECK(r.checks[i].name == names[i]);
  // The heading error is at its noise floor (1° reference noise + tilt noise), not 0.
  const QualityCheck* mean = r.find("heading_mean_abs");
  REQUIRE(mean);
  CHECK(mean->value > 0.3);
  CHECK(mean->value < 2.0);
  CHECK(r.find("samples")->value == 3000);
}

TEMPLATE_TEST_CASE("a wrong scale fails scale_max with its message", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  Calibration<S> cal = right_calibration<S>(sensor);
  cal.fit = FitKind::diagonal;
  cal.soft_iron = Vector3<S>(S(1), S(1), S(0.4)).asDiagonal();  // γz = 2.5
  const QualityReport r = check_quality(cal, make_walk<S>(sensor), good_fit<S>());
  CHECK_FALSE(r.passed());
  const QualityCheck* c = r.find("scale_max");
  REQUIRE(c);
  CHECK_FALSE(c->passed);
  CHECK(c->reason == QualityReason::scale_too_large);
  CHECK(std::string(c->code()) == "scale_too_large");
  CHECK(c->value == Approx(2.5).epsilon(1e-5));
  CHECK(c->limit == 2.0);
  CHECK(c->message ==
        "largest scale factor 2.500 > 2 allowed; check the unit of the magnetometer column (µT, not mG or nT) "
        "or raise QualityLimits::max_scale");
  CHECK(r.find("scale_min")->passed);  // γ = 1 is fine
}

TEMPLATE_TEST_CASE("a too small scale fails scale_min", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  Calibration<S> cal = right_calibration<S>(sensor);
  cal.soft_iron = Vector3<S>(S(2.5), S(1), S(1)).asDiagonal();  // γx = 0.4
  const QualityReport r = check_quality(cal, make_walk<S>(sensor), good_fit<S>());
  const QualityCheck* c = r.find("scale_min");
  REQUIRE(c);
  CHECK_FALSE(c->passed);
  CHECK(c->reason == QualityReason::scale_too_small);
  CHECK(c->message == "smallest scale factor 0.400 < 0.5 allowed; check the unit of the magnetometer column (µT, "
                      "not mG or nT) or raise QualityLimits::min_scale");
}

TEMPLATE_TEST_CASE("a mirrored soft iron fails soft_iron_handedness", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  Calibration<S> cal = right_calibration<S>(sensor);
  cal.soft_iron.row(1) *= S(-1);
  const QualityReport r = check_quality(cal, make_walk<S>(sensor), good_fit<S>());
  const QualityCheck* c = r.find("soft_iron_handedness");
  REQUIRE(c);
  CHECK_FALSE(c->passed);
  CHECK(c->reason == QualityReason::soft_iron_reflection);
  CHECK(c->value < 0);
}

TEMPLATE_TEST_CASE("a singular or NaN soft iron fails the scale checks without NaN", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  const auto walk = make_walk<S>(sensor);
  Calibration<S> cal = right_calibration<S>(sensor);
  cal.soft_iron.row(2).setZero();
  const QualityReport r = check_quality(cal, walk, good_fit<S>());
  for (const char* name : {"scale_min", "scale_max", "soft_iron_handedness"}) {
    const QualityCheck* c = r.find(name);
    REQUIRE(c);
    CHECK_FALSE(c->passed);
    CHECK(c->message.find("singular") != std::string::npos);
  }
  cal.soft_iron(0, 0) = std::numeric_limits<S>::quiet_NaN();
  const QualityReport r2 = check_quality(cal, walk, good_fit<S>());
  CHECK(r2.find("scale_max")->reason == QualityReason::invalid_input);
  CHECK(r2.find("samples")->reason == QualityReason::too_few_samples);  // every sample became NaN
  for (const QualityCheck& c : r2.checks) {
    CHECK(std::isfinite(c.value));
    CHECK(std::isfinite(c.limit));
  }
}

TEMPLATE_TEST_CASE("an implausible bias fails the bias check with its message", "[quality]", float, double) {
  using S = TestType;
  // The data really have 250 µT of hard iron and the calibration finds it: every
  // data check passes, only the plausibility limit does not.
  const Sensor sensor = make_sensor(Vector3<double>(1800, -2400, 0));
  const QualityReport r = check_quality(right_calibration<S>(sensor), make_walk<S>(sensor), good_fit<S>());
  const QualityCheck* c = r.find("bias");
  REQUIRE(c);
  CHECK_FALSE(c->passed);
  CHECK(c->reason == QualityReason::bias_too_large);
  CHECK(c->value == Approx(3000).epsilon(1e-5));
  CHECK(c->message == "hard-iron bias magnitude 3000.0 µT > 2500 µT allowed; check the magnetometer unit, move the "
                      "sensor away from magnets or steel on the device, or raise QualityLimits::max_bias_uT");
  CHECK(r.failed_count() == 1);
  // And a wrong bias (off by 20 µT on x) breaks the data checks too.
  Calibration<S> wrong = right_calibration<S>(make_sensor());
  wrong.bias_uT.x() += S(20);
  const QualityReport r2 = check_quality(wrong, make_walk<S>(make_sensor()), good_fit<S>());
  CHECK_FALSE(r2.passed());
  CHECK(r2.find("bias")->passed);
  CHECK_FALSE(r2.find("horizontal_diff_rms")->passed);
  CHECK(r2.find("horizontal_diff_rms")->reason == QualityReason::horizontal_mismatch);
}

TEMPLATE_TEST_CASE("a heading-biased calibration fails the heading checks with their messages", "[quality]", float,
                   double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  // Rotating the calibrated output about body z by 8° turns the magnetometer
  // heading by ≈8° (the walk stays within 20° of level).
  Calibration<S> cal = right_calibration<S>(sensor);
  const Matrix3<S> Rz = Eigen::AngleAxis<S>(deg_to_rad(S(8)), Vector3<S>::UnitZ()).toRotationMatrix();
  cal.soft_iron = (Rz * cal.soft_iron).eval();
  const QualityReport r = check_quality(cal, make_walk<S>(sensor), good_fit<S>(), fixed_limits<S>());
  const QualityCheck* mean = r.find("heading_mean_abs");
  const QualityCheck* p95 = r.find("heading_p95");
  REQUIRE(mean);
  REQUIRE(p95);
  CHECK_FALSE(mean->passed);
  CHECK_FALSE(p95->passed);
  CHECK(mean->reason == QualityReason::heading_mean_too_large);
  CHECK(p95->reason == QualityReason::heading_p95_too_large);
  CHECK(mean->value == Approx(8).margin(1.5));
  CHECK(p95->value > mean->value);
  CHECK(p95->message == "calibrated heading p95 error " + fmt1("%.1f", p95->value) +
                            "° > 5° allowed; recalibrate away from steel structures, state a noisier reference with "
                            "QualityLimits::reference_heading_sigma_deg, or raise QualityLimits::max_heading_p95_deg");
  CHECK(mean->message == "calibrated heading mean error " + fmt1("%.1f", mean->value) +
                             "° > 3° allowed; check the reference heading for a bias, recalibrate away from steel "
                             "structures, state a noisier reference with QualityLimits::reference_heading_sigma_deg, or raise "
                             "QualityLimits::max_heading_mean_deg");
  // The rotation keeps lengths: intensity and scale pass.
  CHECK(r.find("intensity_diff")->passed);
  CHECK(r.find("scale_max")->passed);
  // Raising the limits makes it pass (the limits are what the checks compare with).
  QualityLimits<S> loose = fixed_limits<S>();
  loose.max_heading_mean_deg = S(12);
  loose.max_heading_p95_deg = S(30);
  const QualityReport r2 = check_quality(cal, make_walk<S>(sensor), good_fit<S>(), loose);
  CHECK(r2.find("heading_mean_abs")->passed);
  CHECK(r2.find("heading_p95")->passed);
  CHECK(r2.find("heading_p95")->limit == 30.0);
}

TEMPLATE_TEST_CASE("a field-magnitude mismatch fails intensity_diff with its message", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  Calibration<S> cal = right_calibration<S>(sensor);
  cal.soft_iron *= S(0.85);  // calibrated |h| is 15 % short: 8.3 µT
  const QualityReport r = check_quality(cal, make_walk<S>(sensor), good_fit<S>(), fixed_limits<S>());
  const QualityCheck* c = r.find("intensity_diff");
  REQUIRE(c);
  CHECK_FALSE(c->passed);
  CHECK(c->reason == QualityReason::intensity_mismatch);
  CHECK(c->value == Approx(0.15 * 55.1).margin(0.2));
  CHECK(c->message == "calibrated field intensity differs from the model by " + fmt1("%.1f", c->value) +
                          " µT > 5 µT allowed; check the model date and location and the magnetometer unit, "
                          "recalibrate away from steel structures, or raise QualityLimits::max_intensity_diff_uT or "
                          "CalibrationPrior::local_horizontal_sigma_uT/local_vertical_sigma_uT");
  // Direction is kept: heading and inclination pass, so does the scale range.
  CHECK(r.find("heading_mean_abs")->passed);
  CHECK(r.find("inclination_diff")->passed);
  CHECK(r.find("scale_max")->passed);
  // 15 % of the 52.6 µT vertical component is 7.9 µT, within the 10 µT limit.
  CHECK(r.find("vertical_diff_rms")->value == Approx(0.15 * 55.1 * std::sin(deg_to_rad(72.8))).margin(0.3));
  CHECK(r.find("vertical_diff_rms")->passed);
}

TEMPLATE_TEST_CASE("an inclination mismatch fails inclination_diff", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  Calibration<S> cal = right_calibration<S>(sensor);
  // Tilting the output 12° about body y (pitch) moves the dip by several degrees
  // (the full 12° only when heading north; the walk heads 0–120°).
  const Matrix3<S> Ry = Eigen::AngleAxis<S>(deg_to_rad(S(12)), Vector3<S>::UnitY()).toRotationMatrix();
  cal.soft_iron = (Ry * cal.soft_iron).eval();
  const QualityReport r = check_quality(cal, make_walk<S>(sensor), good_fit<S>(), fixed_limits<S>());
  const QualityCheck* c = r.find("inclination_diff");
  REQUIRE(c);
  CHECK_FALSE(c->passed);
  CHECK(c->reason == QualityReason::inclination_mismatch);
  CHECK(c->value > 5);
}

TEMPLATE_TEST_CASE("fit figures are checked when given and left out when not", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  const auto walk = make_walk<S>(sensor);
  FitSummary<S> bad;
  bad.residual_rms_uT = S(3.4);
  bad.heading_sigma_deg = S(2.6);
  const QualityReport r = check_quality(right_calibration<S>(sensor), walk, bad, fixed_limits<S>());
  const QualityCheck* res = r.find("residual_rms");
  const QualityCheck* sig = r.find("heading_sigma");
  REQUIRE(res);
  REQUIRE(sig);
  CHECK(res->reason == QualityReason::residual_too_large);
  CHECK(res->message == "fit residual RMS 3.40 µT > 3 µT allowed; the error model does not explain the data: try "
                        "the affine fit, recalibrate away from steel structures, or raise QualityLimits::max_residual_rms_uT");
  CHECK(sig->reason == QualityReason::heading_uncertainty_too_large);
  // The limit is 2° or the data's per-sample heading noise, whichever is larger (here 2.1°).
  CHECK(sig->message.rfind("predicted heading uncertainty of the calibration at tilts up to 20° 2.60° > 2.1", 0) == 0);
  CHECK(sig->message.find("allowed; turn through a wider heading range and tilt more while calibrating, or raise "
                          "QualityLimits::max_heading_sigma_deg (limit 2° raised to the per-sample heading noise") != std::string::npos);
  CHECK(r.failed_count() == 2);
  const QualityReport r2 = check_quality(right_calibration<S>(sensor), walk);
  CHECK(r2.find("residual_rms") == nullptr);
  CHECK(r2.find("heading_sigma") == nullptr);
  CHECK(r2.passed());
}

TEMPLATE_TEST_CASE("streaming accumulator equals the batch helper and skips bad samples", "[quality]", float,
                   double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  auto walk = make_walk<S>(sensor);
  QualityAccumulator<S> acc(right_calibration<S>(sensor));
  for (const auto& s : walk) acc.add(s);
  Sample<S> bad = walk[0];
  bad.mag_raw_uT.x() = std::numeric_limits<S>::quiet_NaN();
  acc.add(bad);
  Sample<S> zero = walk[0];
  zero.field_ned_uT.setZero();
  acc.add(zero);
  const QualityStats st = acc.stats();
  CHECK(st.samples == walk.size());
  CHECK(st.rejected == 2);
  const QualityReport a = evaluate_quality(acc, good_fit<S>());
  const QualityReport b = check_quality(right_calibration<S>(sensor), walk, good_fit<S>());
  REQUIRE(a.checks.size() == b.checks.size());
  for (std::size_t i = 0; i < a.checks.size(); ++i) CHECK(a.checks[i].value == b.checks[i].value);
}

TEMPLATE_TEST_CASE("no samples or no reference heading fail the data checks plainly", "[quality]", float, double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  const QualityReport r = check_quality(right_calibration<S>(sensor), std::vector<Sample<S>>{});
  CHECK_FALSE(r.passed());
  CHECK(r.find("samples")->reason == QualityReason::too_few_samples);
  CHECK(r.find("heading_p95")->reason == QualityReason::too_few_samples);
  CHECK(r.find("intensity_diff")->message == "not evaluated: no valid calibration samples");
  CHECK(r.find("bias")->passed);  // parameter checks still run
  auto walk = make_walk<S>(sensor);
  for (auto& s : walk) s.has_reference_heading = false;
  const QualityReport r2 = check_quality(right_calibration<S>(sensor), walk);
  CHECK(r2.find("heading_mean_abs")->reason == QualityReason::no_reference_heading);
  CHECK(r2.find("horizontal_diff_rms")->reason == QualityReason::no_reference_heading);
  CHECK(r2.find("intensity_diff")->passed);
  CHECK(r2.find("vertical_diff_rms")->passed);
}

TEST_CASE("heading-error histogram: percentile resolution and bounds", "[quality]") {
  HeadingErrorHistogram h;
  CHECK(h.percentile(0.95) == 0.0);
  // 0.00°, 0.01°, ..., 9.99°: the true p95 is 9.49°; the bin upper edge is ≤ 0.02° above.
  for (int i = 0; i < 1000; ++i) h.add(i * 0.01);
  const double p95 = h.percentile(0.95);
  CHECK(p95 >= 9.49);
  CHECK(p95 <= 9.49 + 0.02 + 1e-9);
  CHECK(h.percentile(1.0) == Approx(9.99));  // clamped to the largest value
  CHECK(h.count() == 1000);
  HeadingErrorHistogram big;
  for (int i = 0; i < 100; ++i) big.add(i < 90 ? 1.0 : 45.3);
  CHECK(big.percentile(0.95) == Approx(45.3));  // clamped to the max inside the 1° bin
  CHECK(big.percentile(0.5) == Approx(1.02));
  big.add(std::numeric_limits<double>::quiet_NaN());
  CHECK(big.count() == 100);
}

TEST_CASE("external checks append and print like the built-in ones", "[quality]") {
  QualityReport r;
  r.add(make_external_check("heading_span", 41.0, 70.0, CheckBound::minimum, "deg", "heading_span_too_small",
                            "heading span 41° < 70°; turn through a wider range while calibrating"));
  r.add(make_external_check("tilt_span", 25.0, 10.0, CheckBound::minimum, "deg", "tilt_span_too_small", "ok"));
  r.add(make_external_check("nan", std::numeric_limits<double>::quiet_NaN(), 1.0, CheckBound::maximum, "", "x", ""));
  CHECK_FALSE(r.passed());
  CHECK(r.failed_count() == 2);
  CHECK(r.checks[0].reason == QualityReason::external);
  CHECK(std::string(r.checks[0].code()) == "heading_span_too_small");
  CHECK(std::string(r.checks[1].code()) == "ok");
  CHECK(r.checks[2].value == 0.0);
  CHECK_FALSE(r.checks[2].passed);
}

TEMPLATE_TEST_CASE("a stated reference heading sigma widens the heading limits in quadrature", "[quality]", float,
                   double) {
  using S = TestType;
  QualityLimits<S> l;
  l.max_heading_mean_deg = S(3);  // explicit limits (the defaults come from the error budget)
  l.max_heading_p95_deg = S(5);
  CHECK(effective_heading_mean_limit_deg(l) == Approx(3.0));
  CHECK(effective_heading_p95_limit_deg(l) == Approx(5.0));
  l.reference_heading_sigma_deg = S(0.5);  // a better reference does not tighten them
  CHECK(effective_heading_mean_limit_deg(l) == Approx(3.0));
  CHECK(effective_heading_p95_limit_deg(l) == Approx(5.0));
  l.reference_heading_sigma_deg = S(NAN);
  CHECK(effective_heading_p95_limit_deg(l) == Approx(5.0));
  l.reference_heading_sigma_deg = S(3);  // excess variance 9 − 1 = 8 deg²
  CHECK(effective_heading_mean_limit_deg(l) == Approx(std::sqrt(9.0 + 2.0 / 3.14159265358979 * 8.0)).epsilon(1e-6));
  CHECK(effective_heading_p95_limit_deg(l) == Approx(std::sqrt(25.0 + 1.96 * 1.96 * 8.0)).epsilon(1e-6));

  // Samples whose magnetometer heading is 3.5° off the reference everywhere:
  // over the nominal mean limit of 3°, under the widened 3.75°.
  const Vector3<S> F = calgary<S>();
  std::vector<Sample<S>> v;
  for (int k = 0; k < 100; ++k) {
    const double psi = 3.6 * k;
    Sample<S> s;
    s.q_nb = quaternion_from_euler(EulerAngles<S>{deg_to_rad(S(psi)), S(0), S(0)});
    const Quaternion<S> q_true = quaternion_from_euler(EulerAngles<S>{deg_to_rad(S(psi + 3.5)), S(0), S(0)});
    s.mag_raw_uT = q_true.conjugate() * F;
    s.field_ned_uT = F;
    s.has_reference_heading = true;
    v.push_back(s);
  }
  QualityAccumulator<S> acc(Calibration<S>::identity());
  for (const Sample<S>& s : v) acc.add(s);
  QualityLimits<S> given;
  given.max_heading_mean_deg = S(3);
  given.max_heading_p95_deg = S(5);
  const QualityReport nominal = evaluate_quality(acc, FitSummary<S>{}, given);
  REQUIRE(nominal.find("heading_mean_abs") != nullptr);
  CHECK_FALSE(nominal.find("heading_mean_abs")->passed);
  CHECK(nominal.find("heading_mean_abs")->limit == Approx(3.0));
  CHECK(nominal.find("heading_mean_abs")->message.find("widened") == std::string::npos);
  const QualityReport widened = evaluate_quality(acc, FitSummary<S>{}, l);
  INFO(widened.find("heading_mean_abs")->message);
  CHECK(widened.find("heading_mean_abs")->passed);
  CHECK(widened.find("heading_mean_abs")->limit == Approx(effective_heading_mean_limit_deg(l)));
  CHECK(widened.find("heading_mean_abs")->message ==
        "calibrated heading mean error 3.5° \xE2\x89\xA4 3.75406° (limits 3° and 5° widened for a reference heading "
        "sigma of 3°)");
  CHECK(widened.passed());
}

TEMPLATE_TEST_CASE("QualityAccumulator::merge of two halves equals one pass over both", "[quality][merge]", float,
                   double) {
  using S = TestType;
  const Sensor sensor = make_sensor();
  std::vector<Sample<S>> walk = make_walk<S>(sensor);
  walk[17].mag_raw_uT.x() = std::numeric_limits<S>::quiet_NaN();  // rejected: counted in either half
  walk[2500].has_reference_heading = false;
  // A second model field part-way (a moved device): the accumulator's model cache must follow it.
  for (std::size_t i = 2000; i < walk.size(); ++i) walk[i].field_ned_uT = (calgary<double>() * 1.01).cast<S>();
  Calibration<S> cal = right_calibration<S>(sensor);
  cal.bias_uT.x() += S(2);  // a visible heading error, so that the heading sums are not ~0
  QualityAccumulator<S> whole(cal), first(cal), second(cal);
  const std::size_t half = 1234;
  for (std::size_t i = 0; i < walk.size(); ++i) {
    whole.add(walk[i]);
    (i < half ? first : second).add(walk[i]);
  }
  first.merge(second);
  const QualityStats a = whole.stats(), b = first.stats();
  CHECK(b.samples == a.samples);
  CHECK(b.rejected == 1);
  CHECK(b.rejected == a.rejected);
  CHECK(b.heading_samples == a.heading_samples);
  CHECK(b.heading_samples == walk.size() - 2);
  // The histogram merges exactly; the sums only by their order.
  CHECK(b.heading_p95_deg == a.heading_p95_deg);
  CHECK(b.heading_max_abs_deg == a.heading_max_abs_deg);
  const double rel = 1e-12;
  CHECK(b.heading_mean_deg == Approx(a.heading_mean_deg).epsilon(rel));
  CHECK(b.heading_mean_abs_deg == Approx(a.heading_mean_abs_deg).epsilon(rel));
  CHECK(b.intensity_diff_uT == Approx(a.intensity_diff_uT).epsilon(rel));
  CHECK(b.inclination_diff_deg == Approx(a.inclination_diff_deg).epsilon(rel));
  CHECK(b.horizontal_diff_rms_uT == Approx(a.horizontal_diff_rms_uT).epsilon(rel));
  CHECK(b.vertical_diff_rms_uT == Approx(a.vertical_diff_rms_uT).epsilon(rel));
  CHECK(std::abs(a.heading_mean_deg) > 0.1);
  // The moved field changes the statistics (the cache is not stuck on the first field).
  QualityAccumulator<S> unmoved(cal);
  for (std::size_t i = 0; i < walk.size(); ++i) {
    Sample<S> s = walk[i];
    s.field_ned_uT = calgary<S>();
    unmoved.add(s);
  }
  CHECK(std::abs(unmoved.stats().intensity_diff_uT - a.intensity_diff_uT) > 0.1);
}

TEMPLATE_TEST_CASE("heading limits from the error budget: right passes at every site, 4 deg off fails", "[quality]",
                   float, double) {
  using S = TestType;
  // NED fields (µT): Calgary; Tromsø 69.6° N (H 10.9 µT, I 78°); the equator; the
  // South Atlantic anomaly (F 22 µT).
  const Vector3<double> sites[4] = {calgary<double>(), Vector3<double>(10.7, 1.8, 51.9),
                                    Vector3<double>(27.0, -1.0, -8.0), Vector3<double>(17.0, -5.0, -13.0)};
  const char* names[4] = {"Calgary", "Tromso", "equator", "South Atlantic"};
  const Sensor sensor = make_sensor();
  for (int k = 0; k < 4; ++k) {
    const std::vector<Sample<S>> walk = make_walk<S>(sensor, 7, sites[k]);
    const Calibration<S> right = right_calibration<S>(sensor);
    Calibration<S> off = right;
    off.soft_iron = (Eigen::AngleAxis<S>(deg_to_rad(S(4)), Vector3<S>::UnitZ()).toRotationMatrix() * right.soft_iron).eval();
    QualityAccumulator<S> a(right), b(off);
    for (const Sample<S>& s : walk) { a.add(s); b.add(s); }
    const QualityReport ra = evaluate_quality(a, good_fit<S>());
    const QualityReport rb = evaluate_quality(b, good_fit<S>());
    const HeadingBudget hb = heading_budget(a.stats(), QualityLimits<S>{});
    INFO(names[k] << ": per-sample sigma " << hb.per_sample_sigma_deg << ", mean limit " << hb.mean_limit_deg
                  << ", p95 limit " << hb.p95_limit_deg << "; right mean " << a.stats().heading_mean_abs_deg
                  << " p95 " << a.stats().heading_p95_deg << "; off mean " << b.stats().heading_mean_abs_deg);
    CHECK(ra.find("heading_mean_abs")->passed);
    CHECK(ra.find("heading_p95")->passed);
    CHECK_FALSE(rb.find("heading_mean_abs")->passed);
    // The field term is the dip-direction residual over H: large where H is small.
    if (k == 1) CHECK(hb.field_sigma_deg > 1.5);
    CHECK(ra.find("heading_mean_abs")->message.find("error budget") != std::string::npos);
  }
}

TEST_CASE("heading budget: the timing term from the yaw rate, the site bias from the local field", "[quality]") {
  using S = double;
  const Vector3<double> m = calgary<double>();
  // Level, turning at 100°/s, 50 Hz, 10 s; readings exact (no heading error).
  std::vector<Sample<S>> turn;
  for (int i = 0; i < 500; ++i) {
    Sample<S> s;
    s.time_s = i / 50.0;
    s.q_nb = Quaternion<S>(Eigen::AngleAxis<S>(deg_to_rad(100.0 * s.time_s), Vector3<S>::UnitZ()));
    s.field_ned_uT = m;
    s.mag_raw_uT = s.field_body_uT();
    turn.push_back(s);
  }
  QualityAccumulator<S> a(Calibration<S>::identity());
  for (const Sample<S>& s : turn) a.add(s);
  const QualityStats st = a.stats();
  CHECK(st.yaw_rate_rms_deg_s == Approx(100.0).epsilon(1e-6));
  QualityLimits<S> l;
  CHECK(heading_budget(st, l).timing_sigma_deg == 0.0);  // no time error stated
  l.timing_error_s = 0.03;
  const HeadingBudget hb = heading_budget(st, l);
  CHECK(hb.timing_sigma_deg == Approx(3.0).epsilon(1e-6));  // 30 ms × 100°/s
  CHECK(hb.per_sample_sigma_deg == Approx(std::hypot(1.0, 3.0)).epsilon(1e-3));
  CHECK(hb.site_bias_deg == 0.0);

  // A gap longer than max_rate_gap_s gives no rate: samples 1 s apart.
  QualityAccumulator<S> sparse(Calibration<S>::identity());
  for (std::size_t i = 0; i < turn.size(); i += 50) sparse.add(turn[i]);
  CHECK(sparse.stats().yaw_rate_rms_deg_s == 0.0);

  // A local field 0.3 µT east of the model turns north by ≈ 1°: the site bias, in the limits.
  const Vector3<S> east(0, 0.3, 0);
  QualityAccumulator<S> site(Calibration<S>::identity(), east);
  for (const Sample<S>& s : turn) site.add(s);
  const double shift = rad_to_deg(std::atan2(m.y() + 0.3, m.x()) - std::atan2(m.y(), m.x()));
  REQUIRE(std::abs(shift) < 1.96);
  CHECK(site.stats().local_declination_shift_deg == Approx(shift).epsilon(1e-9));
  const HeadingBudget with = heading_budget(site.stats(), QualityLimits<S>{});
  const HeadingBudget without = heading_budget(st, QualityLimits<S>{});
  CHECK(with.site_bias_deg == Approx(shift));
  CHECK(with.p95_limit_deg == Approx(without.p95_limit_deg + std::abs(shift)));
  CHECK(with.mean_limit_deg > without.mean_limit_deg);
  CHECK(with.rms_deg() == Approx(std::hypot(with.per_sample_sigma_deg, shift)));
  // Beyond the reference's 95 % bound (1.96 × its σ) the turn is not allowed: a structure, not the reference.
  const Vector3<S> structure(0, 6, 0);  // the readings carry it, the fit found it
  QualityAccumulator<S> steel(Calibration<S>::identity(), structure);
  for (Sample<S> s : turn) {
    s.mag_raw_uT = s.q_nb.conjugate() * (m + structure);
    steel.add(s);
  }
  CHECK(std::abs(steel.stats().local_declination_shift_deg) > 15.0);
  CHECK(heading_budget(steel.stats(), QualityLimits<S>{}).site_bias_deg == Approx(1.96));
  QualityLimits<S> loose_ref;
  loose_ref.reference_heading_sigma_deg = 3;
  CHECK(heading_budget(steel.stats(), loose_ref).site_bias_deg == Approx(5.88));
  CHECK_FALSE(evaluate_quality(steel, good_fit<S>()).find("heading_mean_abs")->passed);
  // The failure message names both terms.
  QualityLimits<S> tight;
  tight.timing_error_s = 0.03;
  tight.calibration_heading_error_deg = 0;
  Calibration<S> off = Calibration<S>::identity();
  off.soft_iron = Eigen::AngleAxis<S>(deg_to_rad(S(20)), Vector3<S>::UnitZ()).toRotationMatrix();
  QualityAccumulator<S> bad(off, east);
  for (const Sample<S>& s : turn) bad.add(s);
  const QualityReport r = evaluate_quality(bad, good_fit<S>(), tight);
  REQUIRE_FALSE(r.find("heading_mean_abs")->passed);
  CHECK(r.find("heading_mean_abs")->message.find("timing 3.00°") != std::string::npos);
  CHECK(r.find("heading_mean_abs")->message.find("site bias") != std::string::npos);
}

TEST_CASE("folded normal mean", "[quality]") {
  CHECK(folded_normal_mean(0.0, 2.0) == Approx(2.0 * std::sqrt(2.0 / pi<double>())));
  CHECK(folded_normal_mean(-3.0, 1.0) == Approx(folded_normal_mean(3.0, 1.0)));
  CHECK(folded_normal_mean(10.0, 0.1) == Approx(10.0));
  CHECK(folded_normal_mean(1.5, 0.0) == 1.5);
  CHECK(folded_normal_mean(1.0, 1.0) == Approx(1.1666).epsilon(1e-4));  // σ√(2/π)e^{-1/2} + μ·erf(1/√2)
}

TEST_CASE("heading budget: the field term sees attitude errors, not intensity errors", "[quality]") {
  // The dip-direction residual (⟂ the local field, in its meridian plane) is the
  // budget's field term: an intensity error never turns the heading and must not
  // count; an attitude error about east (× F) counts as the same error about down
  // (× H) or north (× the vertical field) would in the heading-turning component.
  using S = double;
  const Vector3<double> m = calgary<double>();
  const double F = m.norm(), H = std::hypot(m.x(), m.y());
  const Vector3<double> east = Vector3<double>(-m.y(), m.x(), 0).normalized();  // ⟂ the magnetic meridian
  QualityAccumulator<S> intensity(Calibration<S>::identity()), attitude(Calibration<S>::identity());
  double sum_sq_rad = 0;
  const int n = 1000;
  for (int i = 0; i < n; ++i) {
    Sample<S> s;
    s.time_s = i / 50.0;
    s.q_nb = Quaternion<S>(Eigen::AngleAxis<S>(deg_to_rad(0.36 * i), Vector3<S>::UnitZ()));
    s.field_ned_uT = m;
    Sample<S> a = s;
    s.mag_raw_uT = s.q_nb.conjugate() * (m * (1.0 + 0.05 * std::sin(0.1 * i)));  // ± 5 % intensity
    intensity.add(s);
    const double delta = deg_to_rad(1.0) * std::sin(0.37 * i);  // ± 1° about the meridian's normal
    sum_sq_rad += delta * delta;
    a.mag_raw_uT = a.q_nb.conjugate() * (Eigen::AngleAxis<double>(delta, east) * m);
    attitude.add(a);
  }
  const QualityStats si = intensity.stats(), sa = attitude.stats();
  CHECK(si.dip_residual_sigma_uT < 1e-9);
  CHECK(heading_budget(si, QualityLimits<S>{}).field_sigma_deg < 1e-6);
  CHECK(si.heading_mean_abs_deg < 1e-6);  // the intensity error does not turn the heading
  const double rms_rad = std::sqrt(sum_sq_rad / n);
  CHECK(sa.dip_residual_sigma_uT == Approx(F * rms_rad).epsilon(0.01));
  CHECK(heading_budget(sa, QualityLimits<S>{}).field_sigma_deg == Approx(rad_to_deg(F * rms_rad / H)).epsilon(0.01));
}
