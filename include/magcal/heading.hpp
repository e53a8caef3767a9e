#pragma once
/// @file heading.hpp
/// @brief Magnetic heading from a (calibrated) body-frame field: paper eq. 1, generalised.
///
/// Frames and angle conventions: see frames.hpp.
///
/// Paper eq. 1 is ψ = −atan(h_y / h_x) ± D with h_x, h_y the *levelled*
/// components. Here the body-frame field is levelled with the tilt (pitch, roll)
/// only, h_h = Ry(θ) · Rx(φ) · h_b, and the four-quadrant form
/// ψ = atan2(−h_h,y, h_h,x) + D is used (D = declination, east positive).
///
/// Near pitch ±90° the Euler heading itself is ill-defined. The quaternion forms
/// below use the full attitude instead: heading_error() is the rotation about the
/// vertical that takes the measured horizontal field onto the model's magnetic
/// north, which stays well defined at any pitch as long as the field has a
/// horizontal part in NED. magcal evaluates heading errors this way.

#include "magcal/frames.hpp"

#include <cmath>

namespace magcal {

/// Tilt-compensated magnetic heading (radians, [0, 2π), from true north).
/// @param field_body the calibrated field in the body frame (any unit)
/// @param pitch_rad, roll_rad the device tilt (ZYX, frames.hpp)
/// @param declination_rad magnetic declination D, east positive
/// If the levelled field has no horizontal part the result is D (never NaN).
template <class Scalar>
Scalar heading_from_field(const Vector3<Scalar>& field_body, Scalar pitch_rad, Scalar roll_rad,
                          Scalar declination_rad) {
  using std::cos;
  using std::sin;
  const Scalar cp = cos(pitch_rad), sp = sin(pitch_rad);
  const Scalar cr = cos(roll_rad), sr = sin(roll_rad);
  // h_h = Ry(θ) Rx(φ) h_b: only the two horizontal components are needed.
  const Scalar hy = cr * field_body.y() - sr * field_body.z();
  const Scalar hx = cp * field_body.x() + sp * (sr * field_body.y() + cr * field_body.z());
  return wrap_two_pi(std::atan2(-hy, hx) + declination_rad);
}

/// heading_error() for a field already rotated into NED (h_ned = q_nb · field_body):
/// wrap_pi(D − atan2(E, N)) in radians, 0 when h_ned has no horizontal part.
template <class Scalar> Scalar heading_error_of_ned(const Vector3<Scalar>& h_ned, Scalar declination_rad) {
  if (h_ned.x() == Scalar(0) && h_ned.y() == Scalar(0)) return Scalar(0);
  return wrap_pi(declination_rad - std::atan2(h_ned.y(), h_ned.x()));
}

/// The measured field's azimuth error: ψ_mag − ψ_ref (radians, (−π, π]), where
/// ψ_ref is the heading of the attitude q_nb and ψ_mag the magnetometer heading
/// with the same tilt. Positive: the magnetometer says the device points further
/// clockwise than the reference. Uses the whole quaternion (no Euler angles), so
/// it is well conditioned at any pitch. Returns 0 when the field rotated into NED
/// has no horizontal part.
template <class Scalar>
Scalar heading_error(const Vector3<Scalar>& field_body, const Quaternion<Scalar>& q_nb,
                     Scalar declination_rad) {
  return heading_error_of_ned(Vector3<Scalar>(q_nb.normalized() * field_body), declination_rad);
}

/// Magnetometer heading (radians, [0, 2π)) using a quaternion attitude for the
/// tilt: the reference heading of q_nb corrected by heading_error(). Equal to
/// heading_from_field(field_body, pitch, roll, D) away from pitch ±90°.
template <class Scalar>
Scalar heading_from_field(const Vector3<Scalar>& field_body, const Quaternion<Scalar>& q_nb,
                          Scalar declination_rad) {
  const Matrix3<Scalar> R = q_nb.normalized().toRotationMatrix();
  const Scalar heading_ref = std::atan2(R(1, 0), R(0, 0));
  return wrap_two_pi(heading_ref + heading_error(field_body, q_nb, declination_rad));
}

/// One sample's heading comparison: the reference heading of the attitude, the
/// magnetometer headings of the raw and of the calibrated field with the same
/// attitude, and their errors against the reference. All radians, headings from
/// true north (clockwise seen from above, NED, frames.hpp).
template <class Scalar> struct HeadingComparison {
  Scalar reference_rad{0};         ///< ψ_ref: the ZYX heading of q_nb (euler_from_rotation), wrapped to [0, 2π)
  Scalar raw_rad{0};               ///< magnetometer heading of the raw field, [0, 2π)
  Scalar calibrated_rad{0};        ///< magnetometer heading of the calibrated field, [0, 2π)
  Scalar raw_error_rad{0};         ///< raw − reference, heading_error() of the raw field, (−π, π]
  Scalar calibrated_error_rad{0};  ///< calibrated − reference, heading_error() of the calibrated field, (−π, π]
};

/// Compares the raw and the calibrated magnetometer heading with the reference
/// attitude q_nb (body→NED, need not be normalised) at declination D (radians,
/// east positive). The errors are heading_error() (the whole quaternion, well
/// conditioned at any pitch); a magnetometer heading is
/// wrap_two_pi(ψ_ref + error), i.e. heading_from_field(field, q_nb, D).
/// Rows whose q_nb carries only a trustworthy tilt (no reference heading): the
/// raw and calibrated headings are still right (the heading of q_nb cancels
/// out of ψ_ref + error), reference_rad and the errors mean nothing. Never NaN for
/// finite input (a field without horizontal part in NED gives error 0); does not throw.
/// @param calibrated_body,raw_body body-frame fields (same unit, any unit) @param q_nb reference attitude, body→NED
/// @param declination_rad D (rad, east positive)
template <class Scalar>
HeadingComparison<Scalar> compare_heading(const Vector3<Scalar>& calibrated_body, const Vector3<Scalar>& raw_body,
                                          const Quaternion<Scalar>& q_nb, Scalar declination_rad) {
  const Quaternion<Scalar> q = q_nb.normalized();
  const Matrix3<Scalar> R = q.toRotationMatrix();
  // The ZYX heading of frames.hpp (also its split at pitch ±90°), (−π, π].
  const Scalar psi_ref = euler_from_rotation<Scalar>(R).heading_rad;
  HeadingComparison<Scalar> c;
  c.reference_rad = wrap_two_pi(psi_ref);
  // q * v as in heading_error(), so the errors are the same numbers to the last bit.
  c.calibrated_error_rad = heading_error_of_ned(Vector3<Scalar>(q * calibrated_body), declination_rad);
  c.raw_error_rad = heading_error_of_ned(Vector3<Scalar>(q * raw_body), declination_rad);
  c.calibrated_rad = wrap_two_pi(psi_ref + c.calibrated_error_rad);
  c.raw_rad = wrap_two_pi(psi_ref + c.raw_error_rad);
  return c;
}

/// Declination of a NED field (radians, east positive): atan2(E, N).
template <class Scalar> Scalar declination_of(const Vector3<Scalar>& field_ned) {
  return std::atan2(field_ned.y(), field_ned.x());
}

/// Inclination (dip) of a NED field (radians, down positive): atan2(D, |(N, E)|).
template <class Scalar> Scalar inclination_of(const Vector3<Scalar>& field_ned) {
  return std::atan2(field_ned.z(), std::hypot(field_ned.x(), field_ned.y()));
}

}  // namespace magcal
