// Uses the full library, including the reference-field wrapper (GeographicLib)
// and the model directory the package exports (MAGCAL_MODEL_DIR).
#include <magcal/magcal.hpp>
#include <magcal/version.hpp>

#include <cmath>
#include <cstdio>
#include <vector>

int main() {
  using namespace magcal;
  const Vector3<double> ned(16.3, 0.0, 52.6);
  const Vector3<double> b = rotation_ned_to_body(deg_to_rad(30.0), 0.1, -0.2) * ned;
  const double psi = rad_to_deg(heading_from_field(b, 0.1, -0.2, 0.0));
  // WMM2025 at Calgary, 2026-06-01: declination 13.36° E (data/samples/README.md).
  const FieldValue f = ReferenceField::load("wmm2025", {MAGCAL_MODEL_DIR}).evaluate(2026.4137, 51.08, -114.13, 1100.0);
  std::printf("magcal %s, heading %.6f, wmm2025 from %s: declination %.2f deg\n", MAGCAL_VERSION, psi,
              MAGCAL_MODEL_DIR, f.declination_deg);
  // The heavy templates (from magcal::precompiled in consumer_precompiled): an empty
  // log is refused, one sample leaves the online calibrator collecting.
  const CalibrationVerdict<double> v = calibrate(std::vector<Sample<double>>{}, CalibrateConfig<double>{});
  OnlineConfig<double> online_config;
  online_config.field_ned_uT = ned;
  OnlineCalibrator<double> online(online_config);
  online.update(0.0, b, Quaternion<double>::Identity(), true);
  const bool heavy_ok = !v.passed() && online.state() == OnlineState::collecting && online.samples() == 1;
  return std::abs(psi - 30.0) < 1e-9 && std::abs(f.declination_deg - 13.36) < 0.01 && heavy_ok ? 0 : 1;
}
