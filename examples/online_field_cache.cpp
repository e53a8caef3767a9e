// Example (c): the online calibrator fed with the model field from
// CachedReferenceField, which re-evaluates the model only when the position or
// date has moved enough to change the field by more than 10 nT.
//   example_online_field_cache LOG.csv
// Exit 0 if it calibrates and its heading, once trusted, agrees with the log's
// reference heading (RMS within the budget below), 1 otherwise.
#include "sample_log.hpp"

#include <magcal/field_cache.hpp>
#include <magcal/heading.hpp>
#include <magcal/online_calibrator.hpp>
#include <magcal/version.hpp>  // MAGCAL_MODEL_DIR

#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  using namespace magcal;
  if (argc != 2) return std::fprintf(stderr, "usage: example_online_field_cache LOG.csv\n"), 2;
  try {
    CachedReferenceField field(ReferenceField::load("wmm2025", {MAGCAL_MODEL_DIR}), 10.0);
    OnlineCalibrator<double> calibrator;  // default settings (online_calibrator.hpp)
    double sum2 = 0;
    long trusted = 0, rows = 0;
    for (const LogRow& r : read_log(argv[1])) {
      ++rows;
      const FieldValue& f = field.evaluate(r.decimal_year, r.lat_deg, r.lon_deg, r.alt_m);
      Sample<double> s;
      s.time_s = r.time_s;
      s.mag_raw_uT = Eigen::Vector3d(r.mag_uT[0], r.mag_uT[1], r.mag_uT[2]);  // µT
      s.q_nb = Eigen::Quaterniond(r.q_wxyz[0], r.q_wxyz[1], r.q_wxyz[2], r.q_wxyz[3]);
      s.field_ned_uT = f.ned_uT();
      for (const OnlineEvent<double>& e : calibrator.update(s))
        std::printf("%6.2f s %-12s %.90s\n", e.time_s, to_string(e.kind), e.reason());
      if (calibrator.heading_trusted()) {
        const double e = heading_error(calibrator.apply(s.mag_raw_uT), s.q_nb, deg_to_rad(f.declination_deg));
        sum2 += e * e;
        ++trusted;
      }
    }
    // Budget: as example_batch_fit (2.3° RMS; measured 2.19° here, from the
    // first calibration at 33.5 s on): limit 3°. It must be trusted for at least
    // a quarter of the log (measured 44 %). At a fixed place the cache evaluates
    // the model once.
    const double rms_deg = trusted > 0 ? rad_to_deg(std::sqrt(sum2 / static_cast<double>(trusted))) : HUGE_VAL;
    std::printf("trusted %ld of %ld samples, heading RMS error %.2f deg (limit 3), model evaluated %zu times\n",
                trusted, rows, rms_deg, field.evaluations());
    return trusted > rows / 4 && rms_deg <= 3.0 && field.evaluations() == 1 ? 0 : 1;
  } catch (const ReferenceFieldError& e) {
    return std::fprintf(stderr, "model: %s\n", e.what()), 1;
  }
}
