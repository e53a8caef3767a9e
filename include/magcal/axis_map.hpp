#pragma once
/// @file axis_map.hpp
/// @brief Signed axis permutations between a sensor's axes and the body frame
/// ("x=-y,y=x,z=-z"), their parsing, and an attitude re-expressed through one.
/// Used by `magcal import --mag-axes/--attitude-axes` (docs/import.md). No
/// exceptions: parse_axis_map returns a Status with a reason.

#include "magcal/frames.hpp"
#include "magcal/status.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <string>

namespace magcal {

/// A signed axis permutation: output axis i = sign[i] · input axis source[i]
/// (0 = x, 1 = y, 2 = z). Written "x=-y,y=x,z=-z": out_x = −in_y, out_y = in_x,
/// out_z = −in_z. As a matrix M (rows = output axes), out = M · in.
struct AxisMap {
  int source[3]{0, 1, 2};  ///< input axis (0 = x, 1 = y, 2 = z) of each output axis
  int sign[3]{1, 1, 1};    ///< sign (+1 or −1) of each output axis

  /// The matrix M with out = M · in (entries 0, ±1).
  template <class Scalar> Matrix3<Scalar> matrix() const {
    Matrix3<Scalar> m = Matrix3<Scalar>::Zero();
    for (int i = 0; i < 3; ++i) m(i, source[i]) = Scalar(sign[i]);
    return m;
  }
  /// out = M · in.
  template <class Scalar> Vector3<Scalar> apply(const Vector3<Scalar>& in) const {
    return Vector3<Scalar>(Scalar(sign[0]) * in(source[0]), Scalar(sign[1]) * in(source[1]),
                           Scalar(sign[2]) * in(source[2]));
  }
  /// det(M): +1 for a rotation, −1 for a reflection (a left-handed axis set).
  int determinant() const { return static_cast<int>(matrix<double>().determinant()); }
  /// True for the identity map.
  bool identity() const {
    return source[0] == 0 && source[1] == 1 && source[2] == 2 && sign[0] == 1 && sign[1] == 1 && sign[2] == 1;
  }
  /// The canonical text, e.g. "x=-y,y=x,z=-z".
  std::string to_string() const {
    std::string s;
    for (int i = 0; i < 3; ++i) {
      if (i) s += ',';
      s += char('x' + i);
      s += '=';
      if (sign[i] < 0) s += '-';
      s += char('x' + source[i]);
    }
    return s;
  }
};

/// Parses an axis map "x=-y,y=x,z=-z" (see AxisMap): three comma-separated
/// entries OUT=[+|-]IN, OUT and IN each one of x, y, z (lower case; spaces
/// allowed around entries), every output axis and every input axis exactly once.
/// @return Status::ok, or Status::invalid_input with `reason` set, e.g.
///   "expected x=[-]AXIS,y=[-]AXIS,z=[-]AXIS with AXIS one of x, y, z, got 'x=q'" or
///   "input axis 'y' is used twice (each of x, y, z must appear once on the right)".
inline Status parse_axis_map(const std::string& text, AxisMap& out, std::string& reason) {
  AxisMap m;
  bool out_seen[3] = {false, false, false}, in_seen[3] = {false, false, false};
  std::size_t pos = 0;
  int entries = 0;
  auto fail = [&](const std::string& r) {
    reason = r;
    return Status::invalid_input;
  };
  const std::string syntax = "expected x=[-]AXIS,y=[-]AXIS,z=[-]AXIS with AXIS one of x, y, z, got '";
  while (pos <= text.size()) {
    std::size_t comma = text.find(',', pos);
    if (comma == std::string::npos) comma = text.size();
    std::string e = text.substr(pos, comma - pos);
    e.erase(std::remove(e.begin(), e.end(), ' '), e.end());
    std::size_t k = 0;
    if (e.size() < 3 || e[1] != '=' || e[0] < 'x' || e[0] > 'z') return fail(syntax + text + "'");
    const int o = e[0] - 'x';
    k = 2;
    int sgn = 1;
    if (e[k] == '-' || e[k] == '+') sgn = e[k++] == '-' ? -1 : 1;
    if (k + 1 != e.size() || e[k] < 'x' || e[k] > 'z') return fail(syntax + text + "'");
    const int in = e[k] - 'x';
    if (out_seen[o])
      return fail(std::string("output axis '") + e[0] + "' is given twice (each of x, y, z must appear once on the left)");
    if (in_seen[in])
      return fail(std::string("input axis '") + e[k] + "' is used twice (each of x, y, z must appear once on the right)");
    out_seen[o] = in_seen[in] = true;
    m.source[o] = in;
    m.sign[o] = sgn;
    ++entries;
    pos = comma + 1;
  }
  if (entries != 3) return fail(syntax + text + "'");
  out = m;
  return Status::ok;
}

/// Re-expresses an attitude of the sensor frame s in the body frame b, where the
/// axis map gives body coordinates from sensor coordinates (v_b = M·v_s):
/// R_w←b = R_w←s · R_s←b = R_w←s · Mᵀ, so q_wb = q_ws ⊗ q(Mᵀ). Result normalised,
/// scalar ≥ 0.
/// @return false if M is a reflection (det −1): a left-handed axis set has no
///   attitude quaternion (out unchanged).
template <class Scalar>
bool body_attitude_from_sensor(const Quaternion<Scalar>& q_ws, const AxisMap& map, Quaternion<Scalar>& out) {
  if (map.determinant() != 1) return false;
  const Matrix3<Scalar> mt = map.matrix<Scalar>().transpose();
  Quaternion<Scalar> q = q_ws * Quaternion<Scalar>(mt);
  q.normalize();
  if (q.w() < Scalar(0)) q.coeffs() = -q.coeffs();
  out = q;
  return true;
}

}  // namespace magcal
