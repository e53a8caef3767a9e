#include "magcal/frames.hpp"
#include "test_support.hpp"

#include <random>

using namespace magcal;
using magcal::test::tol;

TEMPLATE_TEST_CASE("rotation_ned_to_body is paper eq. 3 and equals the AngleAxis composition",
                   "[frames]", float, double) {
  using S = TestType;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> h(-180, 360), p(-89.9, 89.9), r(-180, 180);
  for (int i = 0; i < 200; ++i) {
    const S hd = deg_to_rad(S(h(rng))), pd = deg_to_rad(S(p(rng))), rd = deg_to_rad(S(r(rng)));
    using AA = Eigen::AngleAxis<S>;
    const Matrix3<S> R_nb = (AA(hd, Vector3<S>::UnitZ()) * AA(pd, Vector3<S>::UnitY()) *
                             AA(rd, Vector3<S>::UnitX())).toRotationMatrix();
    const Matrix3<S> R_bn = rotation_ned_to_body(hd, pd, rd);
    CHECK((R_bn - R_nb.transpose()).cwiseAbs().maxCoeff() < 10 * tol<S>());
    CHECK((R_bn * R_bn.transpose() - Matrix3<S>::Identity()).cwiseAbs().maxCoeff() < 10 * tol<S>());
    CHECK(std::abs(R_bn.determinant() - S(1)) < 10 * tol<S>());
    // Quaternion path gives the same matrix.
    const Quaternion<S> q = quaternion_from_euler(EulerAngles<S>{hd, pd, rd});
    CHECK((rotation_ned_to_body(q) - R_bn).cwiseAbs().maxCoeff() < 10 * tol<S>());
  }
}

TEST_CASE("worked example of frames.hpp: level, pointing east", "[frames]") {
  const Vector3<double> h_ned(20, 0, 45);
  const Vector3<double> h_b = rotation_ned_to_body(deg_to_rad(90.0), 0.0, 0.0) * h_ned;
  CHECK(h_b.x() == Approx(0).margin(1e-12));
  CHECK(h_b.y() == Approx(-20));
  CHECK(h_b.z() == Approx(45));
  // Pitch up 30°: the nose-up body x points partly against down, so h_x = 20·cos30° − 45·sin30°.
  const Vector3<double> h_p = rotation_ned_to_body(0.0, deg_to_rad(30.0), 0.0) * h_ned;
  CHECK(h_p.x() == Approx(20 * std::cos(M_PI / 6) - 45 * std::sin(M_PI / 6)));
  // Roll right 30°: body y tilts down, picking up +sin(30°)·45 of the down component.
  const Vector3<double> h_r = rotation_ned_to_body(0.0, 0.0, deg_to_rad(30.0)) * h_ned;
  CHECK(h_r.y() == Approx(45 * std::sin(M_PI / 6)));
}

TEMPLATE_TEST_CASE("Euler <-> quaternion <-> matrix round trips", "[frames]", float, double) {
  using S = TestType;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> h(-179.9, 179.9), p(-89, 89), r(-179.9, 179.9);
  for (int i = 0; i < 200; ++i) {
    const EulerAngles<S> e{deg_to_rad(S(h(rng))), deg_to_rad(S(p(rng))), deg_to_rad(S(r(rng)))};
    const Quaternion<S> q = quaternion_from_euler(e);
    const EulerAngles<S> back = euler_from_quaternion(q);
    const S t = std::is_same<S, float>::value ? S(2e-3) : S(1e-9);
    CHECK(std::abs(wrap_pi(back.heading_rad - e.heading_rad)) < t);
    CHECK(std::abs(back.pitch_rad - e.pitch_rad) < t);
    CHECK(std::abs(wrap_pi(back.roll_rad - e.roll_rad)) < t);
  }
}

TEST_CASE("Euler extraction at the pitch singularity reproduces the rotation", "[frames]") {
  for (double pitch_deg : {90.0, -90.0}) {
    for (double yaw : {-150.0, 0.0, 40.0}) {
      for (double roll : {-30.0, 0.0, 75.0}) {
        const EulerAngles<double> e{deg_to_rad(yaw), deg_to_rad(pitch_deg), deg_to_rad(roll)};
        const Quaternion<double> q = quaternion_from_euler(e);
        const EulerAngles<double> back = euler_from_quaternion(q);
        CHECK(std::isfinite(back.heading_rad));
        CHECK(back.roll_rad == 0.0);
        const Matrix3<double> R1 = rotation_ned_to_body(back);
        CHECK((R1 - rotation_ned_to_body(q)).cwiseAbs().maxCoeff() < 1e-7);
      }
    }
  }
}

TEMPLATE_TEST_CASE("angle wrapping", "[frames]", float, double) {
  using S = TestType;
  CHECK(wrap_180_deg(S(180)) == S(180));
  CHECK(wrap_180_deg(S(-180)) == S(180));
  CHECK(wrap_180_deg(S(190)) == Approx(-170));
  CHECK(wrap_180_deg(S(-190)) == Approx(170));
  CHECK(wrap_180_deg(S(720 + 10)) == Approx(10));
  CHECK(wrap_360_deg(S(-10)) == Approx(350));
  CHECK(wrap_360_deg(S(360)) == S(0));
  CHECK(wrap_360_deg(S(725)) == Approx(5));
  CHECK(wrap_pi(pi<S>()) == pi<S>());
  CHECK(wrap_pi(-pi<S>()) == pi<S>());
  CHECK(wrap_two_pi(S(-0.5)) == Approx(2 * pi<S>() - S(0.5)));
  // Tiny negative angles must not wrap to exactly 2π.
  CHECK(wrap_two_pi(-std::numeric_limits<S>::denorm_min()) < 2 * pi<S>());
}
