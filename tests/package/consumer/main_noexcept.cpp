// Math-only use, compiled with -fno-exceptions: the core headers must not throw.
#include <magcal/calibration.hpp>
#include <magcal/frames.hpp>
#include <magcal/heading.hpp>
#include <magcal/sample.hpp>
#include <magcal/status.hpp>

#include <cstdio>

int main() {
  using namespace magcal;
  Sample<float> s;
  s.field_ned_uT = Vector3<float>(16.3f, 0.0f, 52.6f);
  s.q_nb = quaternion_from_euler(EulerAngles<float>{deg_to_rad(45.0f), 0.0f, 0.0f});
  s.mag_raw_uT = s.field_body_uT();
  const Calibration<float> c = Calibration<float>::identity();
  const float err = heading_error(c.apply(s.mag_raw_uT), s.q_nb, 0.0f);
  std::printf("heading error %.6f rad, status %s\n", static_cast<double>(err), to_string(Status::ok));
  return std::abs(err) < 1e-5f ? 0 : 1;
}
