#include "magcal/coverage.hpp"
#include "test_support.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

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
  cal.bias_uT = Vector3<S>(S(20), S(-35), S(12));
  const Vector3<S> F(S(15.8), S(3.8), S(52.6));
  const Quaternion<S> q = att<S>(123, 8, -6);
  const Eigen::Matrix<S, 12, 1> g = heading_gradient(cal, q, F);
  const double hstep = std::is_same<S, float>::value ? 1e-2 : 1e-6;
  for (int k = 0; k < 12; ++k) {
    Calibration<double> cp = cal.template cast<double>(), cm = cp;
    const double step = k < 9 ? hstep * 1e-2 : hstep;
    if (k < 9) { cp.soft_iron(k / 3, k % 3) += step; cm.soft_iron(k / 3, k % 3) -= step; }
    else { cp.bias_uT(k - 9) += step; cm.bias_uT(k - 9) -= step; }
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

namespace {
// The straightforward coverage algorithm: Euler angles of every attitude, then
// the bins. CoverageAccumulator::add skips the angles where they cannot change
// anything and must give exactly the same spans and pitch range.
template <class S> struct PlainCoverage {
  std::array<std::uint8_t, 360> heading{}, roll{};
  S pmin{0}, pmax{0};
  long n{0};
  static std::size_t bin(S deg) {
    const std::size_t b = static_cast<std::size_t>(wrap_360_deg(deg));
    return b >= 360 ? 359 : b;
  }
  void add(const Quaternion<S>& q, bool has_heading) {
    const EulerAngles<S> e = euler_from_quaternion(q);
    if (!std::isfinite(e.heading_rad) || !std::isfinite(e.pitch_rad) || !std::isfinite(e.roll_rad)) return;
    const S p = rad_to_deg(e.pitch_rad);
    if (n == 0) pmin = pmax = p;
    pmin = std::min(pmin, p);
    pmax = std::max(pmax, p);
    ++n;
    if (std::abs(p) > S(85)) return;
    if (has_heading) heading[bin(rad_to_deg(e.heading_rad))] = 1;
    roll[bin(rad_to_deg(e.roll_rad))] = 1;
  }
};

// Attitudes that stress the skipping: a slow, smooth walk (most samples skip),
// interleaved with angles on or within a few ulps of bin edges, pitch at ±85°
// and ±90°, upside-down rolls, unnormalised, zero and NaN quaternions.
template <class S> std::vector<std::pair<Quaternion<S>, bool>> awkward_attitudes() {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> edge(0, 359), kind(0, 9);
  std::vector<std::pair<Quaternion<S>, bool>> out;
  const auto near = [&](double deg) {
    const int k = static_cast<int>(std::lround(u(rng) * 3));  // −3 … 3 ulps of the edge
    S v = S(deg);
    for (int i = 0; i < std::abs(k); ++i) v = std::nextafter(v, k > 0 ? S(1e9) : S(-1e9));
    return double(v);
  };
  for (int i = 0; i < 40000; ++i) {
    const double t = i * 0.01;
    double h = 200 * std::sin(t / 40) + 30 * std::sin(t * 1.7);
    double p = 40 * std::sin(t / 3.1) * std::sin(t / 17);
    double r = 179 * std::sin(t / 2.3);
    switch (kind(rng)) {
      case 0: h = near(edge(rng) - 180); break;
      case 1: r = near(edge(rng) - 180); break;
      case 2: p = near(u(rng) > 0 ? 85 : -85); break;
      case 3: p = near(u(rng) > 0 ? 90 : -90); break;
      default: break;
    }
    Quaternion<S> q = att<S>(h, p, r);
    if (i % 997 == 0) q.coeffs() *= S(3);                                    // not normalised
    if (i % 1999 == 0) q.coeffs().setZero();                                 // zero
    if (i % 2003 == 0) q.coeffs()(1) = std::numeric_limits<S>::quiet_NaN();  // NaN
    out.emplace_back(q, i % 7 != 0);
  }
  return out;
}
}  // namespace

TEMPLATE_TEST_CASE("coverage skips no angle that matters: identical to binning every attitude", "[coverage]", float,
                   double) {
  using S = TestType;
  CoverageAccumulator<S> fast;
  PlainCoverage<S> plain;
  const CoverageThresholds<S> t;
  long mismatches = 0, checked = 0;
  for (const auto& [q, has_heading] : awkward_attitudes<S>()) {
    fast.add(q, has_heading);
    plain.add(q, has_heading);
    const CoverageReport<S> r = fast.report(t);
    const bool same = r.n_samples == plain.n && r.pitch_min_deg == (plain.n ? plain.pmin : S(0)) &&
                      r.pitch_max_deg == (plain.n ? plain.pmax : S(0)) &&
                      r.heading_span_deg == detail::circular_span_deg<S>(plain.heading) &&
                      r.roll_span_deg == detail::circular_span_deg<S>(plain.roll);
    if (!same) ++mismatches;
    ++checked;
  }
  CHECK(checked == 40000);
  CHECK(mismatches == 0);
  // The walk covers the circle only in parts, so the spans are not trivially 0 or 359.
  CHECK(fast.roll_span_deg() > S(300));
  CHECK(fast.heading_span_deg() > S(300));
}

TEMPLATE_TEST_CASE("coverage: an angle just below a bin edge lands in the lower bin", "[coverage]", float, double) {
  using S = TestType;
  // Heading 10.5° fills bin 10; then a heading a few ulps below 10° must fill bin 9
  // (a 1° span), not be taken for the previous bin.
  CoverageAccumulator<S> c;
  c.add(att<S>(10.5, 0, 0));
  c.add(att<S>(double(std::nextafter(S(10), S(0))), 0, 0));
  PlainCoverage<S> plain;
  plain.add(att<S>(10.5, 0, 0), true);
  plain.add(att<S>(double(std::nextafter(S(10), S(0))), 0, 0), true);
  CHECK(c.heading_span_deg() == detail::circular_span_deg<S>(plain.heading));
  // Pitch exactly at the ±85° limit and just beyond it.
  CoverageAccumulator<S> d;
  PlainCoverage<S> dp;
  for (double p : {0.0, 84.0, 85.0, -85.0, 85.0000001, 30.0, -84.9999999}) {
    d.add(att<S>(45, p, 45));
    dp.add(att<S>(45, p, 45), true);
    CHECK(d.report(CoverageThresholds<S>()).pitch_max_deg == dp.pmax);
    CHECK(d.report(CoverageThresholds<S>()).pitch_min_deg == dp.pmin);
    CHECK(d.roll_span_deg() == detail::circular_span_deg<S>(dp.roll));
  }
  // Beyond ±85° inside a pitch range already seen: still not binned.
  CoverageAccumulator<S> e;
  for (double p : {-89.0, 89.0}) e.add(att<S>(0, p, 0));
  e.add(att<S>(120, 87, 60));
  e.add(att<S>(200, -86, -100));
  CHECK(e.heading_span_deg() == S(0));
  CHECK(e.roll_span_deg() == S(0));
  CHECK(e.pitch_span_deg() > S(177));
}
