// CachedReferenceField vs ReferenceField on simulated walks and drives: model
// evaluations scale with distance travelled, not with the number of samples.
// Prints a table (and the command that made it). Not part of the test suite.
//
// Run: cmake --build build --target bench_field_cache && build/bench/bench_field_cache data/magnetic
#include <magcal/field_cache.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>

namespace {

struct Row {
  double distance_km, rate_hz, speed_m_s;
  long samples;
  std::size_t evaluations;
  double worst_nT, ns_cached, ns_direct;
};

// A straight path north-east from 48°N 11°E at 500 m, 2026.0.
Row run(const magcal::ReferenceField& f, double distance_km, double speed_m_s, double rate_hz) {
  constexpr double deg = 3.14159265358979323846 / 180.0;
  const long samples = std::lround(distance_km * 1e3 / speed_m_s * rate_hz);
  auto point = [&](long i, double& t, double& lat, double& lon) {
    const double s_km = distance_km * static_cast<double>(i) / static_cast<double>(samples);
    t = 2026.0 + s_km * 1e3 / speed_m_s / (365.25 * 86400.0);
    lat = 48.0 + s_km * std::sqrt(0.5) / 111.13;
    lon = 11.0 + s_km * std::sqrt(0.5) / (111.32 * std::cos(lat * deg));
  };
  magcal::CachedReferenceField cache(f, 10.0);
  double sink = 0, t = 0, lat = 0, lon = 0;
  auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i <= samples; ++i) {
    point(i, t, lat, lon);
    sink += cache.evaluate(t, lat, lon, 500.0).total_nT;
  }
  auto t1 = std::chrono::steady_clock::now();
  double worst = 0;
  for (long i = 0; i <= samples; ++i) {
    point(i, t, lat, lon);
    worst = std::fmax(worst, (cache.evaluate(t, lat, lon, 500.0).ned_nT - f.evaluate(t, lat, lon, 500.0).ned_nT).norm());
  }
  auto t2 = std::chrono::steady_clock::now();
  const long direct_n = std::min(samples + 1, 20000L);
  for (long i = 0; i < direct_n; ++i) {
    point(i, t, lat, lon);
    sink += f.evaluate(t, lat, lon, 500.0).total_nT;
  }
  auto t3 = std::chrono::steady_clock::now();
  if (sink == 42) std::puts("");
  const auto ns = [](auto d) { return std::chrono::duration<double, std::nano>(d).count(); };
  return {distance_km, rate_hz, speed_m_s, samples + 1, cache.evaluations(), worst,
          ns(t1 - t0) / static_cast<double>(samples + 1), ns(t3 - t2) / static_cast<double>(direct_n)};
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : "data/magnetic";
  const magcal::ReferenceField wmm = magcal::ReferenceField::load("wmm2025", {dir});
  std::printf("# bench_field_cache %s   (wmm2025, tolerance 10 nT, default bounds)\n", dir.c_str());
  std::printf("%11s %8s %9s %9s %12s %10s %12s %12s\n", "distance_km", "rate_Hz", "speed_m/s", "samples",
              "evaluations", "worst_nT", "ns/call", "ns/direct");
  for (const auto& [d, v, r] : {std::tuple{1.0, 1.4, 10.0}, std::tuple{1.0, 1.4, 100.0}, std::tuple{5.0, 1.4, 10.0},
                                std::tuple{5.0, 1.4, 100.0}, std::tuple{20.0, 1.4, 10.0}, std::tuple{20.0, 15.0, 100.0},
                                std::tuple{100.0, 30.0, 10.0}}) {
    const Row row = run(wmm, d, v, r);
    std::printf("%11.1f %8.0f %9.1f %9ld %12zu %10.3f %12.1f %12.1f\n", row.distance_km, row.rate_hz, row.speed_m_s,
                row.samples, row.evaluations, row.worst_nT, row.ns_cached, row.ns_direct);
  }
}
