#include "magcal/heading.hpp"
#include "test_support.hpp"

#include <random>

using namespace magcal;

// Independent construction: body field from NED by AngleAxis composition.
template <class S>
static Vector3<S> body_field(const Vector3<S>& ned, S h, S p, S r) {
  using AA = Eigen::AngleAxis<S>;
  const Matrix3<S> R_nb = (AA(h, Vector3<S>::UnitZ()) * AA(p, Vector3<S>::UnitY()) *
                           AA(r, Vector3<S>::UnitX())).toRotationMatrix();
  return R_nb.transpose() * ned;
}

TEMPLATE_TEST_CASE("tilt-compensated heading recovers the true heading", "[heading]", float, double) {
  using S = TestType;
  const S D = deg_to_rad(S(4.36));
  // Field with declination D: horizontal part points D east of true north.
  const S H = S(18.7), Z = S(46.2);
  const Vector3<S> ned(H * std::cos(D), H * std::sin(D), Z);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> h(0, 360), p(-80, 80), r(-180, 180);
  const S t = std::is_same<S, float>::value ? S(1e-4) : S(1e-10);
  for (int i = 0; i < 300; ++i) {
    const S hd = deg_to_rad(S(h(rng))), pd = deg_to_rad(S(p(rng))), rd = deg_to_rad(S(r(rng)));
    const Vector3<S> b = body_field(ned, hd, pd, rd);
    const S psi = heading_from_field(b, pd, rd, D);
    CHECK(std::abs(wrap_pi(psi - hd)) < t);
    const Quaternion<S> q = quaternion_from_euler(EulerAngles<S>{hd, pd, rd});
    CHECK(std::abs(wrap_pi(heading_from_field(b, q, D) - hd)) < t);
    CHECK(std::abs(heading_error(b, q, D)) < t);
    CHECK(psi >= S(0));
    CHECK(psi < 2 * pi<S>());
  }
}

TEST_CASE("paper eq. 1 for a level device: psi = -atan(hy/hx) + D", "[heading]") {
  for (double hx : {10.0, 3.0}) {
    for (double hy : {-5.0, 0.5, 4.0}) {
      const double psi = heading_from_field(Vector3<double>(hx, hy, 40.0), 0.0, 0.0, 0.1);
      CHECK(wrap_pi(psi - (-std::atan(hy / hx) + 0.1)) == Approx(0).margin(1e-12));
    }
  }
}

TEST_CASE("heading_error measures a heading offset, also near pitch 90°", "[heading]") {
  const double D = deg_to_rad(-12.0);
  const Vector3<double> ned(15 * std::cos(D), 15 * std::sin(D), 50);
  for (double pitch_deg : {0.0, 60.0, 89.0, 89.99, 90.0, -90.0}) {
    for (double offset_deg : {-170.0, -3.0, 0.0, 5.0, 179.0}) {
      const double hd = deg_to_rad(37.0), pd = deg_to_rad(pitch_deg), rd = deg_to_rad(20.0);
      // The true device heading is hd + offset; the reference attitude says hd.
      const Vector3<double> b = body_field(ned, hd + deg_to_rad(offset_deg), pd, rd);
      const Quaternion<double> q_ref = quaternion_from_euler(EulerAngles<double>{hd, pd, rd});
      CHECK(rad_to_deg(heading_error(b, q_ref, D)) == Approx(offset_deg).margin(1e-7));
    }
  }
}

TEST_CASE("heading wraps across north and never returns NaN", "[heading]") {
  const Vector3<double> ned(20, 0, 45);
  const double a = heading_from_field(body_field<double>(ned, deg_to_rad(359.5), 0, 0), 0.0, 0.0, 0.0);
  CHECK(rad_to_deg(a) == Approx(359.5));
  const double b = heading_from_field(body_field<double>(ned, deg_to_rad(0.5), 0, 0), 0.0, 0.0, 0.0);
  CHECK(rad_to_deg(b) == Approx(0.5));
  // A purely vertical field has no heading: defined result, not NaN.
  CHECK(std::isfinite(heading_from_field(Vector3<double>(0, 0, 50), 0.0, 0.0, 0.2)));
  CHECK(heading_error(Vector3<double>(0, 0, 50), Quaternion<double>::Identity(), 0.2) == 0.0);
  CHECK(rad_to_deg(declination_of(Vector3<double>(1, 1, 0))) == Approx(45));
  CHECK(rad_to_deg(inclination_of(Vector3<double>(1, 0, 1))) == Approx(45));
}

TEMPLATE_TEST_CASE("compare_heading: reference, raw and calibrated headings and their errors", "[heading]", float,
                   double) {
  using S = TestType;
  const Vector3<S> ned(S(15.8), S(3.76), S(52.7));  // µT, declination atan2(E, N) = 13.36°
  const S D_field = declination_of(ned);
  // float: the rotations and atan2 lose ~1e-6 rad near 90° pitch; double far less.
  const S tol_deg = std::is_same<S, float>::value ? S(2e-3) : S(1e-8);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> h(0, 360), p(-85, 85), r(-180, 180), off(-179, 179);
  for (int i = 0; i < 200; ++i) {
    const S hd = deg_to_rad(S(h(rng))), pd = deg_to_rad(S(p(rng))), rd = deg_to_rad(S(r(rng)));
    const S cal_off = deg_to_rad(S(off(rng))), raw_off = deg_to_rad(S(off(rng)));
    // The calibrated field says the device points cal_off further clockwise, the raw one raw_off.
    const Vector3<S> cal = body_field(ned, hd + cal_off, pd, rd);
    const Vector3<S> raw = body_field(ned, hd + raw_off, pd, rd);
    const Quaternion<S> q = quaternion_from_euler(EulerAngles<S>{hd, pd, rd});
    const HeadingComparison<S> c = compare_heading(cal, raw, q, D_field);
    CHECK(rad_to_deg(wrap_pi(c.reference_rad - hd)) == Approx(0).margin(tol_deg));
    CHECK(rad_to_deg(c.calibrated_error_rad - cal_off) == Approx(0).margin(tol_deg));
    CHECK(rad_to_deg(c.raw_error_rad - raw_off) == Approx(0).margin(tol_deg));
    CHECK(rad_to_deg(wrap_pi(c.calibrated_rad - (hd + cal_off))) == Approx(0).margin(tol_deg));
    CHECK(rad_to_deg(wrap_pi(c.raw_rad - (hd + raw_off))) == Approx(0).margin(tol_deg));
    for (S a : {c.reference_rad, c.raw_rad, c.calibrated_rad}) {
      CHECK(a >= S(0));
      CHECK(a < 2 * pi<S>());
    }
    for (S e : {c.raw_error_rad, c.calibrated_error_rad}) {
      CHECK(e > -pi<S>());
      CHECK(e <= pi<S>());
    }
    // The same numbers as the single-field functions, to the last bit.
    CHECK(c.calibrated_error_rad == heading_error(cal, q, D_field));
    CHECK(c.raw_error_rad == heading_error(raw, q, D_field));
    CHECK(c.calibrated_rad == heading_from_field(cal, q, D_field));
    // A non-normalised quaternion is the same attitude.
    const Quaternion<S> q2(q.coeffs() * S(3));
    const HeadingComparison<S> c2 = compare_heading(cal, raw, q2, D_field);
    CHECK(rad_to_deg(wrap_pi(c2.calibrated_rad - c.calibrated_rad)) == Approx(0).margin(tol_deg));
  }
}

TEST_CASE("compare_heading: tilt-only rows still give the magnetometer headings", "[heading]") {
  // Without a reference heading q_nb's heading is arbitrary: raw and calibrated headings must not depend on it.
  const Vector3<double> ned(18.0, -4.0, 45.0);
  const double D = declination_of(ned);
  const double true_h = deg_to_rad(250.0), pd = deg_to_rad(30.0), rd = deg_to_rad(-40.0);
  const Vector3<double> b = body_field(ned, true_h, pd, rd);
  for (double wrong_deg : {0.0, 90.0, 181.0, 359.0}) {
    const Quaternion<double> q = quaternion_from_euler(EulerAngles<double>{deg_to_rad(wrong_deg), pd, rd});
    const HeadingComparison<double> c = compare_heading(b, b, q, D);
    CHECK(rad_to_deg(c.calibrated_rad) == Approx(250.0).margin(1e-9));
    CHECK(rad_to_deg(c.raw_rad) == Approx(250.0).margin(1e-9));
    CHECK(rad_to_deg(heading_from_field(b, pd, rd, D)) == Approx(250.0).margin(1e-9));
  }
  // Across north: reference 359.5°, magnetometer 0.5° is an error of +1°, not −359°.
  const Quaternion<double> qn = quaternion_from_euler(EulerAngles<double>{deg_to_rad(359.5), 0.0, 0.0});
  const Vector3<double> bn = body_field(ned, deg_to_rad(0.5), 0.0, 0.0);
  const HeadingComparison<double> cn = compare_heading(bn, bn, qn, D);
  CHECK(rad_to_deg(cn.reference_rad) == Approx(359.5));
  CHECK(rad_to_deg(cn.calibrated_rad) == Approx(0.5));
  CHECK(rad_to_deg(cn.calibrated_error_rad) == Approx(1.0));
  // No horizontal part in NED: error 0, headings finite.
  const HeadingComparison<double> cv =
      compare_heading(Vector3<double>(0, 0, 50), Vector3<double>(0, 0, 50), Quaternion<double>::Identity(), 0.2);
  CHECK(cv.calibrated_error_rad == 0.0);
  CHECK(std::isfinite(cv.calibrated_rad));
}
