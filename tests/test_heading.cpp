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
