// Per-sample cost of the online calibrator (Google Benchmark), with its parts for
// comparison within one run: OnlineCalibrator::update in the monitoring state and
// in the collecting state (fixed, cached reference field), one IncrementalQR row
// update per model, one candidate solve (solve_and_judge()), one rotation, one CachedReferenceField hit and one uncached
// model evaluation.
//
// Usage: bench_online [--benchmark_filter=REGEX] [--benchmark_min_time=0.2]
// Samples: a simulated tumble (simulate.hpp, 25 Hz, 120 s, random sensor errors),
// replayed in a loop; the replay time is shifted so that time never goes back.
#include "magcal/calibrate.hpp"
#include "magcal/field_cache.hpp"
#include "magcal/lsq_solver.hpp"
#include "magcal/online_calibrator.hpp"
#include "magcal/simulate.hpp"

#include <benchmark/benchmark.h>

#include <string>
#include <vector>

using namespace magcal;

namespace {

const Eigen::Vector3d kField(16.0, 1.5, 50.0);  // µT, NED

const SimLog& walk() {
  static const SimLog log = [] {
    SimConfig c;
    c.trajectory = default_trajectory(Scenario::tumble);
    c.trajectory.duration_s = 120;
    c.trajectory.rate_hz = 25;
    return simulate(c, kField, 3);
  }();
  return log;
}

template <class S> const std::vector<Sample<S>>& samples() {
  static const std::vector<Sample<S>> s = to_samples<S>(walk());
  return s;
}

// Monitoring: started from the true calibration, no refinement (the steady state);
// the _no_time_offset variant without the time-offset estimate (its share).
template <class S, bool kTimeOffset = true> void BM_update_monitoring(benchmark::State& state) {
  const std::vector<Sample<S>>& v = samples<S>();
  OnlineConfig<S> cfg;
  cfg.refine = false;
  cfg.estimate_time_offset = kTimeOffset;
  cfg.field_ned_uT = kField.cast<S>();
  OnlineCalibrator<S> oc(cfg, walk().truth_calibration().cast<S>());
  std::size_t i = 0;
  S offset = 0;
  for (auto _ : state) {
    const Sample<S>& s = v[i];
    benchmark::DoNotOptimize(oc.update(s.time_s + offset, s.mag_raw_uT, s.q_nb, true));
    if (++i == v.size()) { i = 0; offset += S(130); }
  }
  state.counters["state_monitoring"] = oc.state() == OnlineState::monitoring ? 1 : 0;
}
BENCHMARK_TEMPLATE(BM_update_monitoring, double);
BENCHMARK_TEMPLATE(BM_update_monitoring, float);
BENCHMARK_TEMPLATE(BM_update_monitoring, double, false)->Name("BM_update_monitoring_no_time_offset<double>");
BENCHMARK_TEMPLATE(BM_update_monitoring, float, false)->Name("BM_update_monitoring_no_time_offset<float>");

// Collecting: a calibrator that never reaches coverage (solves disabled by an
// unreachable heading span), so every iteration is selection + accumulation.
template <class S> void BM_update_collecting(benchmark::State& state) {
  const std::vector<Sample<S>>& v = samples<S>();
  OnlineConfig<S> cfg;
  cfg.fit.coverage.min_heading_span_deg = S(1000);  // never solve: measure the per-sample path
  cfg.field_ned_uT = kField.cast<S>();
  cfg.max_samples_per_bin = 65535;                  // every sample accepted (worst case)
  OnlineCalibrator<S> oc(cfg);
  std::size_t i = 0;
  S offset = 0;
  for (auto _ : state) {
    const Sample<S>& s = v[i];
    benchmark::DoNotOptimize(oc.update(s.time_s + offset, s.mag_raw_uT, s.q_nb, true));
    if (++i == v.size()) { i = 0; offset += S(130); }
  }
  state.counters["accepted_fraction"] = double(oc.accepted_samples()) / double(oc.samples());
}
BENCHMARK_TEMPLATE(BM_update_collecting, double);
BENCHMARK_TEMPLATE(BM_update_collecting, float);

// Collecting with the default selection (per-bin cap 20): most samples rejected by the bins.
template <class S> void BM_update_collecting_binned(benchmark::State& state) {
  const std::vector<Sample<S>>& v = samples<S>();
  OnlineConfig<S> cfg;
  cfg.fit.coverage.min_heading_span_deg = S(1000);
  cfg.field_ned_uT = kField.cast<S>();
  OnlineCalibrator<S> oc(cfg);
  std::size_t i = 0;
  S offset = 0;
  for (auto _ : state) {
    const Sample<S>& s = v[i];
    benchmark::DoNotOptimize(oc.update(s.time_s + offset, s.mag_raw_uT, s.q_nb, true));
    if (++i == v.size()) { i = 0; offset += S(130); }
  }
  state.counters["accepted_fraction"] = double(oc.accepted_samples()) / double(oc.samples());
}
BENCHMARK_TEMPLATE(BM_update_collecting_binned, double);

// The whole accumulator (all five models' QR updates + coverage) per sample.
template <class S> void BM_accumulator_add(benchmark::State& state) {
  const std::vector<Sample<S>>& v = samples<S>();
  CalibrationAccumulator<S> acc;
  std::size_t i = 0;
  for (auto _ : state) {
    acc.add(v[i]);
    benchmark::ClobberMemory();
    if (++i == v.size()) i = 0;
  }
}
BENCHMARK_TEMPLATE(BM_accumulator_add, double);

// The accumulator restricted to what the automatic choice reads (affine, diagonal,
// bias: models_needed(FitOptions{})), as the online calibrator uses it by default.
template <class S> void BM_accumulator_add_auto(benchmark::State& state) {
  const std::vector<Sample<S>>& v = samples<S>();
  CalibrationAccumulator<S> acc(models_needed(FitOptions<S>()));
  std::size_t i = 0;
  for (auto _ : state) {
    acc.add(v[i]);
    benchmark::ClobberMemory();
    if (++i == v.size()) i = 0;
  }
}
BENCHMARK_TEMPLATE(BM_accumulator_add_auto, double);

// One candidate of the online calibrator (OnlineCalibrator::attempt(), at most one
// per solve_interval_s): solve_and_judge() on a filled accumulator, the quality pass
// over the stored samples (store_capacity). The samples: a 60 s pocket walk (70° turn, 40° swing)
// with the simulator's 0.5° of reference tilt noise, where the residuals' estimate
// fires and the candidate is solved and judged twice; with_estimate = false turns
// the estimate off (CalibrationPrior::estimate_reference_tilt), one solve.
template <bool with_estimate> void BM_candidate(benchmark::State& state) {
  static const std::vector<Sample<double>> v = [] {
    SimConfig c;
    c.trajectory = default_trajectory(Scenario::pocket);
    c.trajectory.heading_turn_deg = 70;
    c.trajectory.swing_deg = 40;
    c.trajectory.duration_s = 60;
    c.trajectory.rate_hz = 25;
    return to_samples<double>(simulate(c, kField, 1));
  }();
  OnlineConfig<double> cfg;
  cfg.fit.prior.estimate_reference_tilt = with_estimate;
  CalibrationAccumulator<double> acc(models_needed(cfg.fit));
  for (const Sample<double>& s : v) acc.add(s);
  // The calibrator checks candidates on at most store_capacity samples spread over the walk.
  std::vector<Sample<double>> store;
  const std::size_t stride = (v.size() + cfg.store_capacity - 1) / cfg.store_capacity;
  for (std::size_t i = 0; i < v.size(); i += stride) store.push_back(v[i]);
  bool estimated = false;
  for (auto _ : state) {
    const CalibrationVerdict<double> verdict =
        solve_and_judge([&acc](const FitOptions<double>& fo) { return acc.solve(fo); }, cfg.fit, cfg.limits,
                        quality_pass_over(store));
    estimated = verdict.reference_tilt_estimated;
    benchmark::DoNotOptimize(verdict.fit.calibration.bias_uT.data());
  }
  state.counters["samples"] = double(v.size());
  state.counters["checked"] = double(store.size());
  state.counters["tilt_estimated"] = estimated ? 1 : 0;
}
BENCHMARK_TEMPLATE(BM_candidate, true)->Name("BM_candidate/tilt_estimate")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_candidate, false)->Name("BM_candidate/no_tilt_estimate")->Unit(benchmark::kMicrosecond);

// One IncrementalQR row update with the model's shape (P unknowns, K right-hand sides).
template <int P, int K> void BM_qr_row(benchmark::State& state) {
  IncrementalQR<double, P, K> qr;
  Eigen::Matrix<double, P, 1> a = Eigen::Matrix<double, P, 1>::Random();
  Eigen::Matrix<double, K, 1> y = Eigen::Matrix<double, K, 1>::Random();
  for (auto _ : state) {
    qr.add_row(a, y);
    a(0) += 1e-3;
    benchmark::ClobberMemory();
  }
}
BENCHMARK_TEMPLATE(BM_qr_row, 4, 3)->Name("BM_qr_row/affine_4x3");
BENCHMARK_TEMPLATE(BM_qr_row, 2, 1)->Name("BM_qr_row/diagonal_axis_2x1");
BENCHMARK_TEMPLATE(BM_qr_row, 1, 3)->Name("BM_qr_row/bias_1x3");
BENCHMARK_TEMPLATE(BM_qr_row, 4, 1)->Name("BM_qr_row/sphere_4x1");
BENCHMARK_TEMPLATE(BM_qr_row, 9, 1)->Name("BM_qr_row/ellipsoid_9x1");

// One rotation of the model field into the body frame (Sample::field_body_uT()).
void BM_rotation(benchmark::State& state) {
  const std::vector<Sample<double>>& v = samples<double>();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(v[i].field_body_uT());
    if (++i == v.size()) i = 0;
  }
}
BENCHMARK(BM_rotation);

ReferenceField model() { return ReferenceField::load("wmm2025", {std::string(MAGCAL_BENCH_DATA_DIR) + "/magnetic"}); }

// A CachedReferenceField hit: a walker moving 1.4 m/s at 50 Hz (2.8 cm per call).
void BM_cached_field_hit(benchmark::State& state) {
  CachedReferenceField cache(model(), 10.0);
  double lat = 51.08;
  (void)cache.evaluate(2026.5, lat, -114.13, 1100.0);
  for (auto _ : state) {
    lat += 2.5e-7;
    if (lat > 51.0801) lat = 51.08;
    benchmark::DoNotOptimize(cache.evaluate(2026.5, lat, -114.13, 1100.0));
  }
  state.counters["evaluations"] = double(cache.evaluations());
}
BENCHMARK(BM_cached_field_hit);

// One uncached model evaluation (WMM2025, degree 12).
void BM_model_evaluate(benchmark::State& state) {
  const ReferenceField f = model();
  double lat = 51.08;
  for (auto _ : state) {
    lat += 1e-6;
    benchmark::DoNotOptimize(f.evaluate(2026.5, lat, -114.13, 1100.0));
  }
}
BENCHMARK(BM_model_evaluate);

}  // namespace

BENCHMARK_MAIN();
