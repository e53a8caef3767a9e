// CachedReferenceField: the gradient bounds hold, the cached value stays within
// tolerance of a fresh evaluation, evaluations scale with distance travelled,
// and a cache hit does not allocate.
#include "alloc_counter.hpp"
#include "test_support.hpp"

#include <magcal/field_cache.hpp>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <sstream>

// The counting global allocator is in test_alloc_counter.cpp (shared).

using magcal::CachedReferenceField;
using magcal::FieldChangeBounds;
using magcal::ReferenceField;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

ReferenceField load(const char* name) {
  return ReferenceField::load(name, {(magcal::test::source_dir() / "data" / "magnetic").string()});
}

// The field vector in the earth-fixed (ECEF) frame.
Eigen::Vector3d ecef(const ReferenceField& f, double t, double lat, double lon, double h) {
  const Eigen::Vector3d n = f.evaluate(t, lat, lon, h).ned_nT;
  const double p = lat * kDeg, l = lon * kDeg;
  Eigen::Matrix3d r;  // columns: north, east, down in ECEF
  r << -std::sin(p) * std::cos(l), -std::sin(l), -std::cos(p) * std::cos(l),  //
      -std::sin(p) * std::sin(l), std::cos(l), -std::cos(p) * std::sin(l),    //
      std::cos(p), 0, -std::sin(p);
  return r * n;
}

struct Gradients {
  double horizontal = 0, vertical = 0, secular = 0;
};

Gradients measure(const ReferenceField& f, const std::vector<double>& times, double step_deg) {
  const double a = 6378.137, e2 = 0.00669437999014;
  Gradients g;
  for (double t : times)
    for (double lat = -89.9; lat <= 89.9 + 1e-9; lat += step_deg)
      for (double lon = -180; lon < 180; lon += step_deg) {
        const double s = std::sin(lat * kDeg);
        const double m_km = a * (1 - e2) / std::pow(1 - e2 * s * s, 1.5), n_km = a / std::sqrt(1 - e2 * s * s);
        const double d = 1e-3;
        const Eigen::Vector3d jn = (ecef(f, t, lat + d, lon, 0) - ecef(f, t, lat - d, lon, 0)) / (2 * d * kDeg * m_km);
        const Eigen::Vector3d je = (ecef(f, t, lat, lon + d, 0) - ecef(f, t, lat, lon - d, 0)) /
                                   (2 * d * kDeg * n_km * std::cos(lat * kDeg));
        const Eigen::Vector3d jv = (f.evaluate(t, lat, lon, 50).ned_nT - f.evaluate(t, lat, lon, -50).ned_nT) / 0.1;
        g.horizontal = std::fmax(g.horizontal, std::sqrt(jn.squaredNorm() + je.squaredNorm()));
        g.vertical = std::fmax(g.vertical, jv.norm());
        g.secular = std::fmax(g.secular, f.evaluate(t, lat, lon, 0).ned_rate_nT_per_year.norm());
      }
  return g;
}

}  // namespace

TEST_CASE("Default gradient bounds are at least 1.5x the measured maxima", "[field_cache]") {
  const FieldChangeBounds b;
  const Gradients w = measure(load("wmm2025"), {2025.0, 2030.0}, 5.0);
  std::vector<double> epochs;
  for (double t = 1900; t <= 2030; t += 10) epochs.push_back(t);
  epochs.push_back(1945.0);  // the largest secular variation in IGRF-14
  const Gradients i = measure(load("igrf14"), epochs, 5.0);
  WARN("measured (5 deg grid): WMM2025 " << w.horizontal << " nT/km, " << w.vertical << " nT/km, " << w.secular
                                         << " nT/yr; IGRF-14 " << i.horizontal << ", " << i.vertical << ", "
                                         << i.secular);
  CHECK(b.horizontal_nT_per_km >= 1.5 * std::fmax(w.horizontal, i.horizontal));
  CHECK(b.vertical_nT_per_km >= 1.5 * std::fmax(w.vertical, i.vertical));
  CHECK(b.secular_nT_per_year >= 1.5 * std::fmax(w.secular, i.secular));
  // and they are not absurdly loose (a bound 5x too large would waste evaluations)
  CHECK(b.horizontal_nT_per_km <= 5 * w.horizontal);
  CHECK(b.vertical_nT_per_km <= 5 * w.vertical);
}

TEST_CASE("Cached values stay within tolerance of fresh evaluations on random walks", "[field_cache]") {
  std::ostringstream summary;
  for (const char* name : {"wmm2025", "igrf14"}) {
    const ReferenceField f = load(name);
    for (double tol : {1.0, 10.0, 50.0}) {
      CachedReferenceField cache(f, tol);
      std::mt19937_64 rng(12345);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      double worst = 0;
      long n = 0;
      for (int walk = 0; walk < 40; ++walk) {
        // starts everywhere, a quarter of them within 1 deg of a pole
        double lat = walk % 4 == 0 ? (89.0 + u(rng)) * (walk % 8 == 0 ? 1 : -1) : std::asin(2 * u(rng) - 1) / kDeg;
        double lon = 360 * u(rng) - 180, h = 3000 * u(rng), t = f.min_year() + (f.max_year() - f.min_year()) * u(rng);
        cache.invalidate();
        const double scale_km = walk % 2 ? 0.05 : 1.0;  // walking or driving/flying steps
        for (int k = 0; k < 150; ++k, ++n) {
          const double dist_km = scale_km * u(rng), az = 2 * M_PI * u(rng);
          lat += dist_km * std::cos(az) / 111.0;
          lon += dist_km * std::sin(az) / (111.0 * std::fmax(std::cos(lat * kDeg), 1e-3));
          if (lat > 90) lat = 180 - lat, lon += 180;
          if (lat < -90) lat = -180 - lat, lon += 180;
          h += 20 * (u(rng) - 0.5);
          t += (u(rng) - 0.3) * 0.002;
          const Eigen::Vector3d cached = cache.evaluate(t, lat, lon, h).ned_nT;
          const Eigen::Vector3d fresh = f.evaluate(t, lat, lon, h).ned_nT;
          worst = std::fmax(worst, (cached - fresh).norm());
        }
      }
      INFO(name << " tol " << tol << ": worst " << worst << " nT, " << cache.evaluations() << " evaluations / " << n);
      CHECK(worst <= tol);
      CHECK(worst > 0.05 * tol);  // the walks do exercise the tolerance
      CHECK(cache.evaluations() < static_cast<std::size_t>(n));  // the cache does hit
      CHECK(cache.calls() == static_cast<std::size_t>(n));
      summary << name << " tol " << tol << " nT: worst " << worst << " nT, " << cache.evaluations() << "/" << n
              << " evaluated; ";
    }
  }
  WARN(summary.str());
}

TEST_CASE("Evaluations scale with distance travelled, not with samples", "[field_cache]") {
  const ReferenceField f = load("wmm2025");
  // Walk east at 1.4 m/s along 48 deg N for a given distance at a given sample rate.
  auto evaluations = [&](double distance_km, double rate_hz) {
    CachedReferenceField cache(f, 10.0);
    const double speed_km_s = 1.4e-3;
    const long samples = std::lround(distance_km / speed_km_s * rate_hz);
    for (long i = 0; i <= samples; ++i) {
      const double s_km = distance_km * static_cast<double>(i) / static_cast<double>(samples);
      const double t = 2026.0 + s_km / speed_km_s / (365.25 * 86400.0);
      (void)cache.evaluate(t, 48.0, 11.0 + s_km / (111.32 * std::cos(48.0 * kDeg)), 500.0);
    }
    return static_cast<double>(cache.evaluations());
  };
  const double e10 = evaluations(5.0, 10.0), e100 = evaluations(5.0, 100.0), e10_2x = evaluations(10.0, 10.0);
  WARN("5 km at 10 Hz: " << e10 << " evaluations; at 100 Hz: " << e100 << "; 10 km at 10 Hz: " << e10_2x);
  CHECK(std::fabs(e100 - e10) <= 1.0);  // 10x the samples, same evaluations
  CHECK(e10_2x / e10 == Approx(2.0).epsilon(0.05));
  CHECK(e10 < 5.0 / (1.4e-3) * 10.0 / 100.0);  // far fewer than the 35714 samples
}

TEST_CASE("A cache hit does not allocate, validity is re-checked on every call", "[field_cache]") {
  const ReferenceField f = load("wmm2025");
  CachedReferenceField cache(f, 10.0);
  (void)cache.evaluate(2029.99999, 10.0, 20.0, 0.0);
  REQUIRE(cache.evaluations() == 1);
  const long before = magcal::test::allocation_count();
  const magcal::FieldValue& v = cache.evaluate(2030.00001, 10.0, 20.0, 1.0);
  const long after = magcal::test::allocation_count();
  CHECK(cache.evaluations() == 1);
  CHECK(after == before);
  CHECK_FALSE(v.time_in_range);  // crossed MaxTime within the tolerance
  CHECK(v.height_in_range);
  CHECK_THROWS_AS(cache.evaluate(2030.0, 91.0, 20.0, 0.0), magcal::ReferenceFieldError);
  CHECK(cache.possible_change_nT(2030.0, 10.0, 20.0, 1.0) < 1.0);
  cache.invalidate();
  (void)cache.evaluate(2030.0, 10.0, 20.0, 1.0);
  CHECK(cache.evaluations() == 2);
}
