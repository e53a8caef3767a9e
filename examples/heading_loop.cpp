// Example (a): a navigation loop. Load the calibration (params.json from
// `magcal calibrate` or example_batch_fit), then for every raw reading and
// attitude: calibrated field → tilt-compensated, declination-corrected heading,
// and the heading's expected σ at the device's tilt (what a filter weighs it by).
//   example_heading_loop PARAMS.json LOG.csv
// Exit 0 if the heading agrees with the log's reference heading (RMS within the
// budget below), 1 otherwise or if the file is refused.
#include "sample_log.hpp"

#include <magcal/calibration.hpp>
#include <magcal/heading.hpp>
#include <magcal/params_json.hpp>  // component magcal::json
#include <magcal/reference_field.hpp>
#include <magcal/version.hpp>      // MAGCAL_MODEL_DIR

#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  using namespace magcal;
  if (argc != 3) return std::fprintf(stderr, "usage: example_heading_loop PARAMS.json LOG.csv\n"), 2;
  try {
    const ParamsDoc doc = read_params(argv[1]);  // validated: a singular soft iron, a NaN... throw
    if (!doc.passed) return std::fprintf(stderr, "%s: failed its quality checks\n", argv[1]), 1;
    const Calibration<double> cal = calibration_of(doc);
    const ReferenceField model = ReferenceField::load("wmm2025", {MAGCAL_MODEL_DIR});

    double sum2 = 0, sum_z2 = 0;
    long n = 0;
    for (const LogRow& r : read_log(argv[2])) {
      // Declination where the device is (for a moving vehicle see example (c)).
      const double decl_rad = deg_to_rad(model.evaluate(r.decimal_year, r.lat_deg, r.lon_deg, r.alt_m).declination_deg);
      const Eigen::Vector3d h_body_uT = cal.apply(Eigen::Vector3d(r.mag_uT[0], r.mag_uT[1], r.mag_uT[2]));
      // Only the tilt of the attitude (pitch, roll) enters: the heading is the magnetometer's.
      const double heading_deg =
          rad_to_deg(heading_from_field(h_body_uT, deg_to_rad(r.pitch_deg), deg_to_rad(r.roll_deg), decl_rad));
      const double err_deg = std::remainder(heading_deg - r.heading_deg, 360.0);
      // Expected heading error (1σ) at this tilt: the calibration's envelope with the
      // per-sample terms of its data (-1 when the params file has no envelope).
      const double tilt_deg = rad_to_deg(std::acos(std::cos(deg_to_rad(r.pitch_deg)) * std::cos(deg_to_rad(r.roll_deg))));
      const double sigma_deg = doc.envelope ? doc.envelope->expected_sigma_at(tilt_deg) : -1.0;
      if (sigma_deg > 0) sum_z2 += (err_deg / sigma_deg) * (err_deg / sigma_deg);
      sum2 += err_deg * err_deg;
      ++n;
    }
    // Budget (data/samples log): as example_batch_fit, 2.3° RMS expected (measured
    // 2.15°), limit 3°; without the calibration (identity) the RMS is 55°.
    const double rms_deg = n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : HUGE_VAL;
    std::printf("%ld readings, heading RMS error %.2f deg against the reference (limit 3), error / expected sigma "
                "RMS %.2f\n", n, rms_deg, n > 0 ? std::sqrt(sum_z2 / static_cast<double>(n)) : 0.0);
    return rms_deg <= 3.0 ? 0 : 1;
  } catch (const ParamsError& e) {  // FILE:LINE:COLUMN: what was expected
    return std::fprintf(stderr, "%s\n", e.located().c_str()), 1;
  } catch (const ReferenceFieldError& e) {
    return std::fprintf(stderr, "model: %s\n", e.what()), 1;
  }
}
