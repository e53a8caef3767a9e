#pragma once
// A synthetic Android-style phone log for the import tests: a known body attitude
// (a constant-rate turn about a fixed body axis, so slerp between attitude samples
// is exact) and a known NED field, written as a phone would log them: the
// rotation vector (sensor frame → ENU, columns x, y, z, w: scalar last) at 100 Hz
// and the magnetometer in the sensor frame (x right, y up the screen, z out of it)
// at 50 Hz, both with millisecond timestamps on one clock.
#include "io_test_support.hpp"

#include <magcal/frames.hpp>

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace magcal::test {

struct PhoneLog {
  std::string mag_file, attitude_file;
  Eigen::Vector3d field_ned_uT{17.5, 1.2, 50.3};
  double t0_ms{1700000000000.0};  ///< the clock at attitude start (Unix ms)
  long mag_rows{0}, mag_before{0}, mag_after{0};

  /// Body → NED attitude at time t_s after the attitude start.
  static Eigen::Quaterniond q_nb(double t_s) {
    EulerAngles<double> e{deg_to_rad(30.0), deg_to_rad(10.0), deg_to_rad(-5.0)};
    const Eigen::Vector3d axis = Eigen::Vector3d(0.2, 0.3, 1.0).normalized();
    return quaternion_from_euler(e) * Eigen::Quaterniond(Eigen::AngleAxisd(deg_to_rad(40.0) * t_s, axis));
  }
  /// The body-frame field at time t_s (µT).
  Eigen::Vector3d field_body_uT(double t_s) const { return q_nb(t_s).conjugate() * field_ned_uT; }
};

/// Writes the phone log under tmp_dir() with file names starting with `tag`;
/// the attitude starts at clock time t0_ms (default: a Unix time, as phones log).
/// Attitude 0 .. 4 s at 100 Hz; mag −97 ms .. 4103 ms at 50 Hz (5 samples before
/// the attitude, 6 after); mag rows 10 and 11 swapped (one out of order); every
/// other rotation vector negated (q and −q are the same rotation).
inline PhoneLog write_phone_log(const std::string& tag, double t0_ms = 1700000000000.0) {
  PhoneLog log;
  log.t0_ms = t0_ms;
  // body = M · sensor with M = (x=y, y=x, z=-z)
  Eigen::Matrix3d M;
  M << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  Eigen::Matrix3d T = M;  // ENU → NED happens to be the same matrix
  const Eigen::Quaterniond qT(T), qM(M);
  char line[256];
  std::string att = "timestamp_ms,rv_x,rv_y,rv_z,rv_w,accuracy\n";
  for (int k = 0; k <= 400; ++k) {
    const double t = 0.01 * k;
    Eigen::Quaterniond q = qT.conjugate() * PhoneLog::q_nb(t) * qM;  // sensor → ENU
    if (k % 2) q.coeffs() = -q.coeffs();
    std::snprintf(line, sizeof line, "%.1f,%.12f,%.12f,%.12f,%.12f,0.1\n", log.t0_ms + 10.0 * k, q.x(), q.y(), q.z(),
                  q.w());
    att += line;
  }
  std::vector<std::string> rows;
  for (int ms = -97; ms <= 4103; ms += 20) {
    const double t = ms * 1e-3;
    const Eigen::Vector3d s = M.transpose() * log.field_body_uT(t);
    std::snprintf(line, sizeof line, "%.1f,%.9f,%.9f,%.9f\n", log.t0_ms + ms, s.x(), s.y(), s.z());
    rows.push_back(line);
    ++log.mag_rows;
    if (ms < 0) ++log.mag_before;
    if (ms > 4000) ++log.mag_after;
  }
  std::swap(rows[10], rows[11]);
  std::string mag = "timestamp_ms,mx,my,mz\n";
  for (const auto& r : rows) mag += r;
  log.mag_file = write_tmp(tag + "_phone_mag.csv", mag);
  log.attitude_file = write_tmp(tag + "_phone_rv.csv", att);
  return log;
}

}  // namespace magcal::test
