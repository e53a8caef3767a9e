#include "magcal/coverage.hpp"
#include "test_support.hpp"

#include <random>

using namespace magcal;

namespace {
template <class S> Quaternion<S> att(double h, double p, double r) {
  return quaternion_from_euler(EulerAngles<S>{deg_to_rad(S(h)), deg_to_rad(S(p)), deg_to_rad(S(r))});
}
}  // namespace

TEMPLATE_TEST_CASE("circular heading span wraps through north", "[coverage]", float, double) {
  using S = TestType;
  CoverageAccumulator<S> c;
  for (double h = 350; h <= 370.01; h += 0.5) c.add(att<S>(h, 0, 0));
  CHECK(std::abs(c.heading_span_deg() - S(20)) <= S(1.0));
  CoverageAccumulator<S> d;  // the same span not through north
  for (double h = 100; h <= 120.01; h += 0.5) d.add(att<S>(h, 0, 0));
  CHECK(std::abs(d.heading_span_deg() - S(20)) <= S(1.0));
  CoverageAccumulator<S> one;
  one.add(att<S>(42, 0, 0));
  CHECK(one.heading_span_deg() == S(0));
  CoverageAccumulator<S> full;
  for (double h = 0; h < 360; h += 1) full.add(att<S>(h, 0, 0));
  CHECK(full.heading_span_deg() >= S(358));
  CHECK(CoverageAccumulator<S>().heading_span_deg() == S(0));
}

TEMPLATE_TEST_CASE("roll span is circular, pitch span linear", "[coverage]", float, double) {
  using S = TestType;
  CoverageAccumulator<S> c;
  // Upside-down device rocking through roll ±180°: 170° .. 190° is a 20° span.
  for (double r = 170; r <= 190.01; r += 0.5) c.add(att<S>(0, 0, r));
  CHECK(std::abs(c.roll_span_deg() - S(20)) <= S(1.0));
  for (double p = -12; p <= 9.01; p += 0.5) c.add(att<S>(0, p, 180));
  CHECK(std::abs(c.pitch_span_deg() - S(21)) < S(0.01));
}

TEMPLATE_TEST_CASE("coverage report names each failed criterion and by how much", "[coverage]", float, double) {
  using S = TestType;
  CoverageAccumulator<S> c;
  for (int i = 0; i < 100; ++i) c.add(att<S>(10.5 + 0.404 * i, 5 * std::sin(i * 0.3), 25 * std::sin(i * 0.2)));
  const CoverageReport<S> r = c.report(CoverageThresholds<S>());
  CHECK(r.status == Status::insufficient_coverage);
  CHECK_FALSE(r.heading_ok);
  CHECK_FALSE(r.pitch_ok);
  CHECK(r.roll_ok);
  CHECK(r.samples_ok);
  CHECK(r.reason.find("heading span 40° < 70° required") != std::string::npos);
  CHECK(r.reason.find("pitch span 10° < 20° required") != std::string::npos);
  CHECK(r.reason.find("roll") == std::string::npos);
  CoverageThresholds<S> loose;
  loose.min_heading_span_deg = 30;
  loose.min_pitch_span_deg = 5;
  CHECK(c.report(loose).ok());
  CHECK(c.report(loose).reason.empty());
  loose.min_samples = 1000;
  CHECK(c.report(loose).status == Status::too_few_samples);
}

TEMPLATE_TEST_CASE("coverage survives pitch ±90° and garbage quaternions", "[coverage]", float, double) {
  using S = TestType;
  CoverageAccumulator<S> c;
  c.add(att<S>(30, 90, 0));
  c.add(att<S>(30, -90, 10));
  c.add(Quaternion<S>(std::numeric_limits<S>::quiet_NaN(), 0, 0, 0));
  CHECK(std::isfinite(c.pitch_span_deg()));
  CHECK(std::abs(c.pitch_span_deg() - S(180)) < S(0.1));
  CHECK(c.samples() == 2);
}

TEMPLATE_TEST_CASE("heading gradient matches finite differences of heading_error", "[coverage]", float, double) {
  using S = TestType;
  Calibration<S> cal;
  cal.soft_iron << S(1.05), S(0.02), S(-0.01), S(0.01), S(0.95), S(0.03), S(-0.02), S(0.01), S(1.1);
  cal.bias = Vector3<S>(S(20), S(-35), S(12));
  const Vector3<S> F(S(15.8), S(3.8), S(52.6));
  const Quaternion<S> q = att<S>(123, 8, -6);
  const Eigen::Matrix<S, 12, 1> g = heading_gradient(cal, q, F);
  const double hstep = std::is_same<S, float>::value ? 1e-2 : 1e-6;
  for (int k = 0; k < 12; ++k) {
    Calibration<double> cp = cal.template cast<double>(), cm = cp;
    const double step = k < 9 ? hstep * 1e-2 : hstep;
    if (k < 9) { cp.soft_iron(k / 3, k % 3) += step; cm.soft_iron(k / 3, k % 3) -= step; }
    else { cp.bias(k - 9) += step; cm.bias(k - 9) -= step; }
    const Calibration<double> truth = cal.template cast<double>();
    const Quaternion<double> qd = q.template cast<double>();
    const Vector3<double> Fd = F.template cast<double>();
    const double fd = (heading_difference(cp, truth, qd, Fd) - heading_difference(cm, truth, qd, Fd)) / (2 * step);
    CHECK(std::abs(fd - double(g(k))) < (std::is_same<S, float>::value ? 1e-3 : 1e-7) * (1 + std::abs(fd)));
  }
  // Identity covariance on bias only → σ of heading from bias noise.
  CalibrationCovariance<S> cov = CalibrationCovariance<S>::Zero();
  cov.template bottomRightCorner<3, 3>().setIdentity();
  const S sig = predicted_heading_sigma_deg(cal, cov, F);
  CHECK(sig > S(0));
  CHECK(std::isfinite(sig));
}
