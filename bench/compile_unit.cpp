// The translation unit of the compile-time benchmark (scripts/bench_compile.sh):
// what navigation code that uses magcal compiles. It includes the umbrella header
// and calls the online calibrator and the batch verdict (fit + quality checks).
#include <magcal/magcal.hpp>

#include <vector>

int main() {
  using namespace magcal;
  OnlineConfig<double> config;
  config.field_ned_uT = Vector3<double>(16.0, 1.5, 50.0);  // model field N, E, D (µT)
  OnlineCalibrator<double> online(config);
  const OnlineEvents<double>& events =
      online.update(0.0, Vector3<double>(20.0, 3.0, 48.0), Quaternion<double>::Identity(), true);
  std::vector<Sample<double>> samples(30);
  const CalibrationVerdict<double> verdict = calibrate(samples, CalibrateConfig<double>{});
  return (events.empty() ? 0 : 1) + (verdict.passed() ? 2 : 0);
}
