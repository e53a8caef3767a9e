// The reference tilt-noise estimate (quality.hpp estimate_reference_tilt(), used by
// calibrate.hpp solve_and_judge()): how often it fires and what it does to the
// calibration, with tilt noise in the reference and without it but with unequal
// noise on the magnetometer's axes (what the estimate must not mistake for tilt
// noise; its bound assumes per-axis noise variances within a factor 2).
//
// Usage: bench_tilt_estimate [--seeds N (20)] [--markdown]
// Walks: simulate.hpp's default dangling (70° turn, 20° swing), pocket (70° turn,
// pitch 80° ± 20°) and hand-held (90° corners, 20° tilt) walks at Calgary, random
// sensor errors, 0.3 µT noise, reference heading noise 1°; each calibrated with
// calibrate() and default settings, once with the estimate (the default) and once
// without it (CalibrationPrior::estimate_reference_tilt = false). Heading error of a
// calibration: RMS over 324 attitudes (heading every 10°, pitch and roll −20°, 0,
// 20°) of the heading of the calibrated noise-free reading against the true one.
#include "magcal/calibrate.hpp"
#include "magcal/simulate.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

using namespace magcal;

namespace {

const Eigen::Vector3d kField(15.832, 3.760, 52.728);  // µT NED: WMM2025 at Calgary, 1100 m, mid-2026

struct Condition {
  const char* label;
  double tilt_noise_deg;  // reference pitch/roll white noise (1σ)
  int axis;               // axis with the larger noise (0 x, 1 y, 2 z; -1: all equal)
  double sigma_ratio;     // its noise σ over the others' 0.3 µT
};

// RMS heading error (°) of `cal` over the hand-held attitudes, for the sensor `truth`
// (coverage.hpp heading_difference()).
double heading_rms_deg(const Calibration<double>& cal, const Calibration<double>& truth) {
  double s2 = 0;
  int n = 0;
  for (int h = 0; h < 360; h += 10)
    for (int p = -20; p <= 20; p += 20)
      for (int r = -20; r <= 20; r += 20) {
        const Quaternion<double> q = quaternion_from_euler(
            EulerAngles<double>{deg_to_rad(double(h)), deg_to_rad(double(p)), deg_to_rad(double(r))});
        const double e = heading_difference(cal, truth, q, Vector3<double>(kField));
        s2 += e * e;
        ++n;
      }
  return rad_to_deg(std::sqrt(s2 / n));
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 20;
  bool markdown = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--markdown")) markdown = true;
    else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc && std::atoi(argv[i + 1]) > 0) seeds = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--seeds N] [--markdown]\n", argv[0]);
      return 2;
    }
  }
  const Condition conditions[] = {
      {"no tilt noise, equal axis noise", 0.0, -1, 1.0},
      {"tilt noise 0.5°", 0.5, -1, 1.0},
      {"tilt noise 1°", 1.0, -1, 1.0},
      {"no tilt noise, x noise 1.5×", 0.0, 0, 1.5},
      {"no tilt noise, x noise 2×", 0.0, 0, 2.0},
      {"no tilt noise, x noise 3×", 0.0, 0, 3.0},
      {"no tilt noise, z noise 1.5×", 0.0, 2, 1.5},
      {"no tilt noise, z noise 2×", 0.0, 2, 2.0},
      {"no tilt noise, z noise 3×", 0.0, 2, 3.0},
  };
  const Scenario scenarios[] = {Scenario::dangling, Scenario::pocket, Scenario::handheld};
  const char* names[] = {"dangling", "pocket", "hand-held"};

  std::printf("%s./build/bench/bench_tilt_estimate --seeds %d%s%s\n\n", markdown ? "`" : "", seeds,
              markdown ? " --markdown" : "", markdown ? "`" : "");
  if (markdown) {
    std::printf("| condition | walk | estimate fired | mean estimate when fired (°) | heading RMS, estimate (°) | "
                "heading RMS, no estimate (°) |\n|---|---|---:|---:|---:|---:|\n");
  } else {
    std::printf("%-32s %-10s %8s %10s %10s %10s\n", "condition", "walk", "fired", "estimate", "rms auto", "rms off");
  }
  for (const Condition& c : conditions) {
    for (int k = 0; k < 3; ++k) {
      int fired = 0;
      double est_sum = 0, on_sum = 0, off_sum = 0;
      for (int seed = 1; seed <= seeds; ++seed) {
        SimConfig sc;
        sc.trajectory = default_trajectory(scenarios[k]);
        sc.reference.attitude_noise_deg = c.tilt_noise_deg;
        const SimLog log = simulate(sc, kField, static_cast<std::uint64_t>(seed));
        std::vector<Sample<double>> v = to_samples<double>(log);
        if (c.axis >= 0) {  // extra white noise on one axis: σ = ratio × the simulated 0.3 µT
          std::mt19937_64 rng(static_cast<std::uint64_t>(1000 + seed));
          std::normal_distribution<double> nd(0.0, log.sensor.noise_uT * std::sqrt(c.sigma_ratio * c.sigma_ratio - 1));
          for (Sample<double>& s : v) s.mag_raw_uT(c.axis) += nd(rng);
        }
        CalibrateConfig<double> cfg;
        const CalibrationVerdict<double> on = calibrate(v, cfg);
        cfg.fit.prior.estimate_reference_tilt = false;
        const CalibrationVerdict<double> off = calibrate(v, cfg);
        if (on.reference_tilt_estimated) {
          ++fired;
          est_sum += on.reference_tilt_sigma_deg;
        }
        const Calibration<double> truth = log.truth_calibration();
        on_sum += heading_rms_deg(on.fit.calibration, truth);
        off_sum += heading_rms_deg(off.fit.calibration, truth);
      }
      const std::string f = std::to_string(fired) + "/" + std::to_string(seeds);
      char est[32] = "—";
      if (fired) std::snprintf(est, sizeof est, "%.2f", est_sum / fired);
      if (markdown)
        std::printf("| %s | %s | %s | %s | %.2f | %.2f |\n", c.label, names[k], f.c_str(), est, on_sum / seeds,
                    off_sum / seeds);
      else
        std::printf("%-32s %-10s %8s %10s %10.2f %10.2f\n", c.label, names[k], f.c_str(), est, on_sum / seeds,
                    off_sum / seeds);
    }
  }
  return 0;
}
