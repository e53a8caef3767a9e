// Example (d): a device build, compiled with -fno-exceptions and in float: the
// online calibrator and the heading, with the reference field given as numbers
// (e.g. stored at the factory or sent by the phone app). The model evaluation
// itself (reference_field.hpp, field_cache.hpp) needs exceptions, since
// GeographicLib throws; so does the params file (params_json.hpp).
//   example_device_noexcept LOG.csv
// Exit 0 if it calibrates and its trusted heading agrees with the log's
// reference heading (RMS within the budget below), 1 otherwise.
#include "sample_log.hpp"

#include <magcal/heading.hpp>
#include <magcal/online_calibrator.hpp>

#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  using namespace magcal;
  if (argc != 2) return std::fprintf(stderr, "usage: example_device_noexcept LOG.csv\n"), 2;
  // WMM2025 at the log's place and date (data/samples/README.md), N, E, D in µT.
  OnlineConfig<float> cfg;
  cfg.field_ned_uT = Vector3<float>(15.832f, 3.760f, 52.728f);
  const float declination_rad = deg_to_rad(13.359f);
  OnlineCalibrator<float> calibrator(cfg);

  float sum2 = 0;
  long trusted = 0, rows = 0;
  for (const LogRow& r : read_log(argv[1])) {  // on a device: the sensor and attitude filter callbacks
    ++rows;
    const Vector3<float> raw_uT(static_cast<float>(r.mag_uT[0]), static_cast<float>(r.mag_uT[1]),
                                static_cast<float>(r.mag_uT[2]));
    const Quaternion<float> q_nb(static_cast<float>(r.q_wxyz[0]), static_cast<float>(r.q_wxyz[1]),
                                 static_cast<float>(r.q_wxyz[2]), static_cast<float>(r.q_wxyz[3]));
    for (const OnlineEvent<float>& e : calibrator.update(static_cast<float>(r.time_s), raw_uT, q_nb, true))
      std::printf("%6.2f s %-12s %.90s\n", static_cast<double>(e.time_s), to_string(e.kind), e.reason());
    if (calibrator.heading_trusted()) {
      const float heading_deg = rad_to_deg(heading_from_field(calibrator.apply(raw_uT), q_nb, declination_rad));
      const float err_deg = std::remainder(heading_deg - static_cast<float>(r.heading_deg), 360.0f);
      sum2 += err_deg * err_deg;
      ++trusted;
    }
  }
  // Budget: as example_online_field_cache (2.3° RMS expected, measured 2.19°,
  // limit 3°); float arithmetic changes the result by < 0.01°.
  const float rms_deg = trusted > 0 ? std::sqrt(sum2 / static_cast<float>(trusted)) : HUGE_VALF;
  std::printf("trusted %ld of %ld samples, heading RMS error %.2f deg (limit 3)\n", trusted, rows,
              static_cast<double>(rms_deg));
  return trusted > rows / 4 && rms_deg <= 3.0f ? 0 : 1;
}
