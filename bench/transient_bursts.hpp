#pragma once
// Transient disturbances for the disturbed-calibration benchmark (bench_accuracy,
// issue #5) and its regression test (tests/test_robust_fit.cpp): one definition, so
// the test replays exactly the benchmark's bursts.
#include "magcal/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace magcal::bench {

/// Transient disturbances on `fraction` of a walk of `duration_s`: whole 1 s slots
/// drawn without replacement (partial Fisher-Yates with `rng`), each an extra
/// world-fixed field of `magnitude_uT` in a uniformly random direction (walking
/// past a car).
inline std::vector<Disturbance> transient_bursts(double duration_s, double fraction, double magnitude_uT,
                                                 SimRng& rng) {
  const int slots = static_cast<int>(std::floor(duration_s));
  std::vector<int> idx(static_cast<std::size_t>(slots));
  for (int i = 0; i < slots; ++i) idx[static_cast<std::size_t>(i)] = i;
  const int n = static_cast<int>(std::lround(fraction * slots));
  std::vector<Disturbance> out;
  for (int k = 0; k < n; ++k) {
    const int j = k + static_cast<int>(rng.uniform() * double(slots - k));
    std::swap(idx[static_cast<std::size_t>(k)], idx[static_cast<std::size_t>(std::min(j, slots - 1))]);
    Eigen::Vector3d dir;
    do {
      dir = Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    } while (!(dir.norm() > 0.1 && dir.norm() <= 1.0));
    Disturbance d;
    d.t_start_s = double(idx[static_cast<std::size_t>(k)]);
    d.duration_s = 1.0;
    d.field_uT = magnitude_uT * dir.normalized();
    out.push_back(d);
  }
  return out;
}

}  // namespace magcal::bench
