#pragma once
/// @file frames.hpp
/// @brief The frames and attitude conventions of magcal, defined once, with the
/// rotations between them, slerp of attitudes and the ENU→NED change of world frame.
///
/// **Local level frame (l): NED.** x north (true north), y east, z down.
///
/// **Body frame (b): x forward, y right, z down** (the device frame that the
/// magnetometer axes are expressed in).
///
/// **Euler angles: ZYX, aerospace.** heading (yaw) ψ about z (down), then pitch
/// θ about the new y, then roll φ about the new x. The body-to-NED rotation is
///     R_b^l = Rz(ψ) · Ry(θ) · Rx(φ)
/// (Eigen: `AngleAxis(ψ, Z) * AngleAxis(θ, Y) * AngleAxis(φ, X)`), and the
/// paper's eq. 3 is its transpose, R_l^b = (R_b^l)ᵀ, which takes a NED vector
/// into the body frame: h_b = R_l^b · h_l.
///
/// **Quaternions: Hamilton, scalar first (w, x, y, z), rotating body vectors
/// into NED:** v_l = q ⊗ v_b ⊗ q*, i.e. `q.toRotationMatrix() == R_b^l`.
/// A quaternion is the preferred attitude near pitch ±90°, where the Euler
/// triple is ill-conditioned (heading and roll are then not separable).
///
/// **Worked example.** A device level (θ = φ = 0) pointing east (ψ = 90°) in a
/// field h_l = (N, E, D) = (20, 0, 45) µT reads h_b = R_l^b · h_l = (0, −20, 45):
/// north lies on its left, i.e. along −y. Heading from it (heading.hpp) is
/// −atan2(h_y, h_x) = +90°.
///
/// Angles are radians in this library (`_rad`); `_deg` names are degrees.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace magcal {

/// A 3-vector (column). Its frame (body or NED) and unit are in the name of each variable.
template <class Scalar> using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
/// A 3×3 matrix: rotations (R_l^b, R_b^l) and the soft-iron matrix.
template <class Scalar> using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;
/// A Hamilton quaternion (w, x, y, z); attitudes are body → NED (`q_nb`), see the file comment.
template <class Scalar> using Quaternion = Eigen::Quaternion<Scalar>;

namespace detail {
/// Every coefficient of m is finite. A coefficient loop: Eigen's allFinite()
/// builds an expression chain per matrix type, which every header instantiating
/// it for its own types paid (docs/performance.md, compile time).
template <class Derived> bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m.coeff(i, j))) return false;
  return true;
}
}  // namespace detail

/// π in the requested scalar type.
template <class Scalar> constexpr Scalar pi() { return Scalar(3.14159265358979323846264338327950288L); }

/// Degrees to radians.
template <class Scalar> constexpr Scalar deg_to_rad(Scalar deg) { return deg * (pi<Scalar>() / Scalar(180)); }
/// Radians to degrees.
template <class Scalar> constexpr Scalar rad_to_deg(Scalar rad) { return rad * (Scalar(180) / pi<Scalar>()); }

/// Wraps an angle to (−π, π] (radians).
template <class Scalar> Scalar wrap_pi(Scalar a_rad) {
  Scalar r = std::remainder(a_rad, Scalar(2) * pi<Scalar>());  // in [−π, π]
  return r <= -pi<Scalar>() ? r + Scalar(2) * pi<Scalar>() : r;
}
/// Wraps an angle to [0, 2π) (radians).
template <class Scalar> Scalar wrap_two_pi(Scalar a_rad) {
  Scalar r = std::fmod(a_rad, Scalar(2) * pi<Scalar>());
  if (r < Scalar(0)) r += Scalar(2) * pi<Scalar>();
  return r >= Scalar(2) * pi<Scalar>() ? Scalar(0) : r;
}
/// Wraps an angle to (−180°, 180°] (degrees).
template <class Scalar> Scalar wrap_180_deg(Scalar a_deg) {
  Scalar r = std::remainder(a_deg, Scalar(360));
  return r <= Scalar(-180) ? r + Scalar(360) : r;
}
/// Wraps an angle to [0°, 360°) (degrees).
template <class Scalar> Scalar wrap_360_deg(Scalar a_deg) {
  Scalar r = std::fmod(a_deg, Scalar(360));
  if (r < Scalar(0)) r += Scalar(360);
  return r >= Scalar(360) ? Scalar(0) : r;
}

/// ZYX aerospace Euler angles (radians); see the file comment.
template <class Scalar> struct EulerAngles {
  Scalar heading_rad{0};  ///< ψ, about NED z (down); clockwise from true north seen from above
  Scalar pitch_rad{0};    ///< θ, nose up positive, in [−π/2, π/2]
  Scalar roll_rad{0};     ///< φ, right wing (y) down positive
};

/// R_l^b of paper eq. 3: rotates a NED vector into the body frame, h_b = R · h_l.
/// Written out element by element exactly as the paper prints it.
template <class Scalar>
Matrix3<Scalar> rotation_ned_to_body(Scalar heading_rad, Scalar pitch_rad, Scalar roll_rad) {
  using std::cos;
  using std::sin;
  const Scalar ch = cos(heading_rad), sh = sin(heading_rad);
  const Scalar cp = cos(pitch_rad), sp = sin(pitch_rad);
  const Scalar cr = cos(roll_rad), sr = sin(roll_rad);
  Matrix3<Scalar> R;
  R << cp * ch, cp * sh, -sp,
       -cr * sh + sr * sp * ch, cr * ch + sr * sp * sh, sr * cp,
       sr * sh + cr * sp * ch, -sr * ch + cr * sp * sh, cr * cp;
  return R;
}

/// R_l^b from Euler angles (see rotation_ned_to_body(heading, pitch, roll)).
template <class Scalar> Matrix3<Scalar> rotation_ned_to_body(const EulerAngles<Scalar>& e) {
  return rotation_ned_to_body(e.heading_rad, e.pitch_rad, e.roll_rad);
}

/// R_l^b from a body-to-NED quaternion q_nb (need not be normalised; it is normalised here).
template <class Scalar> Matrix3<Scalar> rotation_ned_to_body(const Quaternion<Scalar>& q_nb) {
  return q_nb.normalized().toRotationMatrix().transpose();
}

/// Body-to-NED quaternion (Hamilton, scalar first) for ZYX Euler angles.
template <class Scalar> Quaternion<Scalar> quaternion_from_euler(const EulerAngles<Scalar>& e) {
  using AA = Eigen::AngleAxis<Scalar>;
  return Quaternion<Scalar>(AA(e.heading_rad, Vector3<Scalar>::UnitZ()) *
                            AA(e.pitch_rad, Vector3<Scalar>::UnitY()) *
                            AA(e.roll_rad, Vector3<Scalar>::UnitX()));
}

/// ZYX Euler angles of a body-to-NED rotation matrix R_b^l. Heading is in
/// (−π, π]. At pitch ±90° heading and roll are not separable: the returned split
/// puts the whole rotation about the vertical into heading and roll = 0.
template <class Scalar> EulerAngles<Scalar> euler_from_rotation(const Matrix3<Scalar>& R_nb) {
  using std::atan2;
  using std::sqrt;
  EulerAngles<Scalar> e;
  const Scalar s = -R_nb(2, 0);
  const Scalar c = sqrt(R_nb(2, 1) * R_nb(2, 1) + R_nb(2, 2) * R_nb(2, 2));
  e.pitch_rad = atan2(s, c);
  // Gimbal lock: the first column has no horizontal part left to define roll.
  const Scalar eps = Scalar(16) * Eigen::NumTraits<Scalar>::epsilon();
  if (c < eps) {
    e.roll_rad = Scalar(0);
    e.heading_rad = atan2(-R_nb(0, 1), R_nb(1, 1));
  } else {
    e.roll_rad = atan2(R_nb(2, 1), R_nb(2, 2));
    e.heading_rad = atan2(R_nb(1, 0), R_nb(0, 0));
  }
  return e;
}

/// ZYX Euler angles of a body-to-NED quaternion (see euler_from_rotation).
template <class Scalar> EulerAngles<Scalar> euler_from_quaternion(const Quaternion<Scalar>& q_nb) {
  return euler_from_rotation<Scalar>(q_nb.normalized().toRotationMatrix());
}

/// Spherical linear interpolation between unit quaternions a (t = 0) and b (t = 1)
/// along the shorter arc (b is negated when a·b < 0, since q and −q are the same
/// rotation). The rotation angle grows linearly in t: the result rotates by
/// t·angle(a⁻¹b) away from a about the fixed axis of a⁻¹b.
/// The arc angle is computed as Ω = 2·atan2(|a − b|, |a + b|), accurate for tiny
/// and large arcs alike (acos of the dot product loses half the digits near 0).
/// @param a the rotation at t = 0 (unit quaternion)
/// @param b the rotation at t = 1 (unit quaternion; either sign)
/// @param t fraction in [0, 1] (values outside extrapolate along the same arc).
/// @return a unit quaternion; a when a and b are the same rotation.
/// Preconditions: a and b are unit quaternions (normalise first).
template <class Scalar>
Quaternion<Scalar> slerp(const Quaternion<Scalar>& a, Quaternion<Scalar> b, Scalar t) {
  using std::atan2;
  using std::sin;
  if (a.coeffs().dot(b.coeffs()) < Scalar(0)) b.coeffs() = -b.coeffs();
  const Scalar omega = Scalar(2) * atan2((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm());
  Quaternion<Scalar> q;
  if (omega <= Eigen::NumTraits<Scalar>::epsilon()) {
    q.coeffs() = (Scalar(1) - t) * a.coeffs() + t * b.coeffs();  // sin(kΩ)/sin(Ω) → k
  } else {
    const Scalar s = sin(omega);
    q.coeffs() = (sin((Scalar(1) - t) * omega) / s) * a.coeffs() + (sin(t * omega) / s) * b.coeffs();
  }
  q.normalize();
  return q;
}

/// The quaternion of T = [[0,1,0],[1,0,0],[0,0,−1]], which takes ENU coordinates
/// to NED coordinates (N = y_ENU, E = x_ENU, D = −z_ENU): a half turn about
/// (1, 1, 0)/√2, q = (0, √½, √½, 0).
template <class Scalar> Quaternion<Scalar> quaternion_ned_from_enu() {
  const Scalar h = Scalar(0.70710678118654752440084436210484903928L);
  return Quaternion<Scalar>(Scalar(0), h, h, Scalar(0));
}

/// Converts an attitude q_enu_a (frame a → ENU) into q_ned_a (frame a → NED):
/// q_ned_a = q(T) ⊗ q_enu_a. Result normalised, scalar ≥ 0.
template <class Scalar> Quaternion<Scalar> ned_from_enu(const Quaternion<Scalar>& q_enu_a) {
  Quaternion<Scalar> q = quaternion_ned_from_enu<Scalar>() * q_enu_a;
  q.normalize();
  if (q.w() < Scalar(0)) q.coeffs() = -q.coeffs();
  return q;
}

}  // namespace magcal
