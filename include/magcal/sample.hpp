#pragma once
/// @file sample.hpp
/// @brief One calibration sample: a raw magnetometer reading with its reference
/// attitude and the model earth field at its position and time.
///
/// Frames: see frames.hpp. Units: the magnetometer reading and the model field
/// must be in the same unit; the CLI uses microtesla (µT) throughout.

#include "magcal/frames.hpp"

namespace magcal {

/// One magnetometer sample with its reference attitude and model field, the unit
/// of input to the calibration fit (calibration_accumulator.hpp) and the online calibrator.
/// Frames: frames.hpp (body x fwd, y right, z down; NED). Field values in µT.
template <class Scalar> struct Sample {
  Scalar time_s{0};                                ///< sample time (s), monotonic within a log
  Vector3<Scalar> mag_raw_uT{Vector3<Scalar>::Zero()};  ///< raw reading h', body frame (µT)
  /// Reference attitude, body to NED (frames.hpp). Its heading is the external
  /// reference heading (GNSS/INS); its tilt comes from accelerometers/INS.
  Quaternion<Scalar> q_nb{Quaternion<Scalar>::Identity()};
  Vector3<Scalar> field_ned_uT{Vector3<Scalar>::Zero()};  ///< model field [hN, hE, hD] (µT)
  bool has_reference_heading{true};  ///< false: only the tilt of q_nb is trustworthy

  /// The reference field in the body frame, paper eq. 2: h = R_l^b · [hN, hE, hD].
  Vector3<Scalar> field_body_uT() const { return q_nb.normalized().conjugate() * field_ned_uT; }
};

}  // namespace magcal
