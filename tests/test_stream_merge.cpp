// The stream-merge math: stream_merge.hpp (brackets, position interpolation, interval
// stats), frames.hpp (slerp, ENU→NED), axis_map.hpp (axis maps, sensor→body attitude)
// and date.hpp (Unix time → decimal year).
#include "test_support.hpp"

#include <magcal/axis_map.hpp>
#include <magcal/date.hpp>
#include <magcal/stream_merge.hpp>

#include <cmath>
#include <string>
#include <vector>

using namespace magcal;
using magcal::test::tol;

namespace {
template <class S> S angle_between(const Quaternion<S>& a, const Quaternion<S>& b) {
  return a.angularDistance(b);
}
}  // namespace

TEMPLATE_TEST_CASE("slerp follows the arc at a constant rate", "[stream_merge][slerp]", float, double) {
  using S = TestType;
  using AA = Eigen::AngleAxis<S>;
  const Vector3<S> axis = Vector3<S>(S(0.2), S(-0.5), S(1)).normalized();
  const Quaternion<S> a(AA(deg_to_rad(S(30)), Vector3<S>::UnitZ()) * AA(deg_to_rad(S(10)), Vector3<S>::UnitY()));
  const S total = deg_to_rad(S(140));
  const Quaternion<S> b = a * Quaternion<S>(AA(total, axis));
  for (S t : {S(0), S(0.1), S(0.25), S(0.5), S(0.9), S(1)}) {
    const Quaternion<S> expected = a * Quaternion<S>(AA(t * total, axis));
    const Quaternion<S> q = slerp(a, b, t);
    INFO("t = " << t);
    CHECK(std::abs(q.norm() - S(1)) < S(10) * tol<S>());
    CHECK(angle_between(q, expected) < S(10) * tol<S>() + (std::is_same<S, float>::value ? S(1e-3) : S(0)));
    // q and −q are one rotation: slerp takes the short way for a negated endpoint
    Quaternion<S> nb = b;
    nb.coeffs() = -nb.coeffs();
    CHECK(angle_between(slerp(a, nb, t), expected) < S(10) * tol<S>() + (std::is_same<S, float>::value ? S(1e-3) : S(0)));
  }
  // endpoints exactly (up to rounding), and the midpoint is equidistant
  CHECK(angle_between(slerp(a, b, S(0)), a) < S(10) * tol<S>());
  const Quaternion<S> m = slerp(a, b, S(0.5));
  CHECK(angle_between(a, m) == Approx(total / 2).epsilon(std::is_same<S, float>::value ? 1e-4 : 1e-12));
  CHECK(angle_between(m, b) == Approx(total / 2).epsilon(std::is_same<S, float>::value ? 1e-4 : 1e-12));
}

TEST_CASE("slerp agrees with Eigen and handles tiny and zero arcs", "[stream_merge][slerp]") {
  const Eigen::Quaterniond a = Eigen::Quaterniond(0.3, -0.2, 0.9, 0.1).normalized();
  const Eigen::Quaterniond b = Eigen::Quaterniond(-0.5, 0.4, 0.1, 0.7).normalized();
  for (double t : {0.0, 0.3, 0.77, 1.0}) CHECK(slerp(a, b, t).angularDistance(a.slerp(t, b)) < 1e-12);
  // a 1e-9 rad arc: the rate stays linear (acos of the dot product would give 0 here)
  const Eigen::Quaterniond c = a * Eigen::Quaterniond(Eigen::AngleAxisd(1e-9, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond h = slerp(a, c, 0.5);
  const Eigen::Quaterniond rel = a.conjugate() * h;
  CHECK(2 * rel.vec().x() == Approx(0.5e-9).epsilon(1e-6));
  CHECK(slerp(a, a, 0.4).angularDistance(a) == 0.0);
}

TEST_CASE("find_bracket locates times, including ends and duplicates", "[stream_merge]") {
  const std::vector<double> t{1.0, 2.0, 2.0, 4.0};
  Bracket b;
  CHECK_FALSE(find_bracket(t, 0.999, b));
  CHECK_FALSE(find_bracket(t, 4.001, b));
  CHECK_FALSE(find_bracket({}, 1.0, b));
  REQUIRE(find_bracket(t, 1.0, b));
  CHECK(b.index == 0);
  CHECK(b.fraction == 0.0);
  REQUIRE(find_bracket(t, 1.5, b));
  CHECK(b.index == 0);
  CHECK(b.fraction == 0.5);
  CHECK(b.width_s == 1.0);
  REQUIRE(find_bracket(t, 3.0, b));
  CHECK(b.index == 2);
  CHECK(b.fraction == 0.5);
  REQUIRE(find_bracket(t, 4.0, b));
  CHECK(b.index == 2);
  CHECK(b.fraction == 1.0);
  REQUIRE(find_bracket({5.0}, 5.0, b));
  CHECK(b.index == 0);
}

TEST_CASE("interpolate_position: linear inside, held outside, longitude across 180", "[stream_merge]") {
  std::vector<PositionFix> f(2);
  f[0] = PositionFix{10, 50.0, 179.9, 100, 2025.0};
  f[1] = PositionFix{20, 50.2, -179.9, 200, 2025.1};
  const std::vector<double> t{10, 20};
  PositionFix p;
  REQUIRE(interpolate_position(f, t, 15, p));
  CHECK(p.lat_deg == Approx(50.1));
  CHECK(std::abs(std::abs(p.lon_deg) - 180.0) < 1e-9);  // midway across the antimeridian
  CHECK(p.alt_m == Approx(150));
  CHECK(p.decimal_year == Approx(2025.05));
  REQUIRE(interpolate_position(f, t, 17.5, p));
  CHECK(p.lon_deg == Approx(-179.95));
  REQUIRE(interpolate_position(f, t, 5, p));
  CHECK(p.lat_deg == 50.0);
  CHECK(p.time_s == 5);
  REQUIRE(interpolate_position(f, t, 99, p));
  CHECK(p.alt_m == 200);
  CHECK_FALSE(interpolate_position({}, {}, 1, p));
}

TEST_CASE("interval_stats finds gaps relative to the median interval", "[stream_merge]") {
  std::vector<double> t;
  for (int i = 0; i < 100; ++i) t.push_back(0.01 * i);
  for (int i = 0; i < 50; ++i) t.push_back(3.0 + 0.01 * i);  // a 2.01 s dropout after 0.99 s
  const IntervalStats s = interval_stats(t, 5.0);
  CHECK(s.intervals == 149);
  CHECK(s.median_s == Approx(0.01));
  CHECK(s.gaps == 1);
  CHECK(s.largest_s == Approx(2.01));
  CHECK(s.largest_at_s == Approx(0.99));
  CHECK(interval_stats({1.0}).intervals == 0);
}

TEST_CASE("parse_axis_map: syntax, matrix and exact errors", "[stream_merge][axis_map]") {
  AxisMap m;
  std::string why;
  REQUIRE(parse_axis_map("x=-y,y=x,z=-z", m, why) == Status::ok);
  CHECK(m.to_string() == "x=-y,y=x,z=-z");
  const Eigen::Vector3d v = m.apply(Eigen::Vector3d(1, 2, 3));
  CHECK(v == Eigen::Vector3d(-2, 1, -3));
  CHECK((m.matrix<double>() * Eigen::Vector3d(1, 2, 3) - v).norm() == 0.0);
  CHECK(m.determinant() == -1);  // two axes swapped and two negated: a reflection
  REQUIRE(parse_axis_map("x=y,y=x,z=-z", m, why) == Status::ok);
  CHECK(m.determinant() == 1);  // the Android phone map (docs/import.md)
  REQUIRE(parse_axis_map(" z=+x , x=z, y=y", m, why) == Status::ok);
  CHECK(m.to_string() == "x=z,y=y,z=x");
  CHECK(m.determinant() == -1);  // a reflection
  CHECK(parse_axis_map("x=x,y=y,z=z", m, why) == Status::ok);
  CHECK(m.identity());

  CHECK(parse_axis_map("x=q,y=y,z=z", m, why) == Status::invalid_input);
  CHECK(why == "expected x=[-]AXIS,y=[-]AXIS,z=[-]AXIS with AXIS one of x, y, z, got 'x=q,y=y,z=z'");
  CHECK(parse_axis_map("x=y,y=y,z=z", m, why) == Status::invalid_input);
  CHECK(why == "input axis 'y' is used twice (each of x, y, z must appear once on the right)");
  CHECK(parse_axis_map("x=y,x=x,z=z", m, why) == Status::invalid_input);
  CHECK(why == "output axis 'x' is given twice (each of x, y, z must appear once on the left)");
  CHECK(parse_axis_map("x=y,y=x", m, why) == Status::invalid_input);
  CHECK(why == "expected x=[-]AXIS,y=[-]AXIS,z=[-]AXIS with AXIS one of x, y, z, got 'x=y,y=x'");
  CHECK(parse_axis_map("", m, why) == Status::invalid_input);
}

TEMPLATE_TEST_CASE("ENU to NED and sensor to body attitude", "[stream_merge][frames]", float, double) {
  using S = TestType;
  // q_enu_a = identity (frame a has the ENU axes): in NED, a's x is east, y north, z up
  const Matrix3<S> R = ned_from_enu(Quaternion<S>::Identity()).toRotationMatrix();
  Matrix3<S> T;
  T << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  CHECK((R - T).norm() < S(10) * tol<S>());
  // an ENU heading of 90° CCW from east (pointing north) is NED heading 0
  using AA = Eigen::AngleAxis<S>;
  // Android phone flat, screen up, top north: rotation vector = identity; body (x = top of the
  // phone, y = right edge, z = into the screen) is level and points north.
  AxisMap phone;
  std::string why;
  REQUIRE(parse_axis_map("x=y,y=x,z=-z", phone, why) == Status::ok);
  Quaternion<S> q_nb;
  REQUIRE(body_attitude_from_sensor(ned_from_enu(Quaternion<S>::Identity()), phone, q_nb));
  CHECK(q_nb.angularDistance(Quaternion<S>::Identity()) < S(10) * tol<S>());
  // the phone turned to face east (a −90° turn about ENU up): heading 90°
  const Quaternion<S> q_enu_s(AA(deg_to_rad(S(-90)), Vector3<S>::UnitZ()));
  REQUIRE(body_attitude_from_sensor(ned_from_enu(q_enu_s), phone, q_nb));
  const EulerAngles<S> e = euler_from_quaternion(q_nb);
  CHECK(rad_to_deg(e.heading_rad) == Approx(S(90)).margin(1e-3));
  CHECK(std::abs(rad_to_deg(e.pitch_rad)) < S(1e-3));
  CHECK(std::abs(rad_to_deg(e.roll_rad)) < S(1e-3));
  AxisMap mirror;
  REQUIRE(parse_axis_map("x=x,y=y,z=-z", mirror, why) == Status::ok);
  CHECK_FALSE(body_attitude_from_sensor(q_enu_s, mirror, q_nb));
}

TEST_CASE("Unix time to the UTC date and decimal year", "[stream_merge][date]") {
  CHECK(decimal_year_from_unix_seconds(0.0) == 1970.0);
  const CivilTime c = civil_from_unix_seconds(1618986658.600345);  // PX4 sample log GPS time
  CHECK(c.year == 2021);
  CHECK(c.month == 4);
  CHECK(c.day == 21);
  CHECK(c.seconds_of_day == Approx(6 * 3600 + 30 * 60 + 58.600345).margin(1e-5));
  const CivilTime leap = civil_from_unix_seconds(951782400.0);  // 2000-02-29T00:00Z
  CHECK((leap.year == 2000 && leap.month == 2 && leap.day == 29 && leap.seconds_of_day == 0.0));
  const CivilTime before = civil_from_unix_seconds(-1.0);  // 1969-12-31T23:59:59Z
  CHECK((before.year == 1969 && before.month == 12 && before.day == 31 && before.seconds_of_day == 86399.0));
  CHECK(decimal_year_from_unix_seconds(1735689600.0) == Approx(2025.0).epsilon(1e-15));  // 2025-01-01
  CHECK(decimal_year_from_unix_seconds(1751457600.0) == Approx(2025.5).epsilon(1e-15));  // 2025-07-02T12:00
}
