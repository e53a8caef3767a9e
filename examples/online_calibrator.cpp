// The README's online-calibrator example (built and run by ctest).
#include <magcal/online_calibrator.hpp>
#include <magcal/simulate.hpp>

#include <cstdio>

int main() {
  using namespace magcal;
  // A recorded or live stream: here a simulated 60 s tumble at 25 Hz (raw µT, attitude q_nb).
  SimConfig sim;
  sim.trajectory = default_trajectory(Scenario::tumble);
  sim.trajectory.rate_hz = 25;
  const Eigen::Vector3d field_ned_uT(16.0, 1.5, 50.0);  // model field N, E, D (µT)
  const SimLog log = simulate(sim, field_ned_uT, 1);

  OnlineConfig<double> cfg;
  cfg.field_ned_uT = field_ned_uT;  // fixed reference field (or pass one per Sample)
  OnlineCalibrator<double> calibrator(cfg);
  for (const SimSample& s : log.samples) {
    for (const OnlineEvent<double>& e : calibrator.update(s.time_s, s.mag_raw_uT, s.q_ref, true))
      std::printf("%6.2f s %-20s %s\n", e.time_s, to_string(e.kind), e.reason());
    if (calibrator.heading_trusted()) {
      const Eigen::Vector3d h_body_uT = calibrator.apply(s.mag_raw_uT);  // calibrated field, body (µT)
      const double sigma_deg = calibrator.expected_heading_sigma_deg();  // its heading's 1σ, for the filter
      (void)h_body_uT, (void)sigma_deg;  // ... heading_from_field(h_body_uT, s.q_ref, declination_rad)
    }
  }
  std::printf("state %s, bias %.2f %.2f %.2f uT, expected heading sigma %.2f deg\n", to_string(calibrator.state()),
              calibrator.calibration().bias_uT.x(), calibrator.calibration().bias_uT.y(),
              calibrator.calibration().bias_uT.z(), calibrator.expected_heading_sigma_deg());
  return calibrator.has_calibration() ? 0 : 1;
}
