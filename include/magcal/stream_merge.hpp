#pragma once
/// @file stream_merge.hpp
/// @brief Merging sensor streams recorded at different rates: slerp of attitude
/// quaternions, linear interpolation of positions, interval (gap) statistics,
/// signed axis maps, the ENU→NED change of world frame, and Unix time to decimal
/// years. Used by `magcal import` (apps/magcal/log_import.hpp, docs/import.md).
///
/// Frames and quaternion conventions are those of frames.hpp: Hamilton, scalar
/// first, q_ab rotates frame-b vectors into frame a (v_a = q_ab ⊗ v_b ⊗ q_ab*).
/// No exceptions: functions return a bool or a Status with a reason.

#include "magcal/date.hpp"
#include "magcal/frames.hpp"
#include "magcal/status.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace magcal {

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

/// Where time t falls in a non-decreasing time series: index i and fraction f with
/// t = times[i] + f·(times[i+1] − times[i]), 0 ≤ f ≤ 1.
struct Bracket {
  std::size_t index{0};  ///< left sample i
  double fraction{0};    ///< f in [0, 1]; 0 when both sides have the same time
  double width_s{0};     ///< times[i+1] − times[i] (s); 0 for a one-sample series
};

/// Finds the bracket of `t_s` in the non-decreasing `times_s` (seconds).
/// A time equal to a sample time brackets with f = 0 (or f = 1 at the last sample).
/// @return false if the series is empty or t_s is outside [times_s.front(), times_s.back()].
inline bool find_bracket(const std::vector<double>& times_s, double t_s, Bracket& out) {
  if (times_s.empty() || !(t_s >= times_s.front()) || !(t_s <= times_s.back())) return false;
  if (times_s.size() == 1) {
    out = Bracket{0, 0.0, 0.0};
    return true;
  }
  auto it = std::upper_bound(times_s.begin(), times_s.end(), t_s);
  std::size_t i = static_cast<std::size_t>(it - times_s.begin());
  i = i == 0 ? 0 : i - 1;
  if (i >= times_s.size() - 1) i = times_s.size() - 2;  // t equals the last time
  const double w = times_s[i + 1] - times_s[i];
  out.index = i;
  out.width_s = w;
  out.fraction = w > 0 ? std::min(1.0, std::max(0.0, (t_s - times_s[i]) / w)) : 0.0;
  return true;
}

/// A geodetic position fix, with the date.
struct PositionFix {
  double time_s{0};        ///< stream time (s)
  double lat_deg{0};       ///< WGS84 latitude (deg)
  double lon_deg{0};       ///< longitude (deg)
  double alt_m{0};         ///< height above the WGS84 ellipsoid (m)
  double decimal_year{0};  ///< date (decimal year); 0 if the stream has none
};

/// Position at time t_s from fixes sorted by time: linear interpolation between
/// the two bracketing fixes (longitude along the shorter way round, result in
/// (−180, 180] when it wrapped), and the first/last fix held outside their range.
/// Linear interpolation of lat/lon is exact to < 1 mm for fixes a few km apart.
/// @return false if `fixes` is empty (out is unchanged).
inline bool interpolate_position(const std::vector<PositionFix>& fixes,
                                 const std::vector<double>& fix_times_s, double t_s, PositionFix& out) {
  if (fixes.empty() || fixes.size() != fix_times_s.size()) return false;
  if (t_s <= fix_times_s.front()) {
    out = fixes.front();
  } else if (t_s >= fix_times_s.back()) {
    out = fixes.back();
  } else {
    Bracket b;
    find_bracket(fix_times_s, t_s, b);
    const PositionFix& p = fixes[b.index];
    const PositionFix& q = fixes[b.index + 1];
    const double f = b.fraction;
    out.lat_deg = p.lat_deg + f * (q.lat_deg - p.lat_deg);
    const double dlon = wrap_180_deg(q.lon_deg - p.lon_deg);
    out.lon_deg = p.lon_deg + f * dlon;
    if (out.lon_deg > 180.0 || out.lon_deg <= -180.0) out.lon_deg = wrap_180_deg(out.lon_deg);
    out.alt_m = p.alt_m + f * (q.alt_m - p.alt_m);
    out.decimal_year = p.decimal_year + f * (q.decimal_year - p.decimal_year);
  }
  out.time_s = t_s;
  return true;
}

/// Sampling-interval statistics of a time series.
struct IntervalStats {
  std::size_t intervals{0};   ///< number of consecutive differences (samples − 1)
  double median_s{0};         ///< median interval (s)
  double largest_s{0};        ///< largest interval (s)
  double largest_at_s{0};     ///< time of the sample that starts the largest interval (s)
  std::size_t gaps{0};        ///< intervals longer than gap_factor × median
  double gap_threshold_s{0};  ///< gap_factor × median (s)
};

/// Interval statistics of the non-decreasing `times_s`. A gap is an interval
/// longer than `gap_factor` × the median interval (a dropout, or a logger pause).
/// Fewer than two samples give all zeros.
inline IntervalStats interval_stats(const std::vector<double>& times_s, double gap_factor = 5.0) {
  IntervalStats st;
  if (times_s.size() < 2) return st;
  std::vector<double> d(times_s.size() - 1);
  for (std::size_t i = 0; i + 1 < times_s.size(); ++i) {
    d[i] = times_s[i + 1] - times_s[i];
    if (d[i] > st.largest_s || i == 0) {
      st.largest_s = d[i];
      st.largest_at_s = times_s[i];
    }
  }
  st.intervals = d.size();
  std::vector<double> sorted = d;
  const std::size_t mid = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid), sorted.end());
  st.median_s = sorted[mid];
  st.gap_threshold_s = gap_factor * st.median_s;
  for (double x : d)
    if (x > st.gap_threshold_s) ++st.gaps;
  return st;
}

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

/// A UTC calendar date and time of day.
struct CivilTime {
  ///@{
  /// Gregorian calendar date (UTC): year, month 1–12, day of the month 1–31.
  int year{1970}, month{1}, day{1};
  ///@}
  double seconds_of_day{0};  ///< seconds since 00:00 UTC of that day, in [0, 86400)
};

/// UTC date of a Unix time (seconds since 1970-01-01T00:00Z, leap seconds not
/// counted, as POSIX time and GNSS receivers' UTC output). Uses H. Hinnant's
/// days-to-civil algorithm (exact for any proleptic Gregorian date).
inline CivilTime civil_from_unix_seconds(double unix_s) {
  const double days_f = std::floor(unix_s / 86400.0);
  long long z = static_cast<long long>(days_f) + 719468;
  const long long era = (z >= 0 ? z : z - 146096) / 146097;
  const long long doe = z - era * 146097;
  const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long long mp = (5 * doy + 2) / 153;
  CivilTime c;
  c.day = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  c.month = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  c.year = static_cast<int>(yoe + era * 400 + (c.month <= 2 ? 1 : 0));
  c.seconds_of_day = unix_s - days_f * 86400.0;
  return c;
}

/// Decimal year (date.hpp convention) of a Unix time in seconds (UTC).
inline double decimal_year_from_unix_seconds(double unix_s) {
  const CivilTime c = civil_from_unix_seconds(unix_s);
  return decimal_year(c.year, c.month, c.day, c.seconds_of_day);
}

}  // namespace magcal
