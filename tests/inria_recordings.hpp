#pragma once
// Reading an Inria smartphone recording of ../shared/data/real/inria-phones
// (time_s, mag_x..z µT, qw..qz body→NED [, os_bias_*]) as calibration samples.
#include "magcal/calibration.hpp"
#include "magcal/heading.hpp"
#include "magcal/sample.hpp"
#include "test_support.hpp"

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace magcal::test {

/// The samples of recording `file` (e.g. "Thibaud_Nexus5_NoDist_AR.csv") with the model field
/// `field_ned_uT` (µT; trials.json model_field NED_uT). Empty if the file cannot be read.
inline std::vector<Sample<double>> read_inria(const std::string& file, const Vector3<double>& field_ned_uT) {
  std::ifstream in(shared_dir() / "data/real/inria-phones" / file);
  std::string line;
  std::getline(in, line);  // header
  std::vector<Sample<double>> v;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    double x[8];
    for (double& d : x) {
      std::getline(ss, cell, ',');
      d = std::stod(cell);
    }
    Sample<double> s;
    s.time_s = x[0];
    s.mag_raw_uT = Vector3<double>(x[1], x[2], x[3]);
    s.q_nb = Quaternion<double>(x[4], x[5], x[6], x[7]).normalized();
    s.field_ned_uT = field_ned_uT;
    v.push_back(s);
  }
  return v;
}

/// Mean |heading error| (deg) of `cal` over `v`: heading_error() of the calibrated
/// reading at the reference attitude, against the declination of each sample's model field.
inline double mean_heading_error_deg(const std::vector<Sample<double>>& v, const Calibration<double>& cal) {
  double sum = 0;
  for (const auto& s : v)
    sum += std::abs(heading_error(cal.apply(s.mag_raw_uT), s.q_nb, std::atan2(s.field_ned_uT.y(), s.field_ned_uT.x())));
  return rad_to_deg(sum / double(v.size()));
}

}  // namespace magcal::test
