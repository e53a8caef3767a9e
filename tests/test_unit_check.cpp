// UnitCheck (unit_check.hpp): a unit mistake (mG, nT, G read as µT) is named, a
// correct unit with hard iron up to 1000 µT is never flagged, at weak and strong
// sites (F 22, 47, 67 µT), on synthetic walks and on the 42 shared Inria phone
// recordings (hard iron 300–620 µT, 18 of them with magnets nearby).
#include "magcal/reference_field.hpp"
#include "magcal/unit_check.hpp"

#include "log_reader.hpp"
#include "synthetic_walk.hpp"
#include "test_support.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

using namespace magcal;

namespace {

/// A site field of total intensity F_uT and inclination incl_deg (declination 5°).
Vector3<double> site_field(double F_uT, double incl_deg) {
  const double I = incl_deg * M_PI / 180, D = 5.0 * M_PI / 180;
  return Vector3<double>(F_uT * std::cos(I) * std::cos(D), F_uT * std::cos(I) * std::sin(D), F_uT * std::sin(I));
}

/// The candidate factors as the CLI passes them for data read as µT: data in mG,
/// nT, G give ratios 10, 1000, 0.01.
const std::vector<double> factors_uT = {10.0, 1000.0, 0.01};

template <class Scalar>
UnitCheckResult<Scalar> check_walk(const std::vector<Sample<Scalar>>& walk, double unit_factor, bool with_reference) {
  UnitCheck<Scalar> u;
  for (Sample<Scalar> s : walk) {
    s.mag_raw_uT *= Scalar(unit_factor);
    s.has_reference_heading = with_reference;
    u.add(s);
  }
  std::vector<Scalar> f;
  for (double v : factors_uT) f.push_back(Scalar(v));
  return u.evaluate(f);
}

}  // namespace

TEMPLATE_TEST_CASE("UnitCheck: hard iron up to 1000 uT never looks like a unit mistake, mG/nT/G are named",
                   "[unit_check]", float, double) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> dir(-1, 1);
  const struct Site { double F, incl; } sites[] = {{22.0, -20.0}, {47.0, 61.0}, {67.0, -75.0}};
  // unit factor: raw read as µT = true µT × factor (mG 10, nT 1000, G 0.01); expected match index.
  const struct Unit { double factor; int match; } units[] = {{1.0, -1}, {10.0, 0}, {1000.0, 1}, {0.01, 2}};
  for (const Site& site : sites)
    for (double hard_iron_uT : {0.0, 95.0, 400.0, 1000.0}) {
      test::SyntheticSensor sensor = test::random_sensor(rng);
      Vector3<double> d(dir(rng), dir(rng), dir(rng));
      sensor.b = hard_iron_uT * d.normalized();
      test::WalkSpec w;  // the paper's scenario: 70° of turn, ±20° of swing
      const auto walk = test::make_walk<TestType>(w, sensor, rng, site_field(site.F, site.incl));
      for (const Unit& u : units) {
        INFO("F " << site.F << " uT, hard iron " << hard_iron_uT << " uT, unit factor " << u.factor);
        const UnitCheckResult<TestType> r = check_walk(walk, u.factor, true);
        CHECK(r.evidence == UnitEvidence::field_change);
        CHECK(r.pairs >= 10);
        CHECK(r.verdict == (u.match < 0 ? UnitVerdict::consistent : UnitVerdict::inconsistent));
        CHECK(r.match == u.match);
        CHECK(r.ratio / TestType(u.factor) == Approx(1.0).margin(0.2));  // scale 0.85–1.15
      }
    }
}

TEMPLATE_TEST_CASE("UnitCheck: without a reference heading the sphere names nT and G, never mG", "[unit_check]",
                   float, double) {
  std::mt19937 rng(11);
  test::SyntheticSensor sensor = test::random_sensor(rng);
  sensor.b = Vector3<double>(600.0, -500.0, 300.0);
  test::WalkSpec w;
  w.turn_deg = 300;
  w.swing_deg = 60;  // the sphere needs a wide spread of directions
  w.n = 3000;
  const auto walk = test::make_walk<TestType>(w, sensor, rng, site_field(47.0, 61.0));
  const UnitCheckResult<TestType> uT = check_walk(walk, 1.0, false);
  CHECK(uT.evidence == UnitEvidence::sphere);
  CHECK(uT.verdict == UnitVerdict::consistent);
  CHECK(uT.sphere_rel_sigma < TestType(0.05));
  const UnitCheckResult<TestType> nT = check_walk(walk, 1000.0, false);
  CHECK(nT.verdict == UnitVerdict::inconsistent);
  CHECK(nT.match == 1);
  const UnitCheckResult<TestType> G = check_walk(walk, 0.01, false);
  CHECK(G.verdict == UnitVerdict::inconsistent);
  CHECK(G.match == 2);
  const UnitCheckResult<TestType> mG = check_walk(walk, 10.0, false);
  CHECK(mG.match != 1);  // mG overlaps the real sphere spread: at most "no unit explains it"
  CHECK(mG.match != 2);
}

TEMPLATE_TEST_CASE("UnitCheck: no rotation is undetermined, whatever the unit", "[unit_check]", float, double) {
  std::mt19937 rng(3);
  test::SyntheticSensor sensor = test::random_sensor(rng);
  sensor.b = Vector3<double>(300, 200, -400);
  test::WalkSpec w;
  w.turn_deg = 0;
  w.swing_deg = 0;  // static: only noise
  const auto walk = test::make_walk<TestType>(w, sensor, rng, site_field(47.0, 61.0));
  for (double f : {1.0, 10.0, 1000.0, 0.01}) {
    const UnitCheckResult<TestType> r = check_walk(walk, f, true);
    INFO("unit factor " << f);
    CHECK(r.verdict == UnitVerdict::undetermined);
    CHECK(r.match == -1);
  }
  UnitCheck<TestType> empty;
  CHECK(empty.evaluate().verdict == UnitVerdict::undetermined);
}

TEST_CASE("UnitCheck: a magnet passing by in 20 % of the samples does not move the verdict", "[unit_check]") {
  std::mt19937 rng(5);
  test::SyntheticSensor sensor = test::random_sensor(rng);
  sensor.b = Vector3<double>(-350, 120, 480);
  const auto walk = test::make_walk<double>(test::WalkSpec{}, sensor, rng, site_field(47.0, 61.0));
  UnitCheck<double> u;
  for (std::size_t i = 0; i < walk.size(); ++i) {
    Sample<double> s = walk[i];
    if ((i / 60) % 5 == 0) s.mag_raw_uT += Vector3<double>(250.0, -150.0, 90.0) * std::sin(double(i) * 0.05);
    u.add(s);
  }
  const UnitCheckResult<double> r = u.evaluate(factors_uT);
  CHECK(r.verdict == UnitVerdict::consistent);
  CHECK(r.ratio == Approx(1.0).margin(0.25));
}

TEST_CASE("UnitCheck: the 42 shared Inria phone recordings are consistent in uT and named in mG/nT", "[unit_check][real]") {
  MAGCAL_REQUIRE_SHARED();
  const std::filesystem::path dir = test::shared_dir() / "data/real/inria-phones";
  REQUIRE(std::filesystem::is_directory(dir));
  const ReferenceField igrf = ReferenceField::load("igrf14", {(test::source_dir() / "data/magnetic").string()});
  const Vector3<double> field = igrf.evaluate(2016.42, 45.218, 5.807, 220.0).ned_nT / 1000.0;  // the hall, June 2016
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  CHECK(files.size() == 42);
  double lo = 1e9, hi = 0;
  for (const auto& path : files) {
    cli::LogOptions opts;
    opts.lat_deg = 45.218;
    opts.lon_deg = 5.807;
    opts.alt_m = 220.0;
    opts.decimal_year = 2016.42;
    cli::LogReader reader(path.string(), opts, [](const std::string&, long, const std::string&) {});
    cli::LogRecord rec;
    UnitCheck<double> uT, mG, nT;
    while (reader.next(rec)) {
      Sample<double> s;
      s.mag_raw_uT = rec.mag_uT;
      s.q_nb = rec.q_nb;
      s.field_ned_uT = field;
      uT.add(s);
      s.mag_raw_uT = rec.mag_uT * 10.0;  // the same numbers written in mG
      mG.add(s);
      s.mag_raw_uT = rec.mag_uT * 1000.0;
      nT.add(s);
    }
    INFO(path.filename().string());
    const UnitCheckResult<double> r = uT.evaluate(factors_uT);
    CHECK(r.evidence == UnitEvidence::field_change);
    CHECK(r.verdict == UnitVerdict::consistent);
    CHECK(mG.evaluate(factors_uT).match == 0);
    CHECK(nT.evaluate(factors_uT).match == 1);
    lo = std::min(lo, double(r.ratio));
    hi = std::max(hi, double(r.ratio));
  }
  WARN("Inria phones: field-change ratio " << lo << " .. " << hi << " (band 0.5 .. 2)");
}
